"""Scenario runner: ``ros2 run drill_bringup scenario <name|file.yaml> [--mode
lockstep|realtime]``.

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
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

import rclpy
import yaml
from rclpy.node import Node

from drill_controller.registry import BUILTIN_LAWS
from drill_msgs.msg import RecorderStatus, RunStatus
from drill_msgs.srv import SetWeightOnBit, SwitchController
from drill_plant.plant_config import PARAMETERS as PLANT_PARAMETERS
from drill_plant.qos import LATCHED_QOS
from drill_plant.sensing_parameters import sensing_arguments
from std_srvs.srv import Trigger

from . import processes
from drill_tools.bag import read_integrity
from drill_tools.recorder_node import RUN_TOPICS, SENSING_TOPICS
from drill_tools.provenance import git_revision, machine
from .scenario import Scenario, ScenarioError, load_scenario
from drill_plant.tool_main import interruptible, tool_description

#: wall time between two strict switch requests the plant refused for a controller it has not
#: discovered yet [s]
SWITCH_RETRY = 0.1


def _ros_value(v, keep_int: bool = False) -> str:
    """A ``-p name:=value`` value; numbers become doubles unless ``keep_int`` (the node declares
    the type)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int) and keep_int:
        return str(v)
    if isinstance(v, (int, float)):
        return repr(float(v))
    return str(v)


def controller_args(name: str, spec: dict, model_from: str | Path | None = None) -> list[str]:
    """The controller's ``--ros-args``; ``model_from`` (the plant's preset file) for
    ``model_inputs``."""
    args = ["--ros-args", "-r", f"__node:={name}", "-p", f"controller_name:={name}"]
    if "model_inputs" in spec:
        if model_from is None:
            raise ScenarioError(f"controller {name}: model_inputs needs the plant's preset file")
        error = float((spec.get("model_inputs") or {}).get("estimate_error", 0.0))
        args += ["-p", f"model_from:={model_from}", "-p", f"estimate_error:={error!r}"]
    for key, value in (spec.get("params") or {}).items():
        items = value.items() if isinstance(value, dict) else [(None, value)]
        for sub, v in items:
            args += ["-p", f"{key}.{sub}:={_ros_value(v)}" if sub else f"{key}:={_ros_value(v)}"]
    return args


def controller_command(name: str, spec: dict, model_from: str | Path | None = None,
                       source: str = "state") -> tuple[str, list[str]]:
    """(drill_controller executable, its arguments) for a controller of a scenario: a built-in law
    has an executable of its own, a plugin law runs as ``law NAME``; ``source`` is its
    ``input``."""
    args = controller_args(name, spec, model_from) + ([] if source == "state"
                                                      else ["-p", f"input:={source}"])
    return (spec["law"], args) if spec["law"] in BUILTIN_LAWS else ("law", [spec["law"], *args])


def plant_args(sc: Scenario, mode: str, extra: dict | None = None,
               preset_file: Path | None = None) -> list[str]:
    """The plant's ``--ros-args``; with ``preset_file`` the scenario's full parameter set (every
    override)."""
    first = sc.activations[0]
    params = {"preset": str(preset_file) if preset_file else sc.preset, "step": sc.step or 0.0,
              "publish_rate": 1.0 / sc.control_period, "clock_mode": mode, "duration": sc.duration,
              "initial_controller": first.activate, "wait_for_start": True, **sc.plant_node,
              **(extra or {})}
    if preset_file is None:
        for key, value in sc.plant_overrides.items():
            name = {"weight_on_bit": "initial_weight_on_bit"}.get(key, key)
            if name not in PLANT_PARAMETERS:
                raise ScenarioError(
                    f"plant override {key!r} needs a preset file (run_scenario writes one)")
            params[name] = value
    unknown = [k for k in params if k not in PLANT_PARAMETERS]
    if unknown:
        raise ScenarioError(
            f"unknown plant parameter {unknown[0]!r}; known: {sorted(PLANT_PARAMETERS)}")
    return ["--ros-args", *_typed_args(params, PLANT_PARAMETERS)]


