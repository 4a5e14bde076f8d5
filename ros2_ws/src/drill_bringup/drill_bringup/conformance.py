"""``ros2 run drill_bringup conformance NODE_NAME``: a running controller node against the
contract.

The check plays the plant (there must be no other in the domain): it publishes the states of
:func:`drill_bringup.conformance_check.plan` on ``/drill/state`` and a latched
``/drill/run_status``, reads the answers on ``/drill/torque_cmd``, and prints one line per
clause of docs/controller_contract.md, ``PASS`` or ``FAIL`` and what it saw. Exit 0 when every
clause passes, 1 when one fails, 2 when NODE_NAME never appears (or the check cannot run).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from drill_msgs.msg import DrillState, RunStatus, TorqueCommand
from drill_plant.command_guard import CommandGuard
from drill_plant.names import check_name
from drill_plant.qos import LATCHED_QOS, STREAM_QOS, WATCH_QOS
from drill_plant.tool_main import interruptible, tool_description

from .conformance_check import (DUPLICATE_WINDOW, INACTIVE_WINDOW, LOCKSTEP_TIMEOUT, PACED, RUNS,
                                Answer, Clause, Record, Sent, StateSpec, judge, plan)

#: lockstep states in a row without an answer after which a run is given up
GIVE_UP_AFTER = 5


class CannotCheck(Exception):
    """The check cannot run (exit 2): the node is absent, or another plant is in the domain."""


class ConformanceDriver(Node):
    """The plant's side of the contract, scripted: sends states, keeps every answer."""

    def __init__(self, target: str) -> None:
        super().__init__("drill_conformance")
        self.target = target
        self.record = Record(plan(target))
        self._newest = -1
        self.executor: SingleThreadedExecutor | None = None
        self.state_pub = self.create_publisher(DrillState, "/drill/state", STREAM_QOS)
        self.status_pub = self.create_publisher(RunStatus, "/drill/run_status", LATCHED_QOS)
        self.create_subscription(TorqueCommand, "/drill/torque_cmd", self.on_command, WATCH_QOS)
        self.guard = CommandGuard(lambda: ((e.endpoint_gid, e.node_name) for e in
                                           self.get_publishers_info_by_topic("/drill/torque_cmd")))
        self._gids: list[bytes | None] = []

    # -- what comes back ----------------------------------------------------
    def on_command(self, msg: TorqueCommand, info) -> None:
        """A command heard: recorded with its wall arrival time and its sender (for the clauses).
        """
        wall = time.monotonic()
        gid = info.get("publisher_gid") if info else None
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.record.answers.append(Answer(wall, self._newest, int(msg.state_sequence), stamp_ns,
                                          msg.controller, float(msg.torque),
                                          bool(msg.input_rejected), None))
        self._gids.append(bytes(gid["data"]) if gid else None)

    def senders(self) -> None:
        """Name each answer's publisher (looked up at the end: the graph may name a node late)."""
        self.record.answers = [Answer(**{**a.__dict__, "sender": self.guard.sender(g)})
                               for a, g in zip(self.record.answers, self._gids)]

    # -- what goes out ------------------------------------------------------
    def send(self, i: int) -> None:
        """Send state ``i`` of the plan (recorded with its wall send time)."""
        s: StateSpec = self.record.states[i]
        msg = DrillState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(s.stamp_ns, 1_000_000_000)
        msg.sequence = s.sequence
        msg.angles, msg.velocities = list(s.angles), list(s.velocities)
        msg.table_speed, msg.bit_speed = s.velocities[0], s.velocities[-1]
        msg.bit_torque, msg.weight_on_bit = s.bit_torque, s.weight_on_bit
        msg.commanded_torque = msg.applied_torque = s.applied_torque
        msg.friction_phase, msg.active_controller = s.phase, s.active
        self._newest = i
        self.record.sent[i] = Sent(i, time.monotonic())
        self.state_pub.publish(msg)

    def status(self, state: int) -> None:
        """Publish a run status of this check's plant (latched), e.g. WAITING for a new run."""
        self.status_pub.publish(RunStatus(state=state, reason="conformance check"))

    def pump(self, seconds: float, until=lambda: False) -> bool:
        """Take what arrives for ``seconds`` of wall time, or until ``until()`` holds (returned).

        One thread sends and receives: the reception times are not held back by a sending thread.
        """
        end = time.monotonic() + seconds
        while not (done := until()):
            left = end - time.monotonic()
            if left <= 0:
                break
            self.executor.spin_once(timeout_sec=left)
        return done

    def wait_answer(self, i: int, timeout: float) -> bool:
        """Wait for the first answer that arrives while state ``i`` is the newest."""
        answers = self.record.answers
        n = len(answers)
        return self.pump(timeout, lambda: any(a.after == i for a in answers[n:]))

    # -- the runs ------------------------------------------------------------
    def run(self, name: str) -> Clause | None:
        """Send one run of the plan; the join run returns its clause."""
        idx = self.record.indices(name)
        self.status(RunStatus.STATE_WAITING)
        self.pump(0.05)  # the status reaches the controller before the run's first state
        self.status(RunStatus.STATE_RUNNING)
        if name in PACED:
            self._paced(idx, PACED[name])
        elif name == "join":
            return self._join(idx)
        else:
            self._lockstep(idx)
        return None

    def _join(self, idx: list[int], timeout: float = 10.0) -> Clause:
        start = time.monotonic()
        sends = 0
        while time.monotonic() - start < timeout:
            self.send(idx[0])  # resent, as a lockstep plant resends, until the first answer
            sends += 1
            if self.wait_answer(idx[0], 0.2):
                self._lockstep(idx[1:])
                return Clause("join", True, f"first state answered {time.monotonic() - start:.2f} "
                                            f"s after the first send ({sends} send(s))")
        return Clause("join", False, f"no answer to the first state in {timeout:g} s ({sends} "
                                     "sends): nothing else can be judged")

    def _lockstep(self, idx: list[int]) -> None:
        missed = 0
        for i in idx:
            self.send(i)
            if self.record.states[i].active != self.target:
                self.pump(INACTIVE_WINDOW)  # watching for an answer that must not come
                continue
            if self.wait_answer(i, LOCKSTEP_TIMEOUT):
                missed = 0
                self.pump(DUPLICATE_WINDOW)  # watching for a second answer
            else:
                missed += 1
                if missed >= GIVE_UP_AFTER:
                    return  # the rest of this run counts as unanswered

    def _paced(self, idx: list[int], period: float) -> None:
        start = time.monotonic()
        for n, i in enumerate(idx):
            self.pump(start + n * period - time.monotonic())
            self.send(i)
        last = self.record.states[idx[-1]].sequence
        self.pump(1.0, lambda: any(a.sequence == last and a.after == idx[-1]
                                   for a in self.record.answers[-20:]))
        self.pump(0.2)  # late answers to earlier states

    # -- the graph's clauses ----------------------------------------------------
    def wait_for_target(self, timeout: float) -> None:
        """Wait until the node under test is in the graph; CannotCheck after ``timeout`` [s]."""
        end = time.monotonic() + timeout
        while self.target not in self.get_node_names():
            if time.monotonic() > end:
                raise CannotCheck(f"no node named {self.target!r} appeared in {timeout:g} s "
                                  "(ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE must be the "
                                  "controller's)")
            self.pump(0.05)
        plants = sorted({e.node_name for e in self.get_publishers_info_by_topic(
            "/drill/state")} - {self.get_name()})
        if plants:
            raise CannotCheck(f"node(s) {plants} publish /drill/state: the check plays the plant, "
                              "so it runs in a domain without one (another ROS_DOMAIN_ID)")
        while not self._endpoint("subscriptions", "/drill/state"):
            if time.monotonic() > end:
                raise CannotCheck(f"{self.target!r} does not subscribe to /drill/state")
            self.pump(0.05)

    def _endpoint(self, kind: str, topic: str):
        query = (self.get_subscriptions_info_by_topic if kind == "subscriptions"
                 else self.get_publishers_info_by_topic)
        return [e for e in query(topic) if e.node_name == self.target]

    def graph_clauses(self) -> list[Clause]:
        """The clauses judged on the graph: the node's name and its topics with their QoS."""
        reason = check_name("the node name", self.target)
        count = self.get_node_names().count(self.target)
        name = Clause("name", reason is None and count == 1,
                      reason or (f"{self.target!r} follows the name rule and is the only node of "
                                 "that name" if count == 1
                                 else f"{count} nodes are named {self.target!r}"))
        subs, pubs = self._endpoint(
            "subscriptions", "/drill/state"), self._endpoint("publishers", "/drill/torque_cmd")

        def shown(e) -> str:
            q = e.qos_profile
            return f"{q.reliability.name} {q.durability.name}"
        problems = []
        if not subs or any(e.qos_profile.durability != DurabilityPolicy.VOLATILE for e in subs):
            problems.append("its /drill/state reader must be VOLATILE")
        if not pubs or any(e.qos_profile.reliability != ReliabilityPolicy.RELIABLE for e in pubs):
            problems.append("its /drill/torque_cmd writer must be RELIABLE")
        if len(subs) > 1 or len(pubs) > 1:
            problems.append(
                f"{len(subs)} state readers and {len(pubs)} command writers (one of each)")
        saw = (f"state reader {', '.join(map(shown, subs)) or 'none'}; command writer "
               f"{', '.join(map(shown, pubs)) or 'none'}")
        return [name,
                Clause("qos", not problems, "; ".join(problems + [saw]) if problems else saw)]


