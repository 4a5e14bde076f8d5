"""Recorder node: ``ros2 run drill_tools record --ros-args -p bag:=bags/<name>``.

Subscribes to the drill topics with raw (serialized) subscriptions and writes
them unchanged to a rosbag2-layout MCAP bag (see :mod:`drill_tools.bag`): the
state, command and clock streams from the plant's durable record path
(``/drill/record/*``, :mod:`drill_plant.qos`) under their live names, the rest as
published.
It checks what it receives (:mod:`drill_tools.integrity`): publication
sequence gaps per publisher, state sequence gaps, head and tail, answers; it
reports its progress on ``/drill/recorder_status`` (a lockstep plant started
with ``recorder:=drill_recorder`` never outruns it) and stores the verdict in
the bag. Exit code 0: complete record; 3: something is missing (the log and
the bag's ``drill_integrity`` metadata say what); 4: the bag could not be written
(a full disk): the recorder stops at the first failed write, says so in one line,
and what was written is recoverable with ``bag_recover``.
SIGINT and SIGTERM finalise the bag; after SIGKILL, ``bag_recover`` rebuilds it.
"""
from __future__ import annotations

import json
import signal
import sys
import time

from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, qos_profile_parameter_events
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String

from drill_msgs.msg import (DrillState, EstimateUncertainty, RecorderStatus, RunStatus,
                            SurfaceMeasurement, TelemetryFrame, TorqueCommand)
from drill_plant.node_main import Param, declare_parameters, run_node
from drill_plant.qos import (CLOCK_QOS, LATCHED_QOS, RECORD_QOS, RECORD_TOPICS, REQUEST_RECORD_QOS,
                             STREAM_QOS)
from drill_plant.timebase import stamp_nanoseconds

from .bag import BagError, BagWriter
from .integrity import RecordIntegrity
from .provenance import git_revision, machine

#: bag topic -> (type, type name, QoS); the streams are read from the plant's record path
#: (drill_plant.qos.RECORD_TOPICS) and written under their live names
TOPICS = {
    "/drill/state": (DrillState, "drill_msgs/msg/DrillState", RECORD_QOS),
    "/drill/torque_cmd": (TorqueCommand, "drill_msgs/msg/TorqueCommand", RECORD_QOS),
    "/clock": (Clock, "rosgraph_msgs/msg/Clock", RECORD_QOS),
    "/drill/surface": (SurfaceMeasurement, "drill_msgs/msg/SurfaceMeasurement", RECORD_QOS),
    "/drill/telemetry": (TelemetryFrame, "drill_msgs/msg/TelemetryFrame", RECORD_QOS),
    "/drill/state_estimate": (DrillState, "drill_msgs/msg/DrillState", RECORD_QOS),
    "/drill/state_estimate/uncertainty": (EstimateUncertainty,
                                          "drill_msgs/msg/EstimateUncertainty", RECORD_QOS),
    "/drill/wob": (Float64, "std_msgs/msg/Float64", REQUEST_RECORD_QOS),
    "/drill/active_controller": (String, "std_msgs/msg/String", LATCHED_QOS),
    "/drill/run_status": (RunStatus, "drill_msgs/msg/RunStatus", LATCHED_QOS),
    "/parameter_events": (ParameterEvent, "rcl_interfaces/msg/ParameterEvent",
                          qos_profile_parameter_events),
}
#: what a run records by default; a run with a sensing chain adds SENSING_TOPICS (each reader costs
#: the
#: recorder's executor a wait-set entry per state, so streams nobody publishes are not read)
SENSING_TOPICS = ("/drill/surface", "/drill/telemetry", "/drill/state_estimate",
                  "/drill/state_estimate/uncertainty")
RUN_TOPICS = tuple(t for t in TOPICS if t not in SENSING_TOPICS)
#: the types whose log time is their own stamp (SimulatedLogClock)
STAMPED = (DrillState, TorqueCommand, Clock, SurfaceMeasurement, TelemetryFrame,
           EstimateUncertainty)
#: what a replay publishes a recorded topic with: as the live graph offers it (streams volatile)
REPLAY_QOS = {topic: (CLOCK_QOS if topic == "/clock" else STREAM_QOS if qos is RECORD_QOS else qos)
              for topic, (_t, _n, qos) in TOPICS.items()}
#: the recorder reports its progress at least every this many states
STATUS_EVERY = 16
EXIT_INCOMPLETE = 3
#: the bag could not be written (a full disk, a file-size limit): recording stopped
EXIT_WRITE_FAILED = 4