def _typed_args(values: dict, declared: dict) -> list[str]:
    """``-p name:=value`` for each of ``values``, typed as ``declared`` (name -> Param) declares
    it."""
    args = []
    for k, v in values.items():
        d = declared[k].default
        args += ["-p",
                 f"{k}:={_ros_value(v, keep_int=isinstance(d, int) and not isinstance(d, bool))}"]
    return args


def sensing_nodes(sc: Scenario, preset_file: Path) -> list[tuple[str, str, list[str], str]]:
    """The (package, executable, arguments, log tag) of the telemetry and observer nodes of a
    scenario's ``sensing`` (none for the truth)."""
    from drill_controller.observer_node import PARAMETERS as OBSERVER_PARAMETERS
    spec = sc.sensing_spec()
    if spec.mode == "truth":
        return []
    link = None if spec.mode == "surface" else spec.mode
    tel = sensing_arguments(telemetry=sc.sensing.get("telemetry") if link else None, mode=link)
    sensors = sensing_arguments(sensors=sc.sensing.get("sensors"))
    observer = {f"observer.{k}": v for k, v in (sc.sensing.get("observer") or {}).items()}
    unknown = sorted(set(observer) - set(OBSERVER_PARAMETERS))
    if unknown:
        raise ScenarioError(f"sensing.observer: the observer node has no parameter(s) {unknown}")
    nodes = []
    if link:
        nodes.append(("drill_plant", "telemetry", ["--ros-args", "-p", "wait_for_reader:=true",
                                                   *_typed_args(tel, OBSERVER_PARAMETERS)],
                                                   "telemetry"))
    nodes.append(("drill_controller", "observer",
                  ["--ros-args", "-p", f"model_from:={preset_file}", "-p",
                   f"control_period:={sc.control_period!r}",
                   *_typed_args({**sensors, **tel, **observer}, OBSERVER_PARAMETERS)], "observer"))
    return nodes


class RunFailed(RuntimeError):
    """A scenario run did not complete, or its record is incomplete; the message says why."""


