"""Telemetry node: ``ros2 run drill_plant telemetry``, the downhole tool and its link to the
surface.

The downhole tool samples the true bit speed (it sits at the bit: it reads ``/drill/state``);
each frame is sent bit by bit and decoded at the surface :class:`drill_plant.telemetry.Telemetry`
``latency`` seconds later. The node publishes each decoded frame on ``/drill/telemetry``
(drill_msgs/TelemetryFrame; ``header.stamp`` = simulated arrival time, ``sample_stamp`` = the
sample's) at the first state at or after its arrival, and the same on the recorder's path.
Parameters ``telemetry.*`` (:mod:`drill_plant.sensing_parameters`); ``telemetry.mode: none``
publishes nothing. A state older than the newest starts a new run: no frame carries over.
"""
from __future__ import annotations

import math
import sys

from rclpy.node import Node
from rclpy.serialization import serialize_message

from drill_msgs.msg import DrillState, TelemetryFrame

from .node_main import ConfigurationError, Param, declare_parameters, run_node
from .qos import RECORD_STREAM_QOS, RECORD_TOPICS, STREAM_QOS, WATCH_QOS, quiet_publisher
from .sensing_parameters import TELEMETRY_PARAMETERS, telemetry_from
from .telemetry import LINK_CODES, Frame, TelemetryLink
from .timebase import from_stamp, stamp_nanoseconds, to_stamp


def frame_message(frame: Frame, link: str) -> TelemetryFrame:
    """The message of a decoded frame."""
    msg = TelemetryFrame(frame_index=frame.index, link=LINK_CODES[link], names=list(frame.values),
                         values=[float(v) for v in frame.values.values()], lost=frame.lost)
    msg.header.stamp, msg.header.frame_id = to_stamp(frame.arrival_time), "surface"
    msg.sample_stamp = to_stamp(frame.sample_time)
    return msg


class TelemetryNode(Node):
    """Thin ROS adapter around :class:`drill_plant.telemetry.TelemetryLink`."""

    def __init__(self) -> None:
        super().__init__("drill_telemetry")
        p = declare_parameters(self, {**TELEMETRY_PARAMETERS, "wait_for_reader": Param(
            False, "sample the downhole only once /drill/telemetry has a reader (an observer): a "
                   "plant waiting for this node's state reader then starts with the link heard")})
        self.telemetry = telemetry_from(p)
        if self.telemetry.mode == "none":
            raise ConfigurationError("parameter telemetry.mode is none: there is no link to run "
                                     "(mud_pulse or wired_pipe)")
        self.link = TelemetryLink(self.telemetry)
        self.frames_sent = 0
        self.states_missed = 0
        self._newest: tuple[int, int] | None = None
        self.pub = self.create_publisher(TelemetryFrame, "/drill/telemetry", STREAM_QOS)
        self.record_pub = self.create_publisher(TelemetryFrame, RECORD_TOPICS["/drill/telemetry"],
                                                RECORD_STREAM_QOS,
                                                event_callbacks=quiet_publisher())
        self._state_sub = None
        self._wait_for_reader = p["wait_for_reader"]
        self._startup = self.create_timer(0.05, self.on_startup)
        self.on_startup()
        tel = self.telemetry
        self.get_logger().info(
            f"{tel.mode} telemetry: {tel.bit_rate:g} bit/s, {tel.frame_bits}-bit frames (every "
            f"{tel.frame_time:.3f} s), depth {tel.depth:g} m, latency {tel.latency:.3f} s, "
            f"bit error rate {tel.bit_error_rate:g}")

    def on_startup(self) -> None:
        """Subscribe to the states once this node's frame reader is there (when asked to wait for
        it)."""
        if self._state_sub is None and (not self._wait_for_reader
                                        or self.pub.get_subscription_count() >= 1):
            self._startup.cancel()
            # every state, deep: the plant does not wait for this node, and a state it missed could
            # be the instant a frame is sampled or arrives (the observer waits for that frame at
            # that instant)
            self._state_sub = self.create_subscription(DrillState, "/drill/state", self.on_state,
                                                       WATCH_QOS)

    def on_state(self, msg: DrillState) -> None:
        """A state: sampled by the downhole tool at its instants, frames sent after their latency.
        """
        key = (msg.sequence, stamp_nanoseconds(msg.header.stamp))
        if self._newest is not None:
            if key == self._newest:
                return  # a lockstep resend: this instant was sampled already
            if key < self._newest:
                self.get_logger().info(
                    f"new run (state {msg.sequence} after {self._newest[0]}): link emptied")
                self.link.reset()
            elif msg.sequence > self._newest[0] + 1:
                self.states_missed += msg.sequence - self._newest[0] - 1
                self.get_logger().error(f"states {self._newest[0] + 1}-{msg.sequence - 1} never "
                                        f"reached the downhole tool ({self.states_missed} so "
                                        "far): frames due then come late")
        self._newest = key
        downhole = {"bit_speed": msg.bit_speed if math.isfinite(msg.bit_speed) else math.nan}
        for frame in self.link.step(from_stamp(msg.header.stamp), downhole):
            data = serialize_message(frame_message(frame, self.telemetry.mode))
            self.pub.publish(data)
            self.record_pub.publish(data)
            self.frames_sent += 1


def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_plant telemetry``."""
    return run_node(TelemetryNode, "telemetry", (ConfigurationError, ValueError), argv=argv)


if __name__ == "__main__":
    sys.exit(main())