def check(target: str, wait: float) -> list[Clause]:
    """Run the whole check against the node ``target``; raise :class:`CannotCheck` if it cannot
    run."""
    rclpy.init(args=None)
    node = ConformanceDriver(target)
    executor = node.executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        node.wait_for_target(wait)
        joined = node.run("join")
        graph = [joined, *node.graph_clauses()]
        for name in RUNS[1:] if joined.passed else ():
            node.run(name)
        node.status(RunStatus.STATE_COMPLETED)
        node.senders()
        return graph + judge(node.record, target)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


@interruptible("conformance")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_bringup conformance NODE_NAME``: exit 0 all pass, 1 a clause fails, 2
    cannot check."""
    from rclpy.utilities import remove_ros_args
    ap = argparse.ArgumentParser(prog="conformance", description=tool_description(__doc__))
    ap.add_argument("node_name",
                    help="the controller node to check (it is running, in this ROS domain)")
    ap.add_argument("--wait", type=float, default=30.0,
                    help="how long to wait for NODE_NAME to appear [s]")
    ap.add_argument("--json", default=None, help="also write the clauses to this JSON file")
    args = ap.parse_args(remove_ros_args(list(sys.argv if argv is None
                                              else ["conformance", *argv]))[1:])
    try:
        clauses = check(args.node_name, args.wait)
    except CannotCheck as exc:
        print(f"conformance: {exc}", file=sys.stderr)
        return 2
    for c in clauses:
        print(c.line(), flush=True)
    failed = [c.name for c in clauses if not c.passed]
    print(f"conformance: {args.node_name!r} " + (f"fails {len(failed)} of {len(clauses)} clauses: "
                                                 f"{', '.join(failed)}" if failed
                                                 else f"passes all {len(clauses)} clauses"))
    if args.json:
        Path(args.json).write_text(json.dumps(
            {"node": args.node_name, "clauses": [c.__dict__ for c in clauses]}, indent=1))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
