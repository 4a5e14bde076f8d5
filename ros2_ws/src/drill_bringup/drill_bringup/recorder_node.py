"""Recorder node: ``ros2 run drill_bringup record --ros-args -p bag:=bags/<name>``.

Subscribes to the drill topics with raw (serialized) subscriptions and writes
them unchanged to a rosbag2-layout MCAP bag (see :mod:`drill_bringup.bag`).
SIGINT and SIGTERM finalise the bag; after SIGKILL, ``bag_recover`` rebuilds it.
"""
from __future__ import annotations

import json
import signal
import sys
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String

from drill_msgs.msg import DrillState, TorqueCommand
from drill_plant.node_main import run_node

from .bag import BagError, BagWriter

DEEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: topic -> (type, type name, QoS)
TOPICS = {
    "/drill/state": (DrillState, "drill_msgs/msg/DrillState", DEEP),
    "/drill/torque_cmd": (TorqueCommand, "drill_msgs/msg/TorqueCommand", DEEP),
    "/clock": (Clock, "rosgraph_msgs/msg/Clock", DEEP),
    "/drill/wob": (Float64, "std_msgs/msg/Float64", DEEP),
    "/drill/active_controller": (String, "std_msgs/msg/String", LATCHED),
}


def qos_yaml(q: QoSProfile) -> str:
    """The offered-QoS description rosbag2 stores for a topic."""
    return ("- history: 1\n  depth: %d\n  reliability: %d\n  durability: %d\n"
            "  deadline: {sec: 2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647, nsec: 4294967295}\n"
            "  liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647, nsec: 4294967295}\n"
            "  avoid_ros_namespace_conventions: false\n"
            % (q.depth, 1 if q.reliability == ReliabilityPolicy.RELIABLE else 2,
               1 if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else 2))


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("drill_recorder")
        self.declare_parameter("bag", "bags/run", ParameterDescriptor(description="bag folder to create"))
        self.declare_parameter("topics", list(TOPICS), ParameterDescriptor(description="topics to record"))
        self.declare_parameter("metadata_file", "", ParameterDescriptor(
            description="JSON file of run metadata (scenario, gains, git revision, ...) stored in the bag"))
        bag = self.get_parameter("bag").value
        topics = list(self.get_parameter("topics").value)
        unknown = sorted(set(topics) - set(TOPICS))
        if unknown:
            raise ValueError(f"cannot record unknown topic(s) {unknown}; known: {sorted(TOPICS)}")
        meta_file = self.get_parameter("metadata_file").value
        meta = json.loads(open(meta_file).read()) if meta_file else {}
        self.writer = BagWriter(bag, metadata=meta)
        for topic in topics:
            msg_type, type_name, qos = TOPICS[topic]
            self.writer.add_topic(topic, type_name, qos_yaml(qos))
            self.create_subscription(msg_type, topic, self._callback(topic), qos, raw=True)
        self.get_logger().info(f"recording {topics} to {bag}")

    def _callback(self, topic: str):
        def cb(data: bytes) -> None:
            self.writer.write(topic, data, time.time_ns())
        return cb

    def close(self) -> None:
        folder = self.writer.close()
        counts = {t.name: t.count for t in self.writer.topics.values()}
        self.get_logger().info(f"bag {folder} closed: {counts}")


def _finish(node: RecorderNode, executor) -> None:
    # drain what already arrived, then finalise the bag
    for _ in range(200):
        try:
            executor.spin_once(timeout_sec=0.0)
        except Exception:
            break
    node.close()


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    return run_node(RecorderNode, "record", (BagError, ValueError, OSError), on_exit=_finish, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
