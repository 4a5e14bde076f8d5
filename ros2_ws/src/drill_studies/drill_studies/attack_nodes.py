"""Hostile and broken participants for the reliability study and its tests.

``python -m drill_studies.attack_nodes spoof --as smc3 --torque 1e300``
    a node named ``spoofer`` answers every state in the name of ``smc3`` (``@active``: of whoever
    is active);
``python -m drill_studies.attack_nodes flood --as idle --count 20000``
    a node named ``flooder`` publishes commands as fast as it can (an inactive controller gone
    mad);
``python -m drill_studies.attack_nodes misbehave --as constant --torque 3300``
    a node of the active controller's name that answers each state three times: once correctly,
    once again (a second answer) and once for the next state (an answer to a state not yet
    published).
``python -m drill_studies.attack_nodes fake_clock --time 1e9``
    a node named ``fake_clock`` publishes ``/clock`` at the given simulated time every 10 ms.

Each exits on SIGINT. Nothing here is part of a real graph.
"""
from __future__ import annotations

import argparse
import os
import sys

import rclpy

from drill_msgs.msg import DrillState, TorqueCommand
from drill_plant.node_main import run_node
from drill_plant.qos import CONTROL_QOS, STREAM_QOS
from drill_plant.tool_main import tool_description


def _command(name: str, torque: float, state: DrillState | None,
             sequence: int | None = None) -> TorqueCommand:
    m = TorqueCommand(controller=name, torque=torque)
    if state is not None:
        m.header = state.header
        m.state_sequence = state.sequence if sequence is None else sequence
    return m


def main(argv: list[str] | None = None) -> int:
    """``python -m drill_studies.attack_nodes KIND``: a misbehaving node (spoof, flood, misbehave,
    fake_clock)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("kind", choices=["spoof", "flood", "misbehave", "fake_clock"])
    ap.add_argument("--as", dest="name", default="", help="controller name the commands carry")
    ap.add_argument("--time", type=float, default=1e9,
                    help="fake_clock: the simulated time it claims [s]")
    ap.add_argument("--torque", type=float, default=1e300)
    ap.add_argument("--count", type=int, default=20000)
    args = ap.parse_args(argv)
    return run_node(lambda: _build(args), "attack_nodes", argv=sys.argv[:1])


def _build(args):
    if args.kind == "fake_clock":
        return _fake_clock(args.time)
    node = rclpy.create_node({"spoof": "spoofer", "flood": "flooder",
                              "misbehave": args.name}[args.kind])
    pub = node.create_publisher(TorqueCommand, "/drill/torque_cmd", STREAM_QOS)
    sent = [0]
    seen = [False]

    def on_state(st: DrillState) -> None:
        seen[0] = True
        if args.kind == "flood":
            return
        if args.kind == "spoof":
            pub.publish(_command(st.active_controller if args.name == "@active" else args.name,
                                 args.torque, st))
        elif st.active_controller == args.name:
            pub.publish(_command(args.name, args.torque, st))
            pub.publish(_command(args.name, args.torque + 1000.0, st))
            pub.publish(_command(args.name, args.torque + 2000.0, st, st.sequence + 1))
        sent[0] += 1

    def flood() -> None:
        if not seen[0]:
            return  # flood a running loop
        for _ in range(min(20, args.count - sent[0])):
            pub.publish(_command(args.name, args.torque, None))
            sent[0] += 1
            if sent[0] == args.count:
                node.get_logger().info(f"flooded {sent[0]} commands")

    if args.kind == "flood":
        # a babbling node runs on a computer of its own: here it must not take the rig's CPU, only
        # its network (what the attack is about), so it runs at the lowest priority
        os.nice(19)
        node.create_timer(0.001, flood)  # up to 20 per ms: 20,000 within a few seconds
    node.create_subscription(DrillState, "/drill/state", on_state, CONTROL_QOS)
    return node


def _fake_clock(t: float):
    from rosgraph_msgs.msg import Clock
    from drill_plant.qos import CLOCK_QOS
    from drill_plant.timebase import to_stamp
    node = rclpy.create_node("fake_clock")
    pub = node.create_publisher(Clock, "/clock", CLOCK_QOS)
    node.create_timer(0.01, lambda: pub.publish(Clock(clock=to_stamp(t))))
    return node


if __name__ == "__main__":
    sys.exit(main())
