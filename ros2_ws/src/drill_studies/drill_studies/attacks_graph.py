"""Reliability attacks 4-8: graph integrity, floods, realtime start, parameters, tools on bad
input."""

import json
import random
import time
from pathlib import Path

from drill_bringup import processes
from drill_tools.bag import read_messages

from .reliability_rig import (Outcome, executable, final_counters, recorded_states, run_tool,
                              short_scenario, wait_in_graph)


# -- 4. graph integrity
# -----------------------------------------------------------------------------
def second_plant_refused(work: Path) -> Outcome:
    """Attack 4: a second plant in the domain exits 2; the first runs on."""
    o = Outcome("4", "a second plant started in the same domain",
                "the second exits 2 with a clear message; the first runs on")
    with processes.Group(work / "two_plants_logs") as g:
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
        first = g.start("plant", "drill_plant", "plant", "--ros-args", "-p",
                        "initial_torque:=3300.0")
        wait_in_graph("drill_plant", 30, publishes="/drill/state")
        second = g.start("plant2", "drill_plant", "plant", "--ros-args", "-p",
                         "initial_torque:=3300.0")
        code = second.wait(30)
        alive = first.poll() is None
        log = g.log("plant2")
    o.exit_code = code
    o.ok = code == 2 and alive and "another node named 'drill_plant'" in log
    o.observed = f"second plant exit {code}; first still running: {alive}; " + \
        next((ln.split("]: ", 1)[-1] for ln in log.splitlines() if "another node named" in ln),
             "")[:100]
    return o


def duplicate_controller_refused(work: Path) -> Outcome:
    """Attack 4: a second controller of the same name exits 2."""
    o = Outcome("4", "two controller nodes with the same name",
                "the second exits 2 with a clear message")
    with processes.Group(work / "dup_logs") as g:
        g.start("smc3", "drill_controller", "smc3")
        wait_in_graph("smc3", 30, subscribes="/drill/state")
        second = g.start("smc3_b", "drill_controller", "smc3")
        code = second.wait(30)
        log = g.log("smc3_b")
    o.exit_code = code
    o.ok = code == 2 and "another node named 'smc3'" in log
    o.observed = f"second smc3 exit {code}; " + next((ln.split("]: ", 1)[-1]
                                                      for ln in log.splitlines()
                                                     if "another node" in ln), "")[:100]
    return o


def misbehaving_controller(work: Path) -> Outcome:
    """The active controller answers each state three times: correct, again, and for the next
    state."""
    from drill_bringup.scenario_runner import run_scenario
    from drill_msgs.msg import DrillState
    o = Outcome("4", "active controller sends a second answer and an answer to the next state "
                     "(lockstep)", "first answer wins; duplicates and premature answers counted "
                                   "and flagged in faults")
    sc = short_scenario(name="misbehave", duration=5.0, controllers={"rogue": {"law": "constant"}},
                   timeline=[{"time": 0.0, "activate": "rogue"}])
    sc.controllers = {}  # no well-behaved rogue: the attacker is the only node of that name
    bag = run_scenario(sc, "lockstep", work / "misbehave",
                       companions=[("drill_studies.attack_nodes", ["misbehave", "--as", "rogue",
                                                                   "--torque", "3300"])])
    st = recorded_states(bag)
    c = final_counters(bag)
    flagged = sum(bool(m.faults & DrillState.FAULT_COMMAND_SEQUENCE) for m in st)
    o.states_recorded, o.states_expected = len(st), 501
    o.ok = all(m.applied_torque == 3300.0 for m in st[1:]) and c.get("commands_duplicate",
                                                                     0) >= 450 \
        and c.get("commands_future", 0) >= 450 and flagged >= 450
    o.observed = ("applied torque always 3300: "
                  f"{all(m.applied_torque == 3300.0 for m in st[1:])}; duplicates "
                  f"{c.get('commands_duplicate')}, premature {c.get('commands_future')}, states "
                  f"flagged {flagged}")
    return o


