"""Observer node: ``ros2 run drill_controller observer``, the state a rig can know.

Reads what a rig measures, the surface sensors on ``/drill/surface`` and the decoded downhole
frames on ``/drill/telemetry``, never the true ``/drill/state``, and estimates every body's
angle and speed and the bit torque with :class:`drill_controller.observer.StringObserver` on the
model a controller may know (``model_from`` with the Table-2 estimates). Publishes, for every
surface reading, ``/drill/state_estimate`` (drill_msgs/DrillState, same sequence and stamp; the
table as read, the rest estimated) and ``/drill/state_estimate/uncertainty``
(drill_msgs/EstimateUncertainty). A controller started with ``-p input:=estimate`` runs on it.

The surface decoder knows when frames are due (the link's schedule, ``telemetry.*``): an
estimate waits for the frames due by its instant (at most ``telemetry_timeout`` wall seconds,
then ``FAULT_TELEMETRY_LATE``), so a lockstep run is the offline chain
(:class:`drill_controller.sensing.SensingChain`) bit for bit. A reading older than the newest
starts a new run: the filter restarts.
"""
from __future__ import annotations

import sys
import time
from collections import deque

from rclpy.node import Node
from rclpy.serialization import serialize_message

from drill_msgs.msg import DrillState, EstimateUncertainty, SurfaceMeasurement, TelemetryFrame
from drill_plant.node_main import (ConfigurationError, LogThrottle, Param, declare_parameters,
                                   run_node)
from drill_plant.parameters import ParameterError, load_parameters
from drill_plant.qos import (CONTROL_QOS, RECORD_STREAM_QOS, RECORD_TOPICS, STREAM_QOS, WATCH_QOS,
                             quiet_publisher)
from drill_plant.sensing_parameters import (SENSOR_PARAMETERS, TELEMETRY_PARAMETERS, sensors_from,
                                            telemetry_from)
from drill_plant.sensors import SurfaceReading
from drill_plant.telemetry import Frame, TelemetryLink
from drill_plant.timebase import from_stamp, stamp_nanoseconds

from .observer import FAULT_TELEMETRY_LATE, FAULT_TELEMETRY_REJECTED, ObserverSettings
from .sensing import Sensing, SensingChain

PARAMETERS = {
    **SENSOR_PARAMETERS, **TELEMETRY_PARAMETERS,
    "model_from": Param("liu", "the nominal string (preset or file) the observer's model starts "
                               "from; J_t, k_p, c_p, c_rt are replaced by the Table-2 estimates"),
    "control_period": Param(
        0.01, "period of the surface readings [s] (the plant's 1/publish_rate)", minimum=1e-5),
    "observer.bit_torque_rate": Param(ObserverSettings.bit_torque_rate,
                                      "random-walk intensity of the bit torque [N*m/sqrt(s)]",
                                      minimum=0.0),
    "observer.speed_process": Param(ObserverSettings.speed_process,
                                    "model error on each body's speed "
                                                                    "[rad/s/sqrt(s)]",
                                                                    minimum=0.0),
    "observer.divergence_ratio": Param(ObserverSettings.divergence_ratio,
                                       "restart when the mean normalised innovation squared "
                                       "exceeds this", minimum=1.0),
    "telemetry_timeout": Param(2.0, "wall time an estimate waits for a frame that is due [s] (0: "
                                    "never waits)", minimum=0.0),
}


def frame_of(msg: TelemetryFrame) -> Frame | None:
    """The core's frame of a message; None when malformed (names and values differ in length)."""
    if len(msg.names) != len(msg.values):
        return None
    return Frame(int(msg.frame_index), from_stamp(msg.sample_stamp), from_stamp(msg.header.stamp),
                 {str(n): float(v) for n, v in zip(msg.names, msg.values)}, bool(msg.lost))