def qos_yaml(q: QoSProfile) -> str:
    """The offered-QoS description rosbag2 stores for a topic (``ros2 bag play`` offers it
    again)."""
    return ("- history: 1\n  depth: %d\n  reliability: %d\n  durability: %d\n  deadline: {sec: "
            "2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647, nsec: 4294967295}\n  "
            "liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647, nsec: 4294967295}\n  "
            "avoid_ros_namespace_conventions: false\n"
            % (q.depth, 1 if q.reliability == ReliabilityPolicy.RELIABLE else 2,
               1 if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else 2))


class SimulatedLogClock:
    """Log times of a bag on the simulated clock, as ``ros2 bag record --use-sim-time`` [ns].

    The same for the same run whatever the load or the order topics are taken in: a state,
    ``/clock`` and a command at their own header stamps (a command copies the stamp of the state
    it answers), anything else with a header (surface readings, estimates, telemetry frames: their
    arrival) at its stamp, anything else at the newest simulated time seen. Publish time = log
    time.
    """

    def __init__(self) -> None:
        self.newest_ns = 0

    def log_time(self, msg) -> int:
        """The log time of ``msg`` (None: a message without simulated time)."""
        if msg is not None and hasattr(msg, "header"):
            t = stamp_nanoseconds(msg.header.stamp)
        elif isinstance(msg, Clock):
            t = stamp_nanoseconds(msg.clock)
        else:
            t = self.newest_ns
        self.newest_ns = max(self.newest_ns, t)
        return t