# -- 5, 6. flood and realtime start
# -----------------------------------------------------------------
def flood_from_inactive(work: Path) -> Outcome:
    """20,000 commands from an inactive controller while the realtime loop runs with fallback
    zero."""
    from drill_msgs.msg import DrillState, RunStatus
    from drill_plant.qos import LATCHED_QOS, WATCH_QOS
    from drill_tools.listener import Listener
    o = Outcome("5",
                "an inactive controller floods 20,000 commands (realtime 100 Hz, fallback zero)",
                "the active controller's commands get through: at most one watchdog episode and "
                "under 5 % of the states in fallback (before the pacer: 17 % with catch-up "
                "bursts; with the filter in the plant's reader 27 %; quiet runs have none; with "
                "one core busy a starved controller was late by itself once, 30 steps); the "
                "content filter keeps the flood out of the plant's queue, but its DDS traffic "
                "still passes the plant's receive path (the flooder runs at nice 19: on one host "
                "its CPU, not its traffic, would starve the loop); the plant's own overruns are "
                "counted and blame no one")
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS),
                    "/drill/run_status": (RunStatus, LATCHED_QOS)}, name="reliability_listener")
    try:
        with processes.Group(work / "flood_logs") as g:
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=3300.0")
            flood = g.start_module("flooder", "drill_studies.attack_nodes", "flood", "--as",
                                   "idle", "--count", "20000")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0",
                    "-p", "fallback:=zero", "-p", "duration:=8.0")
            code = g.procs["plant"].wait(60)
            lis.wait_for(lambda: lis.get("/drill/run_status")
                         and lis.get("/drill/run_status")[-1].state == 2, 10, "final status")
            flood_alive = flood.poll() is None
            flooded = "flooded 20000 commands" in g.log("flooder")
    finally:
        lis.close()
    c = json.loads(lis.get("/drill/run_status")[-1].counters)
    o.exit_code, o.fallback_steps = code, c.get("fallback_steps")
    o.ok = code == 0 and c.get("timeouts", 99) <= 1 and c.get("fallback_steps", 999) < 0.05 * 801 \
        and flood_alive and flooded
    o.observed = (f"20,000 commands flooded during the run: {flooded}; watchdog episodes "
                  f"{c.get('timeouts')}, fallback steps {c.get('fallback_steps')}, overruns "
                  f"{c.get('overruns')}, plant exit {code}")
    return o


def realtime_start_waits(work: Path) -> Outcome:
    """Realtime plant started 2 s before its controller, with a recorder expected."""
    from drill_msgs.msg import DrillState
    o = Outcome("6", "realtime plant started 2 s before its controller, recorder expected",
                "state 0 is recorded and answered: no state of the run in fallback (the clock "
                "starts once state 0 is answered, and the plant's own overruns blame no one)")
    bag = work / "rt_start"
    with processes.Group(work / "rt_start_logs") as g:
        rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
        plant = (g.start("plant", "drill_plant", "plant", "--ros-args", "-p",
                         "initial_torque:=3300.0", "-p", "duration:=3.0", "-p",
                         "recorder:=drill_recorder"))
        wait_in_graph("drill_plant", 30, publishes="/drill/state")
        time.sleep(2.0)  # the fault: the controller comes late
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
        code = plant.wait(60)
        rec_code = processes.stop(rec)
    st = recorded_states(bag)
    c = final_counters(bag)
    timed_out = [bool(m.faults & DrillState.FAULT_COMMAND_TIMEOUT) for m in st]
    fallback = sum(timed_out)
    o.states_recorded, o.states_expected, o.exit_code, o.fallback_steps = len(
        st), 301, code, fallback
    o.ok = (code == 0 and rec_code == 0 and bool(st) and st[0].sequence == 0 and len(st) == 301
            and fallback == 0)
    o.observed = (f"first recorded state {st[0].sequence if st else None}, {len(st)}/301 states, "
                  f"{fallback} in fallback ({c.get('timeouts')} watchdog episode(s), "
                  f"{c.get('overruns')} overrun(s)), plant exit {code}")
    return o


# -- 7. parameters
# ------------------------------------------------------------------------------------
PARAMETER_CASES = [
    # (executable, args, expected exit, text in the output)
    (("drill_plant", "plant"), ["-p", "n_pipes:=2.0"], 2, "parameter n_pipes must be an integer"),
    (("drill_plant", "plant"), ["-p", "duration:=-1.0"], 2,
     "parameter duration must be a finite number >= 0"),
    (("drill_plant", "plant"), ["-p", "max_weight_on_bit:=nan"], 2,
     "max_weight_on_bit must be a finite number"),
    (("drill_plant", "plant"), ["-p", "initial_weight_on_bit:=600000.0"], 2,
     "above max_weight_on_bit"),
    (("drill_plant", "plant"), ["-p", "step:=0.05"], 2, "must not exceed the control period"),
    (("drill_plant", "plant"), ["-p", "initial_controller:=" + "x" * 100000], 2,
     "must be a node name"),
    (("drill_plant", "plant"), ["-p", "clock_mode:=3"], 2,
     "parameter clock_mode must be a string"),
    (("drill_controller", "smc3"), ["-p", "surface_gain:=fast"], 2,
     "parameter surface_gain must be a number"),
    (("drill_controller", "smc3"), ["-p", "gains_file:=/nonexistent.yaml"], 2,
     "parameter gains_file: cannot read"),
]


