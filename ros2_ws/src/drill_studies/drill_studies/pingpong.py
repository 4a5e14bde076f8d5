"""Bare two-process ping-pong with the drill message types: the ceiling of a lockstep loop.

``python -m drill_studies.pingpong pong [WAIT]`` echoes every DrillState as a TorqueCommand;
``ping N [WAIT [filtered]]`` sends N states one at a time, each after the answer to the previous
one, and prints the round trips per second. ``WAIT`` is how each side waits for the other's
message: ``executor`` (rclpy's ``SingleThreadedExecutor``, the default) or ``wait_set`` (a wait set
of the one subscription, built once: :class:`drill_plant.hot_path.HotSubscription`), the cheapest
wait rclpy offers. ``filtered``: the ping's command subscription carries the plant's DDS content
filter (:func:`drill_plant.command_guard.command_filter`), which the pong's writer evaluates on
every command, as a controller's writer does for the plant.

``reader FILTER`` takes commands with a content filter (``none``, ``controller``: the plant's,
``sequence``: one on a number field) until stopped; ``writes N FILTER`` publishes N commands to
it one at a time and prints the median time of a publish call [us]: what a filter costs the
writer that evaluates it.
"""
from __future__ import annotations

import subprocess
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from drill_msgs.msg import DrillState, TorqueCommand

from drill_plant.command_guard import command_filter
from drill_plant.hot_path import HotSubscription
from drill_plant.qos import RECORD_QOS

WAITS = ("executor", "wait_set")
#: the name the pong's commands carry (the controller field the plant's filter reads)
PONG = "bench_pong"


def pong(wait: str = "executor") -> None:
    """The pong side: answer every state with a command, until stopped."""
    rclpy.init()
    node = rclpy.create_node("bench_pong")
    pub = node.create_publisher(TorqueCommand, "/bench/cmd", RECORD_QOS)

    def answer(m: DrillState) -> None:
        out = TorqueCommand()
        out.header, out.state_sequence, out.torque, out.controller = (m.header, m.sequence, 1.0,
                                                                      PONG)
        pub.publish(out)
    sub = node.create_subscription(DrillState, "/bench/state", answer, RECORD_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    hot = HotSubscription(sub, node.context) if wait == "wait_set" else None
    try:
        while rclpy.ok():
            if hot is not None:
                hot.wait(0.1)
            else:
                ex.spin_once(timeout_sec=0.1)
    except Exception:
        pass
    finally:
        rclpy.try_shutdown()


def ping(n: int, bodies: int = 4, wait: str = "executor", filtered: bool = False) -> float:
    """The ping side: ``n`` state-command round trips; round trips per second (``filtered``: its
    subscription with the plant's content filter)."""
    rclpy.init()
    node = rclpy.create_node("bench_ping")
    pub = node.create_publisher(DrillState, "/bench/state", RECORD_QOS)
    got = []
    sub = node.create_subscription(TorqueCommand, "/bench/cmd",
                                   lambda m: got.append(m.state_sequence), RECORD_QOS,
                                   content_filter_options=command_filter([PONG]) if filtered
                                   else None)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + 20
    while (pub.get_subscription_count() == 0 or node.count_publishers("/bench/cmd") == 0) \
            and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    msg = DrillState()
    msg.angles, msg.velocities = [0.0] * bodies, [0.0] * bodies
    hot = HotSubscription(sub, node.context) if wait == "wait_set" else None
    t0 = time.perf_counter()
    for k in range(n):
        msg.sequence = k
        pub.publish(msg)
        while not got or got[-1] != k:
            if hot is not None:
                hot.wait(1.0)
            else:
                ex.spin_once(timeout_sec=1.0)
    rate = n / (time.perf_counter() - t0)
    rclpy.try_shutdown()
    return rate


#: the content filters of ``reader``: none, the plant's (a string field), one on a number field
FILTERS = ("none", "controller", "sequence")


def _filter(kind: str):
    from rclpy.subscription_content_filter_options import ContentFilterOptions
    return {"none": None, "controller": command_filter([PONG]),
            "sequence": ContentFilterOptions(filter_expression="state_sequence >= %0",
                                             expression_parameters=["0"])}[kind]


def reader(kind: str) -> None:
    """Take commands through the content filter ``kind`` (:data:`FILTERS`), until stopped."""
    rclpy.init()
    node = rclpy.create_node("bench_filter_reader")
    node.create_subscription(TorqueCommand, "/bench/filtered_cmd", lambda m: None, RECORD_QOS,
                             content_filter_options=_filter(kind), raw=True)
    try:
        rclpy.spin(node)
    except Exception:
        pass
    finally:
        rclpy.try_shutdown()


def writes(n: int, kind: str, gap: float = 0.0002) -> float:
    """Median wall time [us] of one publish call of a serialized command to the ``reader`` of
    filter ``kind`` (matched first; ``gap`` [s] between two publishes, so each finds the reader
    idle, as a lockstep controller's does)."""
    from rclpy.serialization import serialize_message
    rclpy.init()
    node = rclpy.create_node("bench_filter_writer")
    pub = node.create_publisher(TorqueCommand, "/bench/filtered_cmd", RECORD_QOS)
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)  # the filter reaches the writer with the match's discovery data
    data = serialize_message(TorqueCommand(controller=PONG, torque=1.0, state_sequence=1))
    took = []
    for _ in range(n):
        t0 = time.perf_counter()
        pub.publish(data)
        took.append(time.perf_counter() - t0)
        time.sleep(gap)
    rclpy.try_shutdown()
    took.sort()
    return took[len(took) // 2] * 1e6


def _against(server: list[str], client: list[str]) -> float:
    """The last line of this module's ``client`` side, run while its ``server`` side runs in a
    process of its own (both with the nodes' environment), as a number."""
    from drill_bringup import processes
    other = processes.start_module("drill_studies.pingpong", server)
    try:
        out = subprocess.run([sys.executable, "-m", "drill_studies.pingpong", *client],
                             capture_output=True, text=True, env=processes.node_env(),
                             timeout=120)
        return float(out.stdout.strip().splitlines()[-1])
    finally:
        processes.stop(other)


def round_trips(steps: int, wait: str, filtered: bool = False) -> float:
    """Round trips per second of the ping-pong, its two sides in two processes (``filtered``: the
    ping's commands through the plant's content filter)."""
    return _against(["pong", wait], ["ping", str(steps), wait, *(["filtered"] if filtered
                                                                 else [])])


def write_us(n: int, kind: str) -> float:
    """Median time [us] of a command's publish call to a ``reader`` with the content filter
    ``kind`` (:data:`FILTERS`) in another process."""
    return _against(["reader", kind], ["writes", str(n), kind])


if __name__ == "__main__":
    if sys.argv[1] == "reader":
        reader(sys.argv[2])
        sys.exit(0)
    if sys.argv[1] == "writes":
        print(writes(int(sys.argv[2]), sys.argv[3]))
        sys.exit(0)
    if sys.argv[1] == "pong":
        pong(*sys.argv[2:3])
    else:
        print(ping(int(sys.argv[2]), wait=(sys.argv[3:4] or ["executor"])[0],
                   filtered=sys.argv[4:5] == ["filtered"]))
