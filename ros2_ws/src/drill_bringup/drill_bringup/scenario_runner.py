"""Scenario runner: ``ros2 run drill_bringup scenario <name|file.yaml> [--mode lockstep|realtime]``.

There is no ``ros2 launch`` here, so this starts the recorder, one controller
node per scenario controller and the plant as processes, sends the timeline
to the plant as scheduled requests (switches at exact control-cycle
boundaries, WOB changes at exact instants, so lockstep runs are
deterministic), starts the plant, waits for the end and stops every process
by PID. The run is recorded to ``bags/<name>``.
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node

from drill_msgs.srv import SetWeightOnBit, SwitchController
from drill_plant.plant_node import PARAMETERS as PLANT_PARAMETERS
from std_srvs.srv import Trigger

from . import processes
from .scenario import Scenario, ScenarioError, load_scenario


def _ros_value(v, keep_int: bool = False) -> str:
    """A ``-p name:=value`` value; numbers become doubles unless ``keep_int`` (the node declares the type)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int) and keep_int:
        return str(v)
    if isinstance(v, (int, float)):
        return repr(float(v))
    return str(v)


def controller_args(name: str, spec: dict) -> list[str]:
    args = ["--ros-args", "-r", f"__node:={name}", "-p", f"controller_name:={name}"]
    for key, value in (spec.get("params") or {}).items():
        items = value.items() if isinstance(value, dict) else [(None, value)]
        for sub, v in items:
            args += ["-p", f"{key}.{sub}:={_ros_value(v)}" if sub else f"{key}:={_ros_value(v)}"]
    return args


def plant_args(sc: Scenario, mode: str, extra: dict | None = None) -> list[str]:
    first = sc.activations[0]
    params = {"preset": sc.preset, "step": sc.step, "publish_rate": 1.0 / sc.control_period,
              "clock_mode": mode, "duration": sc.duration, "initial_controller": first.activate,
              "wait_for_start": True, **(extra or {})}
    for key, value in sc.plant_overrides.items():
        name = {"weight_on_bit": "initial_weight_on_bit"}.get(key, key)
        params[name] = value
    args = ["--ros-args"]
    for k, v in params.items():
        declared = PLANT_PARAMETERS[k][0]
        args += ["-p", f"{k}:={_ros_value(v, keep_int=isinstance(declared, int) and not isinstance(declared, bool))}"]
    return args


def git_revision() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              check=True, cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


class TimelineClient(Node):
    """Sends the scenario's timeline to the plant and starts it."""

    def __init__(self) -> None:
        super().__init__("drill_scenario_runner")
        self.switch = self.create_client(SwitchController, "/drill/switch_controller")
        self.wob = self.create_client(SetWeightOnBit, "/drill/set_weight_on_bit")
        self.start = self.create_client(Trigger, "/drill/start")

    def call(self, client, request, timeout: float = 10.0):
        if not client.wait_for_service(timeout_sec=timeout):
            raise RuntimeError(f"service {client.srv_name} not available after {timeout:g} s")
        future = client.call_async(request)
        rclpy.spin_until_future_complete(self, future, timeout_sec=timeout)
        if future.result() is None:
            raise RuntimeError(f"service {client.srv_name} did not answer")
        return future.result()

    def wait_for_nodes(self, names: list[str], timeout: float, procs=()) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            dead = [p.args[0] for p in procs if p.poll() is not None]
            if dead:
                raise RuntimeError(f"process exited during start-up: {dead}")
            missing = [n for n in names if n not in self.get_node_names()]
            if not missing:
                return
            rclpy.spin_once(self, timeout_sec=0.1)
        raise RuntimeError(f"nodes did not appear within {timeout:g} s: {missing}")

    def send_timeline(self, sc: Scenario) -> None:
        for ev in sc.timeline:
            if ev.activate and ev is not sc.activations[0]:
                req = SwitchController.Request(activate_controller=ev.activate,
                                               strictness=SwitchController.Request.STRICT,
                                               activate_at=ev.time)
                res = self.call(self.switch, req)
                if not res.ok:
                    raise RuntimeError(f"switch to {ev.activate} at {ev.time} s refused: {res.message}")
            if ev.weight_on_bit is not None:
                res = self.call(self.wob, SetWeightOnBit.Request(weight_on_bit=ev.weight_on_bit,
                                                                 at_time=ev.time))
                if not res.ok:
                    raise RuntimeError(f"WOB {ev.weight_on_bit} at {ev.time} s refused: {res.message}")