class RecorderNode(Node):
    """The recorder (module docstring): raw subscriptions into one MCAP bag, checked."""

    def __init__(self) -> None:
        super().__init__("drill_recorder")
        p = declare_parameters(self, {
            "bag": Param("bags/run", "bag folder to create"),
            "topics": Param(list(RUN_TOPICS),
                            "topics to record (the sensing streams too: SENSING_TOPICS)"),
            "metadata_file": Param(
                "", "JSON file of run metadata (scenario, gains, ...) stored in the bag"),
            "every_state_answered": Param(False, "lockstep runs: a state without its controller's "
                                                 "answer (and no plant timeout) counts as a "
                                                 "record loss"),
        })
        topics = list(p["topics"])
        unknown = sorted(set(topics) - set(TOPICS))
        if unknown:
            raise ValueError(f"cannot record unknown topic(s) {unknown}; known: {sorted(TOPICS)}")
        meta = ({"recorder_parameters": json.dumps(p), "git_revision": git_revision(),
                 "log_time": "simulated", "machine": json.dumps(machine()),
                 "started": time.strftime("%Y-%m-%dT%H:%M:%S")})
        if p["metadata_file"]:
            try:
                meta.update(json.loads(open(p["metadata_file"]).read()))
            except (OSError, ValueError) as exc:
                raise ValueError(f"parameter metadata_file: cannot read {p['metadata_file']}: "
                                 f"{exc}") from None
        self.strict = p["every_state_answered"]
        self.writer = BagWriter(p["bag"], metadata=meta)
        self.integrity = RecordIntegrity()
        self.log_clock = SimulatedLogClock()
        #: wall receive time of each state, and state-to-answer latencies [s] (the bag is on
        #: simulated time)
        self._state_wall: dict[int, float] = {}
        self._latencies: list[float] = []
        self.exit_code = 0
        #: the first error writing the bag; the recorder stops on it (what was written is
        #: recoverable)
        self.write_error: OSError | None = None
        self._subs = {}
        for topic in topics:
            msg_type, type_name, qos = TOPICS[topic]
            self.writer.add_topic(topic, type_name, qos_yaml(REPLAY_QOS[topic]))
            self._subs[topic] = self.create_subscription(msg_type, RECORD_TOPICS.get(topic, topic),
                                                         self._callback(topic, msg_type), qos,
                                                         raw=True)
        self.status_pub = self.create_publisher(RecorderStatus, "/drill/recorder_status",
                                                LATCHED_QOS)
        self._reported = None
        self.create_timer(0.05, self.report)
        self.report()
        self.get_logger().info(f"recording {topics} to {p['bag']}")

    def _callback(self, topic: str, msg_type):
        integrity, write = self.integrity, self.writer.write

        def cb(data: bytes, info) -> None:
            if self.write_error is not None:
                return
            m = None
            if msg_type in STAMPED:
                m = deserialize_message(data, msg_type)
            log_ns = self.log_clock.log_time(m)
            try:
                write(topic, data, log_ns)
            except OSError as exc:
                self.write_error, self.exit_code = exc, EXIT_WRITE_FAILED
                self.get_logger().error(f"cannot write {self.writer.path}: {exc.strerror or exc}: "
                                        "recording stops (what was written is recoverable: ros2 "
                                        f"run drill_tools bag_recover {self.writer.folder})")
                return
            gid = info.get("publisher_gid")
            lost = integrity.publication(topic, bytes(gid["data"]) if gid else None,
                                         info.get("publication_sequence_number"))
            if lost:
                self.get_logger().error(f"{lost} message(s) of {topic} lost before the recorder "
                                        f"(publication sequence gap)")
            if topic == "/drill/state":
                self._state_wall.setdefault(m.sequence, time.monotonic())
                integrity.state(m.sequence, m.active_controller, m.faults)
                if m.sequence % STATUS_EVERY == 0:
                    self.report()
            elif msg_type is TorqueCommand:
                t_state = self._state_wall.pop(m.state_sequence, None)
                if t_state is not None:
                    self._latencies.append(time.monotonic() - t_state)
                integrity.command(m.state_sequence, m.controller)
            elif msg_type is RunStatus:
                m = deserialize_message(data, RunStatus)
                integrity.run_status(m.state, m.last_sequence, m.expected_states, m.reason)
                self.report()
        return cb

    def report(self) -> None:
        """Publish the progress (on a change, or when the plant may be waiting for it)."""
        i = self.integrity
        key = (i.last_state, i.last_command, i.answered_through, i.messages_lost, i.run_finished,
               self._count("/drill/state"), self._count("/drill/torque_cmd"))
        if key == self._reported:
            return
        if self._reported is None or key[5:] != self._reported[5:]:
            # matches change rarely; logged, a stalled run's log says who the recorder heard
            self.get_logger().info(
                f"matched {key[5]} /drill/state and {key[6]} /drill/torque_cmd publisher(s)")
        self._reported = key
        msg = RecorderStatus(recorder=self.get_name(), last_state_sequence=i.last_state,
                             last_command_sequence=i.last_command,
                             answered_through_sequence=i.answered_through, states_written=i.states,
                             commands_written=i.commands, messages_lost=i.messages_lost,
                             state_publishers=key[5], command_publishers=key[6],
                             run_finished=i.run_finished)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)

    def _count(self, topic: str) -> int:
        sub = self._subs.get(topic)
        return sub.get_publisher_count() if sub is not None else 0

    def close(self) -> None:
        """Finish the bag: the verdict (completeness, state-to-command latency) into its metadata.
        """
        verdict = self.integrity.verdict(self.strict)
        lat = sorted(self._latencies)
        verdict["state_to_command_ms"] = {
            "count": len(lat), "p50": 1e3 * lat[len(lat) // 2] if lat else None,
            "p99": 1e3 * lat[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else None,
            "max": 1e3 * lat[-1] if lat else None}
        if self.write_error is not None:
            verdict["complete"] = False
            verdict["problems"].append(f"the bag could not be written: {self.write_error}")
        try:
            try:
                self.writer.add_metadata("drill_integrity",
                                         {k: json.dumps(v) for k, v in verdict.items()})
            finally:  # metadata.yaml is written even when the MCAP file cannot be finished
                folder = self.writer.close(custom_data={"drill_integrity": json.dumps(verdict)})
        except OSError as exc:
            self.exit_code = EXIT_WRITE_FAILED
            if self.write_error is None:
                self.get_logger().error(f"cannot finish {self.writer.path}: {exc.strerror or exc} "
                                        "(what was written is recoverable: ros2 run drill_tools "
                                        f"bag_recover {self.writer.folder})")
            return
        counts = {t.name: t.count for t in self.writer.topics.values()}
        if self.write_error is not None:
            self.get_logger().error(
                f"bag {folder} closed after a write error: {'; '.join(verdict['problems'])}")
        elif verdict["complete"]:
            self.get_logger().info(
                f"bag {folder} closed, complete: {counts}; run {verdict['run_state']}")
        else:
            self.exit_code = self.exit_code or EXIT_INCOMPLETE
            self.get_logger().error(f"bag {folder} closed, INCOMPLETE: "
                                    f"{'; '.join(verdict['problems'])}; counts {counts}")


def _finish(node: RecorderNode, executor) -> None:
    # drain what already arrived, then finalise the bag
    for _ in range(200):
        try:
            executor.spin_once(timeout_sec=0.0)
        except Exception:
            break
    node.close()


def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_tools record``: exit 0 for a complete record, 3 for one with losses."""
    # rclpy's own handlers end the spin on SIGINT/SIGTERM (the context shuts down); no Python-level
    # KeyboardInterrupt, which could land inside a write and leave a corrupt chunk in the bag
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: None)
    return run_node(RecorderNode, "record", (BagError, ValueError, OSError), on_exit=_finish,
                    argv=argv, done=lambda node: node.write_error is not None)


if __name__ == "__main__":
    sys.exit(main())