class TimelineClient(Node):
    """Sends the scenario's timeline to the plant, starts it and follows the run to its end."""

    def __init__(self) -> None:
        super().__init__("drill_scenario_runner")
        self.switch = self.create_client(SwitchController, "/drill/switch_controller")
        self.wob = self.create_client(SetWeightOnBit, "/drill/set_weight_on_bit")
        self.start = self.create_client(Trigger, "/drill/start")
        self.run_status: RunStatus | None = None
        self.recorder_status: RecorderStatus | None = None
        self.create_subscription(RunStatus, "/drill/run_status",
                                 lambda m: setattr(self, "run_status", m), LATCHED_QOS)
        self.create_subscription(RecorderStatus, "/drill/recorder_status",
                                 lambda m: setattr(self, "recorder_status", m), LATCHED_QOS)

    def call(self, client, request, timeout: float = 10.0, attempts: int = 3):
        """Call a service and wait for its answer, asking again if a response is lost."""
        if not client.wait_for_service(timeout_sec=timeout):
            raise RunFailed(f"service {client.srv_name} not available after {timeout:g} s")
        # a response can be lost while the server has not yet matched our response reader (slow
        # discovery, a lossy link): ask again; every request of the runner is safe to repeat
        for attempt in range(attempts):
            future = client.call_async(request)
            rclpy.spin_until_future_complete(self, future, timeout_sec=timeout / attempts)
            if future.result() is not None:
                break
            client.remove_pending_request(future)
            self.get_logger().warning(
                f"service {client.srv_name}: no answer (attempt {attempt + 1} of {attempts})")
        if future.result() is None:
            raise RunFailed(
                f"service {client.srv_name} did not answer ({attempts} attempts in {timeout:g} s)")
        return future.result()

    def wait_until(self, predicate, timeout: float, what: str, procs=()) -> None:
        """Spin until ``predicate()``; fail if a process exits or after ``timeout``."""
        deadline = time.monotonic() + timeout
        while not predicate():
            dead = [(p.args[0], p.returncode) for p in procs if p.poll() is not None]
            if dead:
                raise RunFailed(f"process exited while waiting for {what}: {dead}")
            if time.monotonic() > deadline:
                raise RunFailed(f"{what}: not within {timeout:g} s")
            rclpy.spin_once(self, timeout_sec=0.05)

    def wait_for_nodes(self, names: list[str], timeout: float, procs=()) -> None:
        """Spin until every node of ``names`` is in the graph (RunFailed otherwise)."""
        self.wait_until(lambda: all(n in self.get_node_names() for n in names), timeout,
                        f"nodes {names} in the graph", procs)

    def offers_commands(self, name: str) -> bool:
        """Whether this node's graph has a ``/drill/torque_cmd`` writer of node ``name`` (what a
        plant counts as that controller running)."""
        return any(info.node_name == name
                   for info in self.get_publishers_info_by_topic("/drill/torque_cmd"))

    def send_timeline(self, sc: Scenario, timeout: float = 20.0, procs=()) -> None:
        """Send the timeline's switches (strict, at their times) and WOB steps to the plant."""
        for ev in sc.timeline:
            if ev.activate and ev is not sc.activations[0]:
                req = SwitchController.Request(activate_controller=ev.activate,
                                               strictness=SwitchController.Request.STRICT,
                                               activate_at=ev.time)
                # a strict switch is refused until the controller offers commands: wait for its
                # writer here, then for the plant's own discovery of it, asking again at most
                # every SWITCH_RETRY
                self.wait_until(lambda: self.offers_commands(ev.activate), timeout,
                                f"controller {ev.activate!r} offering commands", procs)
                deadline = time.monotonic() + timeout
                while not (res := self.call(self.switch, req)).ok:
                    if "not running" not in res.message or time.monotonic() > deadline:
                        raise RunFailed(
                            f"switch to {ev.activate} at {ev.time} s refused: {res.message}")
                    again = time.monotonic() + SWITCH_RETRY
                    while time.monotonic() < again:
                        rclpy.spin_once(self, timeout_sec=max(0.0, again - time.monotonic()))
            if ev.weight_on_bit is not None:
                res = self.call(self.wob, SetWeightOnBit.Request(weight_on_bit=ev.weight_on_bit,
                                                                 at_time=ev.time))
                if not res.ok:
                    raise RunFailed(
                        f"WOB {ev.weight_on_bit} at {ev.time} s refused: {res.message}")


def log_tails(log_dir: Path, lines: int = 12) -> str:
    """The last ``lines`` lines of every log of a run, for a failure message."""
    out = []
    for log in sorted(Path(log_dir).glob("*.log")):
        try:
            tail = log.read_text(errors="replace").splitlines()[-lines:]
        except OSError:
            continue
        if tail:
            out.append(f"--- {log.name} (last {len(tail)} lines)\n" + "\n".join(tail))
    return ("\n" + "\n".join(out)) if out else ""