def parameter_errors(work: Path) -> Outcome:
    """Wrong types and values: one line naming the parameter, exit 2; integers accepted for
    floats."""
    o = Outcome("7", f"{len(PARAMETER_CASES)} bad parameters; ints for float parameters",
                "one line naming the parameter and exit 2 (no traceback); publish_rate:=100 and "
                "target_speed:=3 accepted")
    from concurrent.futures import ThreadPoolExecutor

    def refused(case) -> str | None:
        (pkg, exe), args, code, text = case
        r = run_tool([executable(pkg, exe), "--ros-args", *args], timeout=30)
        out = r.stdout + r.stderr
        if r.returncode != code or text not in out or "Traceback" in out:
            return f"{exe} {args[1][:40]}: exit {r.returncode}, {out.strip()[:120]!r}"
        return None
    # short processes that refuse at start: two at once
    with ThreadPoolExecutor(max_workers=2) as pool:
        bad = [b for b in pool.map(refused, PARAMETER_CASES) if b]
    params_file = work / "bad_params.yaml"
    params_file.write_text("drill_plant:\n  ros__parameters:\n    publish_rate: fast\n")
    r = run_tool([executable("drill_plant", "plant"), "--ros-args", "--params-file",
                  str(params_file)], timeout=30)
    if r.returncode != 2 or "parameter publish_rate must be a number" not in r.stderr:
        bad.append(f"params file: exit {r.returncode}, {r.stderr.strip()[:120]!r}")
    # integers where floats are declared: accepted (the nodes start; the plant runs a short
    # lockstep run)
    with processes.Group(work / "int_params_logs") as g:
        g.start("smc3", "drill_controller", "smc3", "--ros-args", "-p", "target_speed:=3")
        plant = g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "publish_rate:=100",
                        "-p", "clock_mode:=lockstep", "-p", "duration:=1", "-p",
                        "initial_controller:=smc3")
        code = plant.wait(60)
        if code != 0:
            bad.append(f"publish_rate:=100 / target_speed:=3: plant exit {code}")
    o.ok = not bad
    o.observed = "all as expected" if not bad else "; ".join(bad)
    return o


def _set_parameter(lis, node: str, name: str, value):
    from rclpy.parameter import Parameter
    return lis.set_parameters(node, [Parameter(name, value=value)])[0]


def parameter_changes(work: Path) -> Outcome:
    """ros2 param set: a gain takes effect at the next state and is recorded; a bad one and a plant
    one refused."""
    from drill_msgs.msg import DrillState
    from drill_plant.qos import WATCH_QOS
    from drill_tools.listener import Listener
    o = Outcome("11", "ros2 param set on a running controller and plant",
                "torque 3300 -> 5000 applied from the next state, recorded in /parameter_events; "
                "a negative SMC gain and a plant parameter refused with the reason")
    bag = work / "params"
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS)}, name="reliability_listener")
    try:
        with processes.Group(work / "params_logs") as g:
            rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=3300.0")
            g.start("smc3", "drill_controller", "smc3")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0",
                    "-p", "recorder:=drill_recorder")
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 20, 30, "states")
            # an integer, as users type it
            ok_set = _set_parameter(lis, "constant", "torque", 5000)
            if not ok_set.successful:
                raise RuntimeError(f"torque change refused: {ok_set.reason}")
            lis.wait_for(lambda: lis.get("/drill/state")[-1].applied_torque == 5000.0, 10,
                         "new torque applied")
            bad_gain = _set_parameter(lis, "smc3", "surface_gain", -1.0)
            plant_set = _set_parameter(lis, "drill_plant", "publish_rate", 10.0)
            log = g.log("constant")
            processes.stop(rec)
    finally:
        lis.close()
    events = [m for _t, m, _ in read_messages(bag, ["/parameter_events"]) if m.node == "/constant"]
    recorded = any(p.name == "torque" for m in events for p in m.changed_parameters)
    o.ok = ok_set.successful and not bad_gain.successful and "surface_gain" in bad_gain.reason \
        and not plant_set.successful and recorded and "in force from state" in log
    o.observed = (f"torque change accepted: {ok_set.successful}, in the bag: {recorded}; "
                  f"negative gain refused: {not bad_gain.successful} ({bad_gain.reason[:60]}); "
                  f"plant parameter refused: {not plant_set.successful} ({plant_set.reason[:50]})")
    return o


