"""The plant's surface-sensor stream: ``/drill/surface``, what a rig reads of its top drive.

One :class:`drill_msgs.msg.SurfaceMeasurement` per state, same sequence and stamp, read from the
true state by :class:`drill_plant.sensors.SurfaceSensors` (sample index = the state's sequence,
so the readings are those of the offline chain, :mod:`drill_controller.sensing`).
"""
from __future__ import annotations

from drill_msgs.msg import DrillState, SurfaceMeasurement

from .sensors import SurfaceSensors


def surface_message(sensors: SurfaceSensors, state: DrillState) -> SurfaceMeasurement:
    """The surface sensors' reading of ``state`` (the drive torque is the torque acting)."""
    reading = sensors.read(state.sequence, state.angles[0], state.velocities[0],
                           state.applied_torque)
    return SurfaceMeasurement(header=state.header, sequence=state.sequence,
                              table_angle=reading.table_angle, table_speed=reading.table_speed,
                              drive_torque=reading.drive_torque, weight_on_bit=state.weight_on_bit,
                              commanded_torque=state.commanded_torque,
                              active_controller=state.active_controller, faults=state.faults)


class SurfaceStream:
    """The plant node's writers of ``/drill/surface``: live, and the durable record path."""

    def __init__(self, node, sensors: SurfaceSensors) -> None:
        from .qos import RECORD_STREAM_QOS, RECORD_TOPICS, STREAM_QOS, quiet_publisher
        self.sensors = sensors
        self.live = node.create_publisher(SurfaceMeasurement, "/drill/surface", STREAM_QOS)
        self.record = node.create_publisher(SurfaceMeasurement, RECORD_TOPICS["/drill/surface"],
                                            RECORD_STREAM_QOS, event_callbacks=quiet_publisher())
        self._last: bytes | None = None

    def publish(self, state: DrillState) -> None:
        """The reading of ``state``, on both paths."""
        from rclpy.serialization import serialize_message
        self._last = serialize_message(surface_message(self.sensors, state))
        self.live.publish(self._last)
        self.record.publish(self._last)

    def resend(self) -> None:
        """The last reading again on the live path (a lockstep resend of its state)."""
        if self._last is not None:
            self.live.publish(self._last)
