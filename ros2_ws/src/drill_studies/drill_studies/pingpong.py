"""Bare two-process ping-pong with the drill message types: the ceiling of a lockstep loop.

``python -m drill_studies.pingpong pong [WAIT]`` echoes every DrillState as a TorqueCommand;
``ping N [WAIT [filtered]]`` sends N states one at a time, each after the answer to the previous
one, and prints the round trips per second. ``WAIT`` is how each side waits for the other's
message: ``executor`` (rclpy's ``SingleThreadedExecutor``, the default) or ``wait_set`` (a wait set
of the one subscription, built once: :class:`drill_plant.hot_path.HotSubscription`), the cheapest
wait rclpy offers. ``filtered``: the ping's command subscription carries the plant's DDS content
filter (:func:`drill_plant.command_guard.command_filter`), which the pong's writer evaluates on
every command, as a controller's writer does for the plant.
"""
from __future__ import annotations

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


if __name__ == "__main__":
    if sys.argv[1] == "pong":
        pong(*sys.argv[2:3])
    else:
        print(ping(int(sys.argv[2]), wait=(sys.argv[3:4] or ["executor"])[0],
                   filtered=sys.argv[4:5] == ["filtered"]))