# -- 8. tools on bad input
# ---------------------------------------------------------------------------------
def tools_on_bad_input(work: Path) -> Outcome:
    """Bag tools on zero-byte, truncated and random files; replay of a missing topic; plant
    overrides."""
    from drill_bringup.scenario_runner import run_scenario
    o = Outcome("8", "hil_regression/replay/report on broken bags; scenario with a bit_inertia "
                     "override; a second /drill/start",
                "one-line error, exit 2, no traceback; the override runs; the second start is "
                "refused")
    example = Path(__file__).resolve().parents[5] / "bags" / "examples" / "example_smc3_switch"
    if not example.exists():  # installed elsewhere: the repo's example bag
        example = Path.cwd() / "bags" / "examples" / "example_smc3_switch"
    data = (example / "example_smc3_switch_0.mcap").read_bytes()
    files = {"zero": b"", "truncated": data[: len(data) // 3],
             "random": random.Random(1).randbytes(50000)}
    bad = []
    for name, content in files.items():
        d = work / f"broken_{name}"
        d.mkdir(exist_ok=True)
        (d / f"broken_{name}_0.mcap").write_bytes(content)
        for pkg, exe, extra in (("drill_bringup", "hil_regression", ["--controller", "smc3"]),
                                ("drill_tools", "replay", [])):
            r = run_tool([executable(pkg, exe), str(d), *extra], timeout=60)
            if r.returncode != 2 or "Traceback" in r.stderr or not r.stderr.strip():
                bad.append(f"{exe} on {name}: exit {r.returncode} {r.stderr.strip()[-100:]!r}")
    r = run_tool([executable("drill_tools", "replay"), str(example), "--topics", "/nosuch"],
                 timeout=60)
    if r.returncode != 2 or "cannot replay ['/nosuch']" not in r.stderr:
        bad.append(f"replay --topics /nosuch: exit {r.returncode} {r.stderr.strip()[-100:]!r}")
    sc = short_scenario(name="override", duration=2.0, plant={"preset": "liu", "step": 0.01,
                                                          "overrides": {"bit_inertia": 500.0}},
                   timeline=[{"time": 0.0, "activate": "constant"},
                             {"time": 1.0, "activate": "smc3"}])
    try:
        run_scenario(sc, "lockstep", work / "override")
    except Exception as exc:  # noqa: BLE001 - the outcome reports it
        bad.append(f"bit_inertia override: {exc}")
    second = _second_start(work)
    if second:
        bad.append(second)
    o.ok = not bad
    o.observed = "all as expected" if not bad else "; ".join(bad)
    return o


def _second_start(work: Path) -> str | None:
    from std_srvs.srv import Trigger
    from drill_msgs.msg import DrillState
    from drill_plant.qos import WATCH_QOS
    from drill_tools.listener import Listener
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS)}, name="reliability_listener")
    try:
        with processes.Group(work / "start_logs") as g:
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=3300.0")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0",
                    "-p", "wait_for_start:=true")
            first = lis.start_plant()
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 100, 30, "states")
            second = lis.call(Trigger, "/drill/start", Trigger.Request())
            n0, t0 = lis.get("/drill/state")[-1].sequence, time.monotonic()
            lis.wait_for(lambda: lis.get("/drill/state")[-1].sequence > n0 + 300, 15,
                         "300 more states")
            rate = (lis.get("/drill/state")[-1].sequence - n0) / (time.monotonic() - t0)
            seqs = [m.sequence for m in lis.get("/drill/state")]
            restarted = any(b < a for a, b in zip(seqs, seqs[1:]))
    finally:
        lis.close()
    # the run goes on as it was: no restart, no second timer (200 Hz). Not a lower bound on the
    # rate: a realtime plant on a busy core overruns, and an overrun costs a period (no burst)
    if not first or second.success or restarted or rate > 150:
        return (f"second /drill/start: first {first}, second {second.success} "
                f"({second.message}), rate after it {rate:.0f} Hz, restarted {restarted}")
    return None