def run_scenario(sc: Scenario, mode: str = "lockstep", bag: Path | None = None,
                 log_dir: Path | None = None, plant_extra: dict | None = None,
                 timeout: float | None = None, record: bool = True) -> Path | None:
    """Run a scenario through the ROS graph; return the bag folder (None if not recorded)."""
    bag = Path(bag or Path("bags") / f"{sc.name}_{time.strftime('%Y%m%d_%H%M%S')}")
    log_dir = Path(log_dir or (bag.parent / f"{bag.name}_logs"))
    log_dir.mkdir(parents=True, exist_ok=True)
    procs: list[subprocess.Popen] = []
    logs = []

    def start(pkg, exe, args, tag):
        log = open(log_dir / f"{tag}.log", "w")
        logs.append(log)
        procs.append(processes.start(pkg, exe, args, log=log))
        return procs[-1]

    meta = {"scenario": json.dumps(sc.to_dict()), "mode": mode, "git_revision": git_revision(),
            "machine": f"{platform.node()} {platform.machine()} {platform.python_version()}",
            "plant_parameters": json.dumps(sc.parameters().to_dict()),
            "plant_extra": json.dumps(plant_extra or {}), "started": time.strftime("%Y-%m-%dT%H:%M:%S")}
    rclpy.init()
    client = TimelineClient()
    try:
        expected = []
        if record:
            meta_file = log_dir / "run_metadata.json"
            meta_file.write_text(json.dumps(meta))
            start("drill_bringup", "record", ["--ros-args", "-p", f"bag:={bag}", "-p",
                                              f"metadata_file:={meta_file}"], "recorder")
            expected.append("drill_recorder")
        for name, spec in sc.controllers.items():
            start("drill_controller", spec["law"], controller_args(name, spec), name)
            expected.append(name)
        plant = start("drill_plant", "plant", plant_args(sc, mode, plant_extra), "plant")
        client.wait_for_nodes(expected + ["drill_plant"], timeout=30.0, procs=procs)
        client.send_timeline(sc)
        # the recorder must hear the state topic before state 0 goes out
        deadline = time.monotonic() + 10
        while record and client.count_subscribers("/drill/state") < len(sc.controllers) + 1 \
                and time.monotonic() < deadline:
            rclpy.spin_once(client, timeout_sec=0.05)
        time.sleep(0.5)
        client.call(client.start, Trigger.Request())
        limit = timeout or (60.0 + (sc.duration * 0.01 if mode == "lockstep" else sc.duration) * 3)
        try:
            plant.wait(limit)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"plant did not finish within {limit:.0f} s (logs: {log_dir})")
        if plant.returncode != 0:
            raise RuntimeError(f"plant exited with {plant.returncode} (logs: {log_dir})")
        # the answer to the last state is still on its way to the recorder
        time.sleep(0.5)
    finally:
        processes.stop_all(procs[::-1])
        for log in logs:
            log.close()
        client.destroy_node()
        rclpy.try_shutdown()
    return bag if record else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", help="scenario name (see --list) or YAML file")
    ap.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    ap.add_argument("--bag", default=None, help="bag folder (default bags/<name>_<time>)")
    ap.add_argument("--report", action="store_true", help="write the report of the bag afterwards")
    ap.add_argument("--list", action="store_true", help="list the shipped scenarios")
    args = ap.parse_args(argv)
    if args.list:
        from .scenario import available_scenarios
        print("\n".join(available_scenarios()))
        return 0
    try:
        sc = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"scenario: {exc}", file=sys.stderr)
        return 2
    try:
        bag = run_scenario(sc, args.mode, Path(args.bag) if args.bag else None)
    except RuntimeError as exc:
        print(f"scenario: {exc}", file=sys.stderr)
        return 1
    print(bag)
    if args.report:
        from .report import main as report_main
        return report_main([str(bag)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
