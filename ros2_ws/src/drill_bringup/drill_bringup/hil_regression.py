"""HIL regression: replay a bag's states into a controller node and compare its torques.

``ros2 run drill_bringup hil_regression bags/<name> --controller smc3 [--tolerance 1e-6]``

Starts the controller node (gains from the scenario stored in the bag),
feeds it every recorded ``/drill/state`` in order (waiting for each answer,
like the lockstep plant), and compares its torque with the recorded command
for the same state. Exit code 1 when the largest difference exceeds the
tolerance. The output names the recorded run's verdict (``run``: completed, failed,
stopped or incomplete, from its RunStatus and the recorder's record).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy

from drill_msgs.msg import DrillState, TorqueCommand

from . import processes
from rclpy.serialization import deserialize_message

from drill_tools.bag import BagError, read_messages, read_raw, read_run_metadata, run_verdict
from drill_plant.qos import WATCH_QOS
from .scenario_runner import controller_command
from drill_plant.tool_main import interruptible, tool_description


@interruptible("hil_regression", "its nodes are stopped")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_bringup hil_regression BAG --controller NAME`` (module docstring)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("bag")
    ap.add_argument("--controller", required=True, help="controller name in the bag's scenario")
    ap.add_argument("--tolerance", type=float, default=1e-6,
                    help="largest |torque difference| [N m]")
    ap.add_argument("--param", nargs="*", default=[], metavar="KEY=VALUE",
                    help="override a gain of the recorded controller (a changed law must fail)")
    args = ap.parse_args(argv)
    try:
        meta = read_run_metadata(args.bag)
        if "scenario" not in meta:
            raise BagError(
                "its run metadata holds no scenario (recorded without the scenario runner?)")
        controllers = json.loads(meta["scenario"])["controllers"]
        if args.controller not in controllers:
            raise BagError(f"the recorded scenario has no controller {args.controller!r} (has: "
                           f"{sorted(controllers)})")
        spec = controllers[args.controller]
        if spec.get("external"):
            raise BagError(f"controller {args.controller!r} was an external node of yours; "
                           "hil_regression replays the states to a controller of ours it starts")
        # the recorded bytes as real ROS messages, to publish them unchanged
        states = [deserialize_message(data, DrillState)
                  for _, _,
                  data in read_raw(args.bag, ["/drill/state"], {"/drill/state": DrillState})]
        recorded = ({m.state_sequence: m.torque for _, m,
                     _ in read_messages(args.bag, ["/drill/torque_cmd"])
                     if m.controller == args.controller})
        run_status, run_reason = run_verdict(args.bag, [m.sequence for m in states])
    except (BagError, KeyError, ValueError, OSError) as exc:
        print(f"hil_regression: cannot use {args.bag}: {exc!s}"[:2000], file=sys.stderr)
        return 2
    if not states:
        print(f"hil_regression: {args.bag} holds no /drill/state messages", file=sys.stderr)
        return 2
    params = dict(spec.get("params") or {})
    for kv in args.param:
        key, _, value = kv.partition("=")
        try:
            params[key] = float(value)
        except ValueError:
            print(f"hil_regression: --param needs KEY=NUMBER, got {kv!r}", file=sys.stderr)
            return 2
    spec = {**spec, "params": params}
    proc = processes.start("drill_controller", *controller_command(args.controller, spec))
    rclpy.init()
    node = rclpy.create_node("drill_hil_regression")
    answers: dict[int, float] = {}
    node.create_subscription(TorqueCommand, "/drill/torque_cmd",
                             lambda m: answers.__setitem__(m.state_sequence, m.torque), WATCH_QOS)
    pub = node.create_publisher(DrillState, "/drill/state", WATCH_QOS)
    worst, compared, late = 0.0, 0, []
    try:
        deadline = time.monotonic() + 20
        while (pub.get_subscription_count() == 0
               or node.count_publishers("/drill/torque_cmd") == 0) \
                and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        for st in states:
            pub.publish(st)
            if st.active_controller != args.controller:
                continue
            # the first answer comes after the activation (and, on a busy machine, a backlog of
            # inactive states): a longer bound for it
            t_end = time.monotonic() + (2.0 if compared else 10.0)
            resend = time.monotonic() + 0.25
            while st.sequence not in answers and time.monotonic() < t_end:
                rclpy.spin_once(node, timeout_sec=0.01)
                if time.monotonic() > resend and st.sequence not in answers:
                    # matched on our side before the controller's side: the first state can be
                    # lost; a repeated state is answered identically (no time passes in the law)
                    pub.publish(st)
                    resend = time.monotonic() + 0.25
            if st.sequence in answers and st.sequence in recorded:
                worst = max(worst, abs(answers[st.sequence] - recorded[st.sequence]))
                compared += 1
            else:
                late.append(st.sequence)
    finally:
        processes.stop(proc)
        node.destroy_node()
        rclpy.try_shutdown()
    missing = sorted(set(recorded) - set(answers))[:5] or late[:5]
    print(json.dumps({"compared": compared, "recorded": len(recorded), "max_abs_difference": worst,
                      "tolerance": args.tolerance, "unanswered": missing, "run": run_status}))
    if run_status != "completed":
        # the recorded states are inputs all the same; the verdict says what the record is
        print(f"hil_regression: the recorded run is {run_status}: {run_reason}", file=sys.stderr)
    if compared == 0 or compared < len(recorded) or worst > args.tolerance:
        print("hil_regression: FAILED", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