def run_scenario(sc: Scenario, mode: str = "lockstep", bag: Path | None = None,
                 log_dir: Path | None = None, plant_extra: dict | None = None,
                 timeout: float | None = None, record: bool = True,
                 companions: Sequence[tuple[str, Sequence[str]]] = (),
                 external_wait: float = 60.0) -> Path | None:
    """Run a scenario through the ROS graph; return the bag folder (None if not recorded).

    ``companions`` are extra ``python -m module args`` processes (tag from the module name)
    started with the controllers and stopped with them (the reliability study's attackers). A
    companion is not part of the system under test: its exit is logged, not a failure of the
    run (what it did to the run is judged by the run itself: an attacker that is the active
    controller and dies leaves the plant unanswered, and the plant fails the run).

    Raises
    ------
    RunFailed
        The plant failed or ended early, a process died, or the record is incomplete
        (the bag is kept; the message names it and the logs).
    """
    bag = Path(bag or Path("bags") / f"{sc.name}_{time.strftime('%Y%m%d_%H%M%S')}")
    log_dir = Path(log_dir or (bag.parent / f"{bag.name}_logs"))
    log_dir.mkdir(parents=True, exist_ok=True)
    procs: list[subprocess.Popen] = []
    attackers: list[subprocess.Popen] = []
    logs = []

    def start(pkg, exe, args, tag):
        log = open(log_dir / f"{tag}.log", "w")
        logs.append(log)
        procs.append(processes.start(pkg, exe, args, log=log))
        return procs[-1]

    params = sc.parameters()
    preset_file = log_dir / "plant_parameters.yaml"
    preset_file.write_text(yaml.safe_dump(params.to_dict(), sort_keys=False))
    meta = {"scenario": json.dumps(sc.to_dict()), "mode": mode, "git_revision": git_revision(),
            "machine": json.dumps(machine()), "plant_parameters": json.dumps(params.to_dict()),
            "plant_extra": json.dumps(plant_extra or {}),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S")}
    extra = {**(plant_extra or {}), **({"recorder": "drill_recorder"} if record else {})}
    rclpy.init()
    client = TimelineClient()
    recorder = None
    try:
        expected = []
        if record:
            meta_file = log_dir / "run_metadata.json"
            meta_file.write_text(json.dumps(meta))
            topics = list(RUN_TOPICS) + (list(SENSING_TOPICS) if sc.sensing_spec().mode != "truth"
                                         else [])
            recorder = start("drill_tools", "record",
                             ["--ros-args", "-p", f"bag:={bag}", "-p",
                              f"metadata_file:={meta_file}", "-p",
                              f"every_state_answered:={'true' if mode == 'lockstep' else 'false'}",
                              "-p", f"topics:=[{','.join(repr(t) for t in topics)}]"],
                             "recorder")
            expected.append("drill_recorder")
        chain = sensing_nodes(sc, preset_file)
        for pkg, exe, args, tag in chain:
            start(pkg, exe, args, tag)
            expected.append(f"drill_{tag}")
        if chain:  # the plant reads with the observer's sensors, and waits for the chain's readers
            extra.update(sensing_arguments(sensors=sc.sensing.get("sensors")))
            extra["wait_for_readers"] = ",".join(f"drill_{tag}" for *_, tag in chain)
            extra["publish_surface"] = True
        for name, spec in sc.controllers.items():
            # the user's node: waited for by name below, never started here
            if sc.is_external(name):
                continue
            start("drill_controller", *controller_command(name, spec, preset_file,
                                                          "estimate" if chain else "state"), name)
            expected.append(name)
        for module, args in companions:
            log = open(log_dir / f"{module.rsplit('.', 1)[-1]}_{len(logs)}.log", "w")
            logs.append(log)
            attackers.append(processes.start_module(module, list(args), log=log))
        external = [name for name in sc.controllers if sc.is_external(name)]
        if external:
            try:
                client.wait_for_nodes(external, timeout=external_wait, procs=procs)
            except RunFailed:
                missing = [n for n in external if n not in client.get_node_names()]
                raise RunFailed(f"external controller(s) {missing} did not appear in "
                                f"{external_wait:g} s: start yours with -r __node:=NAME in "
                                f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')}") from None
        plant = start("drill_plant", "plant", plant_args(sc, mode, extra, preset_file), "plant")
        client.wait_for_nodes(expected + external + ["drill_plant"], timeout=30.0, procs=procs)
        client.send_timeline(sc, procs=procs)
        # the plant starts once its controller and the recorder are matched (it waits, not us)
        client.call(client.start, Trigger.Request())
        # lockstep: at least 100 steps per wall second, on any machine
        limit = timeout or (60.0 + (sc.duration / sc.control_period / 100.0 if mode == "lockstep"
                                    else sc.duration * 3))
        final = (RunStatus.STATE_COMPLETED, RunStatus.STATE_FAILED, RunStatus.STATE_STOPPED)
        others = [p for p in procs if p is not plant]
        client.wait_until(lambda: (client.run_status is not None
                                   and client.run_status.state in final)
                          or plant.poll() is not None, limit,
                          f"the end of the run (logs: {log_dir})", others)
        try:
            plant.wait(30)
        except subprocess.TimeoutExpired:
            raise RunFailed(f"plant did not exit after its run (logs: {log_dir})")
        status = client.run_status
        if status is None or status.state not in final:
            raise RunFailed(f"plant exited with {plant.returncode} without a final run status "
                            f"(logs: {log_dir})")
        if status.state != RunStatus.STATE_COMPLETED or plant.returncode != 0:
            raise RunFailed("run "
                            f"{'failed' if status.state == RunStatus.STATE_FAILED else 'stopped'} "
                            f"at state {status.last_sequence} of {status.expected_states}: "
                            f"{status.reason} (plant exit code {plant.returncode}; bag {bag}; "
                            f"logs {log_dir})")
        if record:
            # the recorder has the run once it reports the final status and the last state
            client.wait_until(lambda: client.recorder_status is not None
                              and client.recorder_status.run_finished
                              and client.recorder_status.last_state_sequence
                              >= status.last_sequence, 30.0,
                              "the recorder to confirm the end of the run", [recorder])
            code = processes.stop(recorder)
            if code != 0:
                verdict = read_integrity(bag) if (bag / "metadata.yaml").exists() else {}
                problems = '; '.join(verdict.get('problems', [])) or 'see the recorder log'
                raise RunFailed(f"record incomplete (recorder exit code {code}): {problems} "
                                f"(bag {bag}; logs {log_dir})")
        for a in attackers:
            if a.poll() is not None:
                client.get_logger().warning(f"companion {' '.join(a.args[2:])!r} exited with "
                                            f"{a.returncode} during the run")
    except RunFailed as exc:
        # stopped first, so the logs are complete; quoted, since a CI keeps only what it prints
        processes.stop_all(procs[::-1] + attackers)
        raise RunFailed(f"{exc}{log_tails(log_dir)}") from None
    finally:
        processes.stop_all(procs[::-1] + attackers)
        for log in logs:
            log.close()
        client.destroy_node()
        rclpy.try_shutdown()
    return bag if record else None


@interruptible("scenario", "its nodes are stopped and the bag so far is closed")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_bringup scenario NAME|FILE``: run a scenario through the graph, recorded.
    """
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("scenario", help="scenario name (see --list) or YAML file")
    ap.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    ap.add_argument("--bag", default=None, help="bag folder (default bags/<name>_<time>)")
    ap.add_argument("--report", action="store_true", help="write the report of the bag afterwards")
    ap.add_argument("--list", action="store_true", help="list the shipped scenarios")
    ap.add_argument("--controller-under-test", metavar="NODE_NAME", default=None,
                    help="run your own node NODE_NAME (started by you, any language, any host of "
                         "the domain) in place of the scenario's controller under test")
    ap.add_argument("--external-wait", type=float, default=60.0,
                    help="how long to wait for external controller nodes to appear [s]")
    args = ap.parse_args(argv)
    if args.list:
        from .scenario import available_scenarios
        print("\n".join(available_scenarios()))
        return 0
    try:
        sc = load_scenario(args.scenario)
        if args.controller_under_test:
            sc = sc.with_controller_under_test(args.controller_under_test)
    except ScenarioError as exc:
        print(f"scenario: {exc}", file=sys.stderr)
        return 2
    try:
        bag = run_scenario(sc, args.mode, Path(args.bag) if args.bag else None,
                           external_wait=args.external_wait)
    except (RunFailed, ScenarioError) as exc:
        print(f"scenario: {exc}", file=sys.stderr)
        return 1
    print(bag)
    if args.report:
        from drill_tools.report import main as report_main
        return report_main([str(bag)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