class ObserverNode(Node):
    """Thin ROS adapter around :class:`drill_controller.sensing.SensingChain`'s observer."""

    def __init__(self) -> None:
        super().__init__("drill_observer")
        p = declare_parameters(self, PARAMETERS)
        telemetry = telemetry_from(p)
        mode = "surface" if telemetry.mode == "none" else telemetry.mode
        try:
            nominal = load_parameters(p["model_from"])
        except ParameterError as exc:
            raise ConfigurationError(f"parameter model_from: {exc}") from None
        settings = ObserverSettings(p["observer.bit_torque_rate"], p["observer.speed_process"],
                                    divergence_ratio=p["observer.divergence_ratio"])
        self.period = float(p["control_period"])
        self.sensing = Sensing(mode, sensors_from(p), None if mode == "surface" else telemetry,
                               settings)
        self.timeout = float(p["telemetry_timeout"])
        self._nominal = nominal
        self._throttle = LogThrottle(1.0)
        self._start_run()
        self.estimate_pub = self.create_publisher(DrillState, "/drill/state_estimate", STREAM_QOS)
        self.uncertainty_pub = self.create_publisher(EstimateUncertainty,
                                                     "/drill/state_estimate/uncertainty",
                                                     STREAM_QOS, event_callbacks=quiet_publisher())
        self.record = {topic: self.create_publisher(typ, RECORD_TOPICS[topic], RECORD_STREAM_QOS,
                                                    event_callbacks=quiet_publisher())
                       for topic, typ in (("/drill/state_estimate", DrillState),
                                          ("/drill/state_estimate/uncertainty",
                                           EstimateUncertainty))}
        self._frame_sub = None if mode == "surface" else self.create_subscription(
            TelemetryFrame, "/drill/telemetry", self.on_frame, WATCH_QOS)
        self._surface_sub = None
        self.create_timer(0.05, self.on_timer)
        self.get_logger().info(f"observer on {mode} (model {p['model_from']!r} with the Table-2 "
                               f"estimates, period {self.period:g} s)")

    def on_timer(self) -> None:
        """Read the surface once the telemetry is heard (a plant waiting for this node's surface
        reader then knows no frame can be missed), and give up frames overdue."""
        if self._surface_sub is None and (self._frame_sub is None
                                          or self._frame_sub.get_publisher_count() >= 1):
            self._surface_sub = self.create_subscription(SurfaceMeasurement, "/drill/surface",
                                                         self.on_surface, CONTROL_QOS)
            self.get_logger().info("reading /drill/surface" + (" (telemetry heard)"
                                                               if self._frame_sub else ""))
        self._process()

    def _start_run(self) -> None:
        self.chain = SensingChain(self.sensing, self._nominal, self.period)
        self.schedule = TelemetryLink(self.sensing.link())
        self._queue: deque = deque()  # (reading message, frames due, wall time queued)
        self._frames: list[Frame] = []  # received, not yet given to the filter
        self._received: set[int] = set()
        self._given_up = 0  # frames due that never came (counted once, at their timeout)
        self._newest: tuple[int, int] | None = None
        self._last_out: tuple[bytes, bytes] | None = None
        self._faults = 0

    def on_frame(self, msg: TelemetryFrame) -> None:
        """A telemetry frame: filed at its sample instant, or rejected and counted."""
        frame = frame_of(msg)
        if frame is None:
            self._faults |= FAULT_TELEMETRY_REJECTED
            self.chain.observer.counters["frames_rejected"] += 1
            self.get_logger().warning(f"telemetry frame {msg.frame_index} malformed "
                                      f"({len(msg.names)} names, {len(msg.values)} values): not "
                                      "filtered")
        elif frame.index not in self._received:
            self._received.add(frame.index)
            self._frames.append(frame)
        self._process()

    def on_surface(self, msg: SurfaceMeasurement) -> None:
        """A surface reading: the estimate of its instant, published (a resend gets the same one).
        """
        key = (msg.sequence, stamp_nanoseconds(msg.header.stamp))
        if self._newest is not None and key <= self._newest:
            if key == self._newest and self._last_out is not None and not self._queue:
                self._publish(*self._last_out)  # a lockstep resend: the same estimate again
                return
            if key < self._newest:
                self.get_logger().info(
                    f"new run (reading {msg.sequence} after {self._newest[0]}): filter restarted")
                self._start_run()
            else:
                return
        self._newest = key
        due = self.schedule.expected(from_stamp(msg.header.stamp))
        self._queue.append((msg, due, time.monotonic()))
        self._process()

    def _process(self) -> None:
        while self._queue:
            msg, due, queued = self._queue[0]
            missing = due - len(self._received) - self._given_up
            if missing > 0 and time.monotonic() - queued < self.timeout:
                return  # wait for the frames due by this instant
            self._queue.popleft()
            if missing > 0:
                self._given_up += missing
                self._faults |= FAULT_TELEMETRY_LATE
                self.get_logger().warning(f"reading {msg.sequence}: {missing} frame(s) due not "
                                          f"received in {self.timeout:g} s: estimating without "
                                          "them")
            self._estimate(msg)

    def _estimate(self, msg: SurfaceMeasurement) -> None:
        t = from_stamp(msg.header.stamp)
        arrived = [f for f in self._frames if f.arrival_time <= t + 1e-9]
        self._frames = [f for f in self._frames if f.arrival_time > t + 1e-9]
        reading = SurfaceReading(msg.table_angle, msg.table_speed, msg.drive_torque)
        m, e = self.chain.estimate(int(msg.sequence), t, reading, arrived)
        faults, self._faults = self._faults | e.faults, 0
        out = DrillState(header=msg.header, sequence=msg.sequence, angles=m.angles.tolist(),
                         velocities=m.velocities.tolist(), table_speed=float(m.velocities[0]),
                         bit_speed=float(m.velocities[-1]), bit_torque=e.bit_torque,
                         weight_on_bit=msg.weight_on_bit, commanded_torque=msg.commanded_torque,
                         applied_torque=m.applied_torque, active_controller=msg.active_controller,
                         faults=msg.faults | faults)
        out.friction_phase = DrillState.PHASE_STICK if abs(out.bit_speed) < 3 * e.bit_speed_std \
            else DrillState.PHASE_SLIP
        n = len(out.angles)
        c = self.chain.observer.counters
        unc = EstimateUncertainty(header=msg.header, sequence=msg.sequence,
                                  angle_std=e.std[:n].tolist(),
                                  velocity_std=e.std[n:2 * n].tolist(),
                                  bit_torque_std=float(e.std[2 * n]),
                                  innovation_ratio=e.innovation_ratio,
                                  frames_used=c["frames_used"],
                                  frames_rejected=c["frames_rejected"],
                                  frames_out_of_order=c["frames_out_of_order"], faults=faults)
        if faults & ~FAULT_TELEMETRY_LATE and self._throttle():
            self.get_logger().warning(f"estimate {msg.sequence}: faults {faults} (counters {c})")
        self._last_out = (serialize_message(out), serialize_message(unc))
        self._publish(*self._last_out, record=True)

    def _publish(self, estimate: bytes, uncertainty: bytes, record: bool = False) -> None:
        self.estimate_pub.publish(estimate)
        self.uncertainty_pub.publish(uncertainty)
        if record:
            self.record["/drill/state_estimate"].publish(estimate)
            self.record["/drill/state_estimate/uncertainty"].publish(uncertainty)


def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_controller observer``."""
    return run_node(ObserverNode, "observer", (ConfigurationError, ValueError), argv=argv)


if __name__ == "__main__":
    sys.exit(main())

