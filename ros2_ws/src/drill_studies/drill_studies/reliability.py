"""Reliability study: ``ros2 run drill_studies reliability [--out docs] [--load] [--only NAME ...]``.

Runs every attack and fault of docs/reliability.md against the real nodes (as
processes, on this ROS domain, loopback only), each judged by what a user
would see: the exit codes, the bag and its integrity verdict, the plant's
counters and log. ``--load`` runs them again with one core kept busy
(``python3 -c "while True: pass"``). Writes ``reliability.md``,
``reliability.json`` and ``figures/reliability/reliability.png``.

The integration tests (tests/test_reliability.py) call the same attack
functions and assert their verdicts.
"""
from __future__ import annotations

import argparse
import json
import re
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from drill_bringup import processes
from drill_tools.bag import BagError, read_integrity, read_messages
from drill_tools.provenance import machine
from drill_plant.tool_main import interruptible

LOCKSTEP_SHORT = {
    "name": "reliability_short", "description": "reliability study", "duration": 10.0, "control_period": 0.01,
    "plant": {"preset": "liu", "step": 0.01},
    "controllers": {"constant": {"law": "constant", "params": {"torque": 3300.0}}, "smc3": {"law": "smc3"}},
    "timeline": [{"time": 0.0, "activate": "constant"}, {"time": 4.0, "activate": "smc3"},
                 {"time": 7.0, "weight_on_bit": 40000.0}],
}


@dataclass
class Outcome:
    """What one attack did, as a user sees it."""

    item: str
    attack: str
    expected: str
    ok: bool = False
    observed: str = ""
    states_recorded: int | None = None
    states_expected: int | None = None
    fallback_steps: int | None = None
    exit_code: int | None = None
    wall_s: float = 0.0
    details: dict = field(default_factory=dict)


def _scenario(**changes):
    from drill_bringup.scenario import scenario_from_dict
    return scenario_from_dict({**LOCKSTEP_SHORT, **changes})


def _states(bag: Path) -> list:
    """Recorded states, one per sequence number (a lockstep plant may send a state twice)."""
    seen, out = set(), []
    for _t, m, _ in read_messages(bag, ["/drill/state"]):
        if m.sequence not in seen:
            seen.add(m.sequence)
            out.append(m)
    return out


def _final_status(bag: Path):
    st = [m for _t, m, _ in read_messages(bag, ["/drill/run_status"])]
    return st[-1] if st else None


def _counters(bag: Path) -> dict:
    st = _final_status(bag)
    return json.loads(st.counters) if st is not None and st.counters else {}


def _exe(pkg: str, exe: str) -> str:
    return str(processes.find_executable(pkg, exe))


def _run(args: list[str], timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(args, capture_output=True, text=True, env=processes.node_env(), timeout=timeout)


# -- 1. data loss ---------------------------------------------------------------------------------
def lockstep_1khz_complete(work: Path) -> Outcome:
    """A 1 kHz lockstep run records every state and every answer."""
    from drill_bringup.scenario_runner import run_scenario
    o = Outcome("1", "lockstep run at 1 kHz, 5 s, recorded",
                "every state and every answer in the bag; the recorder's verdict: complete")
    sc = _scenario(name="khz", duration=5.0, control_period=0.001, plant={"preset": "liu", "step": 0.001},
                   timeline=[{"time": 0.0, "activate": "constant"}])
    bag = run_scenario(sc, "lockstep", work / "khz")
    seqs = [m.sequence for m in _states(bag)]
    answers = sorted(m.state_sequence for _t, m, _ in read_messages(bag, ["/drill/torque_cmd"]))
    verdict = read_integrity(bag)
    o.states_recorded, o.states_expected = len(seqs), 5001
    o.fallback_steps = _counters(bag).get("fallback_steps")
    o.ok = seqs == list(range(5001)) and answers == list(range(5001)) and verdict.get("complete") is True
    o.observed = f"{len(seqs)} states, {len(answers)} answers; verdict complete={verdict.get('complete')}"
    return o


def recorder_paused(work: Path) -> Outcome:
    """A recorder stopped (SIGSTOP) for 2 s mid-run: the lockstep plant waits for it; nothing lost."""
    from drill_msgs.msg import DrillState, RunStatus
    from drill_plant.plant_config import PARAMETERS as PLANT_PARAMETERS
    from drill_plant.qos import LATCHED_QOS, WATCH_QOS
    from drill_tools.listener import Listener
    o = Outcome("1", "recorder frozen (SIGSTOP) for 2 s in a lockstep run",
                "the plant stops within its window of the recorder, resumes with it; complete bag")
    bag = work / "paused"
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS), "/drill/run_status": (RunStatus, LATCHED_QOS)},
                   name="reliability_listener")
    try:
        with processes.Group(work / "paused_logs") as g:
            rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}",
                          "-p", "every_state_answered:=true")
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
            plant = g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "clock_mode:=lockstep",
                            "-p", "duration:=15.0", "-p", "initial_torque:=3300.0", "-p", "recorder:=drill_recorder",
                            "-p", "wait_for_start:=true")
            _start_when_watched(lis)
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 200, 60, "200 states")
            os.kill(rec.pid, signal.SIGSTOP)
            at_stop = lis.get("/drill/state")[-1].sequence
            time.sleep(1.0)  # the attack: the recorder is frozen for 2 s; by 1 s the plant must wait for it
            stalled_at = lis.get("/drill/state")[-1].sequence
            time.sleep(1.0)
            during = lis.get("/drill/state")[-1].sequence
            os.kill(rec.pid, signal.SIGCONT)
            code = plant.wait(120)
            lis.wait_for(lambda: any(s.state == RunStatus.STATE_COMPLETED for s in lis.get("/drill/run_status")),
                         10, "run completed")
            rec_code = processes.stop(rec)
    finally:
        lis.close()
    seqs = [m.sequence for m in _states(bag)]
    verdict = read_integrity(bag)
    o.states_recorded, o.states_expected, o.exit_code = len(seqs), 1501, code
    ran_ahead = during - at_stop
    # in the second second of the freeze the plant stands at its window: it may still take what a
    # status delivered late allows (at most one window), never run on (a lockstep plant runs hundreds
    # of states a second even with one core busy). What the listener saw at the freeze itself may lag
    # the plant by more than a window under load, so the first second is reported, not judged.
    window = PLANT_PARAMETERS["recorder_window"].default
    o.ok = code == 0 and rec_code == 0 and seqs == list(range(1501)) and during - stalled_at <= window \
        and during < 1500 and verdict.get("complete") is True
    o.observed = (f"plant advanced {ran_ahead} states after the freeze as the listener saw it (window {window}), "
                  f"{during - stalled_at} of them in the last second of it, and stood at {during}; "
                  f"{len(seqs)}/1501 states recorded; plant exit {code}, recorder exit {rec_code}")
    return o


def recorder_killed(work: Path) -> Outcome:
    """The recorder dies mid-run: the lockstep plant fails loudly instead of finishing unrecorded."""
    from drill_msgs.msg import DrillState
    from drill_plant.qos import WATCH_QOS
    from drill_tools.listener import Listener
    o = Outcome("1", "recorder killed (SIGKILL) in a lockstep run",
                "the plant stops within its window and exits 1 naming the recorder")
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS)}, name="reliability_listener")
    try:
        with processes.Group(work / "killed_logs") as g:
            rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={work / 'killed'}")
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
            plant = g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "clock_mode:=lockstep",
                            "-p", "duration:=100.0", "-p", "initial_torque:=3300.0", "-p", "recorder:=drill_recorder",
                            "-p", "recorder_timeout:=2.0", "-p", "wait_for_start:=true")
            _start_when_watched(lis)
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 200, 60, "200 states")
            # no participant of ours outlives a node we SIGKILL: sending to its shared-memory port
            # afterwards can hang or crash inside Fast DDS (seen here)
            lis.close()
            os.kill(rec.pid, signal.SIGKILL)
            code = plant.wait(60)
            log = g.log("plant")
    finally:
        lis.close()
    o.exit_code = code
    o.states_expected = 10001
    o.ok = code == 1 and "recorder 'drill_recorder' stopped" in log
    o.observed = f"plant exit {code}; " + next((ln.split("]: ", 1)[-1] for ln in log.splitlines()
                                               if "run failed" in ln), "no failure logged")[:160]
    return o


# -- 2. false success, absurd inputs ---------------------------------------------------------------
def divergence_fails_loudly(work: Path) -> Outcome:
    """A torque of 1e300 with the drive limits removed diverges: the run fails, the bag says why."""
    from drill_bringup.scenario_runner import RunFailed, run_scenario
    o = Outcome("2", "controller commands 1e300 N m, drive limits removed (max_torque = inf)",
                "run fails: RunFailed / scenario exit 1, reason 'diverged' in the bag's run status")
    sc = _scenario(name="diverge", controllers={"constant": {"law": "constant", "params": {"torque": 1e300}}},
                   timeline=[{"time": 0.0, "activate": "constant"}])
    try:
        run_scenario(sc, "lockstep", work / "diverge", plant_extra={"max_torque": float("inf"),
                                                                    "min_torque": float("-inf")})
        o.observed = "run reported success"
        return o
    except RunFailed as exc:
        message = str(exc)
    status = _final_status(work / "diverge")
    verdict = read_integrity(work / "diverge")
    o.states_recorded = verdict.get("states_recorded")
    o.exit_code = 1
    o.ok = "diverged" in message and status is not None and status.state == 3 and "diverged" in status.reason \
        and verdict.get("run_state") == "failed"
    o.observed = f"RunFailed: {message[:140]}; bag run status: {verdict.get('run_state')}"
    return o


def absurd_torque_saturates(work: Path) -> Outcome:
    """A 1e12 N m command is limited by the default drive rating (60 kN m) and flagged."""
    from drill_msgs.msg import DrillState
    from drill_bringup.scenario_runner import run_scenario
    o = Outcome("2", "controller commands 1e12 N m (default drive limits)",
                "applied torque 60 kN m, FAULT_TORQUE_SATURATED on every state, finite state, run completes")
    sc = _scenario(name="absurd", duration=5.0,
                   controllers={"constant": {"law": "constant", "params": {"torque": 1e12}}},
                   timeline=[{"time": 0.0, "activate": "constant"}])
    bag = run_scenario(sc, "lockstep", work / "absurd")
    st = _states(bag)[1:]
    top = max(abs(m.table_speed) for m in st)
    o.states_recorded, o.states_expected = len(st) + 1, 501
    o.ok = all(m.applied_torque == 60000.0 and m.faults & DrillState.FAULT_TORQUE_SATURATED for m in st) \
        and top < 1e3
    o.observed = f"applied torque {st[-1].applied_torque:g} N m, saturation flagged on {sum(bool(m.faults & 4) for m in st)}" \
                 f"/{len(st)} states, table speed at most {top:.1f} rad/s"
    return o


def spoofed_commands(work: Path) -> Outcome:
    """A node named 'spoofer' answers every state in the active controller's name with 1e300."""
    from drill_bringup.scenario import run_offline
    from drill_bringup.scenario_runner import run_scenario
    import numpy as np
    o = Outcome("2, 4", "spoofer answers every state as the active controller, torque 1e300 (lockstep)",
                "every spoofed command rejected and counted; the run equals the offline run")
    sc = _scenario(name="spoofed")
    bag = run_scenario(sc, "lockstep", work / "spoofed",
                       companions=[("drill_studies.attack_nodes", ["spoof", "--as", "@active", "--torque", "1e300"])])
    st = _states(bag)
    counters = _counters(bag)
    off = run_offline(sc).result
    diff = float(np.max(np.abs(np.array([m.bit_speed for m in st]) - off.bit_speed)))
    o.states_recorded, o.states_expected = len(st), 1001
    o.fallback_steps = counters.get("fallback_steps")
    # under load the spoofer itself may miss states; what matters is that none of its commands counted
    o.ok = counters.get("commands_spoofed", 0) > 100 and diff < 1e-8 and len(st) == 1001 \
        and all(m.applied_torque < 1e5 for m in st)
    o.observed = f"{counters.get('commands_spoofed')} spoofed commands rejected; max |bit speed - offline| = {diff:.1e}"
    return o


# -- 3. bags pass mcap doctor -----------------------------------------------------------------------
def standalone_recorder_doctor(work: Path) -> Outcome:
    """The standalone recorder (as the launch file starts it) writes a bag mcap doctor accepts, with metadata."""
    from drill_tools.bag import read_run_metadata
    o = Outcome("3", "standalone recorder, then mcap doctor (pymcap-cli)",
                "doctor exit 0, no error; run metadata: parameters, git revision, machine")
    bag = work / "standalone"
    with processes.Group(work / "standalone_logs") as g:
        rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
        g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "clock_mode:=lockstep", "-p", "duration:=3.0",
                "-p", "initial_torque:=3300.0", "-p", "recorder:=drill_recorder")
        g.procs["plant"].wait(60)
        rec_code = processes.stop(rec)
    doctor = _run([str(Path(sys.executable).parent / "pymcap-cli"), "doctor", str(bag / "standalone_0.mcap")])
    meta = read_run_metadata(bag)
    o.exit_code = doctor.returncode
    o.states_recorded = read_integrity(bag).get("states_recorded")
    text = " ".join(doctor.stdout.split())
    errors, warnings = (int(m.group(1)) if m else 0 for m in (re.search(r"(\d+) errors?\b", text),
                                                              re.search(r"(\d+) warnings?\b", text)))
    o.ok = doctor.returncode == 0 and errors == 0 and warnings == 0 and rec_code == 0 \
        and all(k in meta for k in ("git_revision", "machine", "recorder_parameters"))
    o.observed = f"doctor exit {doctor.returncode}, {errors} errors, {warnings} warnings; metadata keys {sorted(meta)}"
    return o


# -- 4. graph integrity -----------------------------------------------------------------------------
def second_plant_refused(work: Path) -> Outcome:
    o = Outcome("4", "a second plant started in the same domain", "the second exits 2 with a clear message; "
                                                                   "the first runs on")
    with processes.Group(work / "two_plants_logs") as g:
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
        first = g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0")
        g.wait_log("plant", "plant liu", 30)
        second = g.start("plant2", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0")
        code = second.wait(30)
        alive = first.poll() is None
        log = g.log("plant2")
    o.exit_code = code
    o.ok = code == 2 and alive and "another node named 'drill_plant'" in log
    o.observed = f"second plant exit {code}; first still running: {alive}; " + \
        next((ln.split("]: ", 1)[-1] for ln in log.splitlines() if "another node named" in ln), "")[:100]
    return o


def duplicate_controller_refused(work: Path) -> Outcome:
    o = Outcome("4", "two controller nodes with the same name", "the second exits 2 with a clear message")
    with processes.Group(work / "dup_logs") as g:
        g.start("smc3", "drill_controller", "smc3")
        g.wait_log("smc3", "ready", 30)
        second = g.start("smc3_b", "drill_controller", "smc3")
        code = second.wait(30)
        log = g.log("smc3_b")
    o.exit_code = code
    o.ok = code == 2 and "another node named 'smc3'" in log
    o.observed = f"second smc3 exit {code}; " + next((ln.split("]: ", 1)[-1] for ln in log.splitlines()
                                                     if "another node" in ln), "")[:100]
    return o


def misbehaving_controller(work: Path) -> Outcome:
    """The active controller answers each state three times: correct, again, and for the next state."""
    from drill_bringup.scenario_runner import run_scenario
    from drill_msgs.msg import DrillState
    o = Outcome("4", "active controller sends a second answer and an answer to the next state (lockstep)",
                "first answer wins; duplicates and premature answers counted and flagged in faults")
    sc = _scenario(name="misbehave", duration=5.0, controllers={"rogue": {"law": "constant"}},
                   timeline=[{"time": 0.0, "activate": "rogue"}])
    sc.controllers = {}  # no well-behaved rogue: the attacker is the only node of that name
    bag = run_scenario(sc, "lockstep", work / "misbehave",
                       companions=[("drill_studies.attack_nodes", ["misbehave", "--as", "rogue",
                                                                   "--torque", "3300"])])
    st = _states(bag)
    c = _counters(bag)
    flagged = sum(bool(m.faults & DrillState.FAULT_COMMAND_SEQUENCE) for m in st)
    o.states_recorded, o.states_expected = len(st), 501
    o.ok = all(m.applied_torque == 3300.0 for m in st[1:]) and c.get("commands_duplicate", 0) >= 450 \
        and c.get("commands_future", 0) >= 450 and flagged >= 450
    o.observed = (f"applied torque always 3300: {all(m.applied_torque == 3300.0 for m in st[1:])}; "
                  f"duplicates {c.get('commands_duplicate')}, premature {c.get('commands_future')}, "
                  f"states flagged {flagged}")
    return o


# -- 5, 6. flood and realtime start -----------------------------------------------------------------
def flood_from_inactive(work: Path) -> Outcome:
    """20,000 commands from an inactive controller while the realtime loop runs with fallback zero."""
    from drill_msgs.msg import DrillState, RunStatus
    from drill_plant.qos import LATCHED_QOS, WATCH_QOS
    from drill_tools.listener import Listener
    o = Outcome("5", "an inactive controller floods 20,000 commands (realtime 100 Hz, fallback zero)",
                "the active controller's commands get through: at most one watchdog episode and under 5 % of the "
                "states in fallback (before the pacer: 17 % with catch-up bursts; with the filter in the plant's "
                "reader 27 %; quiet runs have none; with one core busy a starved controller was late by itself "
                "once, 30 steps); the content filter keeps the flood out of the plant's queue, but its DDS "
                "traffic still passes the plant's receive path (the flooder runs at nice 19: on one host its CPU, "
                "not its traffic, would starve the loop); the plant's own overruns are counted and blame no one")
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS), "/drill/run_status": (RunStatus, LATCHED_QOS)},
                   name="reliability_listener")
    try:
        with processes.Group(work / "flood_logs") as g:
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
            flood = g.start_module("flooder", "drill_studies.attack_nodes", "flood", "--as", "idle",
                                   "--count", "20000")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0",
                    "-p", "fallback:=zero", "-p", "duration:=8.0")
            code = g.procs["plant"].wait(60)
            lis.wait_for(lambda: lis.get("/drill/run_status") and lis.get("/drill/run_status")[-1].state == 2,
                         10, "final status")
            flood_alive = flood.poll() is None
            flooded = "flooded 20000 commands" in g.log("flooder")
    finally:
        lis.close()
    c = json.loads(lis.get("/drill/run_status")[-1].counters)
    o.exit_code, o.fallback_steps = code, c.get("fallback_steps")
    o.ok = code == 0 and c.get("timeouts", 99) <= 1 and c.get("fallback_steps", 999) < 0.05 * 801 \
        and flood_alive and flooded
    o.observed = f"20,000 commands flooded during the run: {flooded}; watchdog episodes {c.get('timeouts')}, " \
                 f"fallback steps {c.get('fallback_steps')}, overruns {c.get('overruns')}, plant exit {code}"
    return o


def realtime_start_waits(work: Path) -> Outcome:
    """Realtime plant started 2 s before its controller, with a recorder expected."""
    from drill_msgs.msg import DrillState
    o = Outcome("6", "realtime plant started 2 s before its controller, recorder expected",
                "state 0 is recorded and answered: no state of the run in fallback (the clock starts once state "
                "0 is answered, and the plant's own overruns blame no one)")
    bag = work / "rt_start"
    with processes.Group(work / "rt_start_logs") as g:
        rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
        plant = g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0",
                        "-p", "duration:=3.0", "-p", "recorder:=drill_recorder")
        g.wait_log("plant", "plant liu", 30)
        time.sleep(2.0)  # the fault: the controller comes late
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
        code = plant.wait(60)
        rec_code = processes.stop(rec)
    st = _states(bag)
    c = _counters(bag)
    timed_out = [bool(m.faults & DrillState.FAULT_COMMAND_TIMEOUT) for m in st]
    fallback = sum(timed_out)
    o.states_recorded, o.states_expected, o.exit_code, o.fallback_steps = len(st), 301, code, fallback
    o.ok = code == 0 and rec_code == 0 and bool(st) and st[0].sequence == 0 and len(st) == 301 and fallback == 0
    o.observed = f"first recorded state {st[0].sequence if st else None}, {len(st)}/301 states, " \
                 f"{fallback} in fallback ({c.get('timeouts')} watchdog episode(s), {c.get('overruns')} " \
                 f"overrun(s)), plant exit {code}"
    return o


# -- 7. parameters ------------------------------------------------------------------------------------
PARAMETER_CASES = [
    # (executable, args, expected exit, text in the output)
    (("drill_plant", "plant"), ["-p", "n_pipes:=2.0"], 2, "parameter n_pipes must be an integer"),
    (("drill_plant", "plant"), ["-p", "duration:=-1.0"], 2, "parameter duration must be a finite number >= 0"),
    (("drill_plant", "plant"), ["-p", "max_weight_on_bit:=nan"], 2, "max_weight_on_bit must be a finite number"),
    (("drill_plant", "plant"), ["-p", "initial_weight_on_bit:=600000.0"], 2, "above max_weight_on_bit"),
    (("drill_plant", "plant"), ["-p", "step:=0.05"], 2, "must not exceed the control period"),
    (("drill_plant", "plant"), ["-p", "initial_controller:=" + "x" * 100000], 2, "must be a node name"),
    (("drill_plant", "plant"), ["-p", "clock_mode:=3"], 2, "parameter clock_mode must be a string"),
    (("drill_controller", "smc3"), ["-p", "surface_gain:=fast"], 2, "parameter surface_gain must be a number"),
    (("drill_controller", "smc3"), ["-p", "gains_file:=/nonexistent.yaml"], 2, "parameter gains_file: cannot read"),
]


def parameter_errors(work: Path) -> Outcome:
    """Wrong types and values: one line naming the parameter, exit 2; integers accepted for floats."""
    o = Outcome("7", f"{len(PARAMETER_CASES)} bad parameters; ints for float parameters",
                "one line naming the parameter and exit 2 (no traceback); publish_rate:=100 and "
                "target_speed:=3 accepted")
    bad = []
    for (pkg, exe), args, code, text in PARAMETER_CASES:
        r = _run([_exe(pkg, exe), "--ros-args", *args], timeout=30)
        out = r.stdout + r.stderr
        if r.returncode != code or text not in out or "Traceback" in out:
            bad.append(f"{exe} {args[1][:40]}: exit {r.returncode}, {out.strip()[:120]!r}")
    params_file = work / "bad_params.yaml"
    params_file.write_text("drill_plant:\n  ros__parameters:\n    publish_rate: fast\n")
    r = _run([_exe("drill_plant", "plant"), "--ros-args", "--params-file", str(params_file)], timeout=30)
    if r.returncode != 2 or "parameter publish_rate must be a number" not in r.stderr:
        bad.append(f"params file: exit {r.returncode}, {r.stderr.strip()[:120]!r}")
    # integers where floats are declared: accepted (the nodes start; the plant runs a short lockstep run)
    with processes.Group(work / "int_params_logs") as g:
        g.start("smc3", "drill_controller", "smc3", "--ros-args", "-p", "target_speed:=3")
        plant = g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "publish_rate:=100",
                        "-p", "clock_mode:=lockstep", "-p", "duration:=1", "-p", "initial_controller:=smc3")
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
    """ros2 param set: a gain takes effect at the next state and is recorded; a bad one and a plant one refused."""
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
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
            g.start("smc3", "drill_controller", "smc3")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0",
                    "-p", "recorder:=drill_recorder")
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 20, 30, "states")
            ok_set = _set_parameter(lis, "constant", "torque", 5000)  # an integer, as users type it
            if not ok_set.successful:
                raise RuntimeError(f"torque change refused: {ok_set.reason}")
            lis.wait_for(lambda: lis.get("/drill/state")[-1].applied_torque == 5000.0, 10, "new torque applied")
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


# -- 8. tools on bad input ---------------------------------------------------------------------------------
def tools_on_bad_input(work: Path) -> Outcome:
    """Bag tools on zero-byte, truncated and random files; replay of a missing topic; plant overrides."""
    from drill_bringup.scenario_runner import run_scenario
    o = Outcome("8", "hil_regression/replay/report on broken bags; scenario with a bit_inertia override; "
                     "a second /drill/start",
                "one-line error, exit 2, no traceback; the override runs; the second start is refused")
    example = Path(__file__).resolve().parents[5] / "bags" / "examples" / "example_smc3_switch"
    if not example.exists():  # installed elsewhere: the repo's example bag
        example = Path.cwd() / "bags" / "examples" / "example_smc3_switch"
    data = (example / "example_smc3_switch_0.mcap").read_bytes()
    files = {"zero": b"", "truncated": data[: len(data) // 3], "random": random.Random(1).randbytes(50000)}
    bad = []
    for name, content in files.items():
        d = work / f"broken_{name}"
        d.mkdir(exist_ok=True)
        (d / f"broken_{name}_0.mcap").write_bytes(content)
        for pkg, exe, extra in (("drill_bringup", "hil_regression", ["--controller", "smc3"]),
                                ("drill_tools", "replay", [])):
            r = _run([_exe(pkg, exe), str(d), *extra], timeout=60)
            if r.returncode != 2 or "Traceback" in r.stderr or not r.stderr.strip():
                bad.append(f"{exe} on {name}: exit {r.returncode} {r.stderr.strip()[-100:]!r}")
    r = _run([_exe("drill_tools", "replay"), str(example), "--topics", "/nosuch"], timeout=60)
    if r.returncode != 2 or "cannot replay ['/nosuch']" not in r.stderr:
        bad.append(f"replay --topics /nosuch: exit {r.returncode} {r.stderr.strip()[-100:]!r}")
    sc = _scenario(name="override", duration=2.0, plant={"preset": "liu", "step": 0.01,
                                                          "overrides": {"bit_inertia": 500.0}},
                   timeline=[{"time": 0.0, "activate": "constant"}, {"time": 1.0, "activate": "smc3"}])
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
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=3300.0",
                    "-p", "wait_for_start:=true")
            first = lis.start_plant()
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 100, 30, "states")
            second = lis.call(Trigger, "/drill/start", Trigger.Request())
            n0, t0 = lis.get("/drill/state")[-1].sequence, time.monotonic()
            lis.wait_for(lambda: lis.get("/drill/state")[-1].sequence > n0 + 100, 10, "100 more states")
            rate = (lis.get("/drill/state")[-1].sequence - n0) / (time.monotonic() - t0)
    finally:
        lis.close()
    if not first or second.success or rate < 70:
        return f"second /drill/start: first {first}, second {second.success} ({second.message}), " \
               f"rate after it {rate:.0f} Hz"
    return None


def _start_when_watched(lis) -> None:
    """Start a plant (``wait_for_start``) once the listener is matched to its state stream."""
    lis.wait_matched("/drill/state")
    if not lis.start_plant():
        raise RuntimeError("the plant refused /drill/start")


# -- 10. a lossy link -----------------------------------------------------------------------------------
LOSS_PROBABILITIES = (0.001, 0.01, 0.05, 0.2)


def netns_unavailable() -> str | None:
    """Why the lossy-link study cannot run here (None: it can)."""
    import shutil
    if os.geteuid() != 0:
        return "needs root (ip netns, iptables)"
    for tool in ("ip", "iptables", "unshare"):
        if shutil.which(tool) is None:
            return f"{tool} not installed (Debian packages iproute2, iptables, util-linux)"
    return None


class LossyNamespace:
    """A network namespace of our own with only loopback, dropping UDP on it at random with iptables."""

    def __init__(self) -> None:
        self.name = f"drill_loss_{os.getpid()}"

    def __enter__(self) -> "LossyNamespace":
        subprocess.run(["ip", "netns", "add", self.name], check=True, capture_output=True)
        self._ns(["ip", "link", "set", "lo", "up"])
        return self

    def _ns(self, cmd: list[str]) -> subprocess.CompletedProcess:
        return subprocess.run(["ip", "netns", "exec", self.name, *cmd], check=True, capture_output=True, text=True)

    def set_loss(self, probability: float) -> None:
        self._ns(["iptables", "-F", "INPUT"])
        if probability > 0:
            self._ns(["iptables", "-A", "INPUT", "-i", "lo", "-p", "udp", "-m", "statistic", "--mode", "random",
                      "--probability", f"{probability:g}", "-j", "DROP"])

    def dropped(self) -> int:
        out = self._ns(["iptables", "-L", "INPUT", "-v", "-x", "-n"]).stdout.splitlines()
        return sum(int(ln.split()[0]) for ln in out[2:] if "DROP" in ln)

    def udp_datagrams(self) -> int:
        """UDP datagrams delivered in this namespace so far (its /proc/net/snmp ``Udp: InDatagrams``)."""
        rows = [ln.split() for ln in self._ns(["cat", "/proc/net/snmp"]).stdout.splitlines() if ln.startswith("Udp:")]
        return int(rows[1][rows[0].index("InDatagrams")])

    def run(self, args: list[str], timeout: float, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
        """A command inside the namespace, on UDP only.

        rmw_fastrtps with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` always adds Fast DDS's
        shared-memory transport (``FASTDDS_BUILTIN_TRANSPORTS`` and XML profiles do not remove it),
        and a network namespace shares /dev/shm: samples would ride shared memory, past iptables.
        The command therefore runs in a mount namespace of its own whose /dev/shm is an empty
        read-only tmpfs: every participant fails to register the SHM transport (Fast DDS logs
        "Unable to Register SHM Transport") and talks UDP over this namespace's loopback, data
        and discovery alike. The mount is private to the command; the host's /dev/shm is untouched.
        """
        inner = 'mount -t tmpfs -o ro,size=4k drill_no_shm /dev/shm && exec "$@"'
        return subprocess.run(["ip", "netns", "exec", self.name, "unshare", "--mount", "--propagation", "private",
                               "sh", "-c", inner, "sh", *args], capture_output=True, text=True,
                              env=processes.node_env(env), timeout=timeout)

    def __exit__(self, *exc) -> None:
        subprocess.run(["ip", "netns", "delete", self.name], capture_output=True)


def _latencies_ms(bag: Path) -> tuple[float, float]:
    """State-to-answer latency the recorder measured on its wall clock: 99th percentile and maximum [ms]."""
    lat = read_integrity(bag).get("state_to_command_ms") or {}
    p99, mx = lat.get("p99"), lat.get("max")
    return (float("nan") if p99 is None else float(p99), float("nan") if mx is None else float(mx))


def lossy_link_profile() -> Path:
    """The Fast DDS profile for a lossy link (20 ms heartbeats): share/drill_bringup/config."""
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory("drill_bringup")) / "config" / "fastdds_lossy_link.xml"


# the Fast DDS defaults are shown once, at this loss, to say why the profile is needed
DEFAULTS_LOSS = 0.05


def lossy_link(work: Path, probabilities=LOSS_PROBABILITIES,
               modes: tuple[str, ...] = ("lockstep", "realtime", "realtime 1 kHz",
                                         "lockstep, Fast DDS defaults", "realtime, Fast DDS defaults")) -> Outcome:
    """Plant, controllers and recorder over UDP on a loopback that drops packets at random.

    Every mode but the "Fast DDS defaults" ones runs with :func:`lossy_link_profile`; those two run
    the clean link and ``DEFAULTS_LOSS`` only, and are reported, not judged.
    """
    import yaml
    o = Outcome("10", "UDP loopback dropping packets at random (network namespace, iptables, no shared memory): "
                      + ", ".join(f"{p:.1%}" for p in probabilities),
                "lockstep: bit-identical to the clean run up to 5 %, bag complete (beyond: any difference "
                "flagged as a timeout); realtime: degrades measurably and reports what it lost")
    why = netns_unavailable()
    if why:
        o.observed = f"not run: {why}"
        o.details["skipped"] = why
        return o
    profile = {"FASTDDS_DEFAULT_PROFILES_FILE": str(lossy_link_profile())}
    # a switch changes the plant's content filter, which reaches the incoming controller's writer by
    # (lossy) discovery: lockstep waits longer than a discovery repair (PDP announces every 3 s)
    lossy_lockstep = {**LOCKSTEP_SHORT, "plant": {**LOCKSTEP_SHORT["plant"], "node": {"lockstep_timeout": 10.0}}}
    files = {"lockstep": (lossy_lockstep, "lockstep"), "realtime": (LOCKSTEP_SHORT, "realtime"),
             # 1 kHz: the watchdog (3 periods) is 3 ms, shorter than a DDS repair may take
             "realtime 1 kHz": ({**LOCKSTEP_SHORT, "duration": 3.0, "control_period": 0.001,
                                 "plant": {"preset": "liu", "step": 0.001},
                                 "timeline": [{"time": 0.0, "activate": "constant"}, {"time": 1.0, "activate": "smc3"},
                                              {"time": 2.0, "weight_on_bit": 40000.0}]}, "realtime")}
    rows, problems = [], []
    refs: dict[str, list] = {}
    with LossyNamespace() as ns:
        for mode in modes:
            defaults = mode.endswith(", Fast DDS defaults")
            spec, clock = files[mode.removesuffix(", Fast DDS defaults")]
            sc_file = work / f"lossy_{clock}_{spec['control_period']:g}.yaml"
            sc_file.write_text(yaml.safe_dump(spec, sort_keys=False))
            expected = int(round(spec["duration"] / spec["control_period"])) + 1
            for p in (0.0,) + ((DEFAULTS_LOSS,) if defaults else tuple(probabilities)):
                ns.set_loss(p)
                bag = work / f"{mode.replace(' ', '_').replace(',', '')}_{p:g}"
                t0, udp0 = time.monotonic(), ns.udp_datagrams()
                r = ns.run([_exe("drill_bringup", "scenario"), str(sc_file), "--mode", clock, "--bag", str(bag)],
                           timeout=600, env=None if defaults else profile)
                row = {"mode": mode, "loss": p, "states_expected": expected, "exit_code": r.returncode,
                       "dropped_packets": ns.dropped(), "udp_datagrams": ns.udp_datagrams() - udp0,
                       "wall_s": time.monotonic() - t0, "judged": not defaults,
                       # the runner's one-line verdict (the log tails it quotes follow it)
                       "error": ([ln for ln in r.stderr.splitlines() if ln.startswith("scenario:")]
                                 or r.stderr.strip().splitlines())[-1:]}
                try:
                    st = _states(bag)
                    verdict = read_integrity(bag)
                    counters = _counters(bag)
                    row.update(states=len(st), complete=verdict.get("complete"),
                               fallback_steps=counters.get("fallback_steps"), timeouts=counters.get("timeouts"),
                               problems=verdict.get("problems"))
                    row["latency_p99_ms"], row["latency_max_ms"] = _latencies_ms(bag)
                    stream = [(m.sequence, tuple(m.velocities), m.applied_torque) for m in st]
                    if clock == "lockstep":
                        refs.setdefault(clock, stream)
                        row["identical_to_clean"] = stream == refs[clock]
                except BagError as exc:
                    row.update(states=0, complete=False, error=[str(exc)[:200]])
                rows.append(row)
                if defaults:
                    continue
                if clock == "lockstep":
                    # required up to 5 % (issue 14); beyond, a lost exchange that DDS repairs only after
                    # lockstep_timeout must at least show as a flagged timeout, never as a silent difference
                    identical_or_flagged = row.get("identical_to_clean") or (p > 0.05 and (row.get("timeouts") or 0) > 0)
                    if not (r.returncode == 0 and row.get("complete") and identical_or_flagged):
                        # the runner's message quotes the logs: what a CI keeps of a failure
                        tail = "\n".join(r.stderr.strip().splitlines()[-60:])
                        problems.append(f"lockstep at {p:.1%}: exit {r.returncode}, identical "
                                        f"{row.get('identical_to_clean')}, complete {row.get('complete')}, "
                                        f"timeouts {row.get('timeouts')}, record problems {row.get('problems')}"
                                        f"\n{tail}")
                if clock == "realtime" and p <= 0.05 and r.returncode != 0 and row.get("complete"):
                    problems.append(f"realtime at {p:.1%} failed with a complete record: {row['error']}")
                # samples must ride UDP (state and answer, each heard by two readers, every step)
                if row["udp_datagrams"] < 2 * expected:
                    problems.append(f"{mode} at {p:.1%}: only {row['udp_datagrams']} UDP datagrams for {expected} "
                                    "states: the samples did not cross the lossy loopback")
    o.details["rows"] = rows
    judged = [r for r in rows if r["judged"]]
    o.states_expected = sum(r["states_expected"] for r in judged)
    o.states_recorded = sum(r.get("states", 0) for r in judged)
    o.ok = not problems
    o.observed = "; ".join(problems) if problems else "; ".join(
        f"{r['mode']} {r['loss']:.1%}: {r['dropped_packets']} of {r['udp_datagrams'] + r['dropped_packets']} "
        f"UDP packets dropped, {r.get('states')}/{r['states_expected']} states, "
        f"fallback {r.get('fallback_steps')}, p99 {r.get('latency_p99_ms', float('nan')):.1f} ms, "
        f"exit {r['exit_code']}" for r in rows if r["loss"] > 0)
    return o


ATTACKS: dict[str, Callable[[Path], Outcome]] = {
    "lockstep_1khz_complete": lockstep_1khz_complete,
    "recorder_paused": recorder_paused,
    "recorder_killed": recorder_killed,
    "divergence_fails_loudly": divergence_fails_loudly,
    "absurd_torque_saturates": absurd_torque_saturates,
    "spoofed_commands": spoofed_commands,
    "standalone_recorder_doctor": standalone_recorder_doctor,
    "second_plant_refused": second_plant_refused,
    "duplicate_controller_refused": duplicate_controller_refused,
    "misbehaving_controller": misbehaving_controller,
    "flood_from_inactive": flood_from_inactive,
    "realtime_start_waits": realtime_start_waits,
    "parameter_errors": parameter_errors,
    "parameter_changes": parameter_changes,
    "tools_on_bad_input": tools_on_bad_input,
    "lossy_link": lossy_link,
}


def run_attack(name: str, work: Path) -> Outcome:
    """Run one attack in ``work/<name>``; an exception is an outcome too (not ok)."""
    folder = work / name
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    try:
        o = ATTACKS[name](folder)
    except Exception as exc:  # noqa: BLE001 - reported, never hidden
        o = Outcome("?", name, "", ok=False, observed=f"{type(exc).__name__}: {exc}"[:300])
    o.wall_s = time.monotonic() - t0
    return o


def _load_hog() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def write_figure(results: dict[str, list[Outcome]], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [o.details.get("name", o.attack) for o in next(iter(results.values()))]
    fig, axes = plt.subplots(1, 2, figsize=(12, 6), sharey=True)
    for j, (label, outs) in enumerate(results.items()):
        ys = [i + 0.4 * (j - 0.5 * (len(results) - 1)) for i in range(len(outs))]
        frac = [o.states_recorded / o.states_expected if o.states_recorded is not None and o.states_expected
                else float("nan") for o in outs]
        colors = ["tab:green" if o.ok else "tab:red" for o in outs]
        kw = dict(height=0.38, color=colors, alpha=0.45 + 0.45 * j, edgecolor="black", label=label)
        axes[0].barh(ys, frac, **kw)
        axes[1].barh(ys, [o.exit_code or 0 for o in outs], **kw)
        for y, o in zip(ys, outs):
            if o.fallback_steps is not None:
                axes[1].text((o.exit_code or 0) + 0.05, y, f"fallback steps: {o.fallback_steps}", va="center",
                             fontsize=7)
    axes[0].set_yticks(range(len(names)), names)
    axes[0].invert_yaxis()
    axes[0].set_xlabel("states recorded / expected (attacks that record)")
    axes[0].set_xlim(0, 1.05)
    axes[1].set_xlabel("exit code of the process that must say so (0: success); green: as required, red: not")
    axes[1].set_xlim(0, 4)
    axes[0].legend(loc="lower left", fontsize=8)
    fig.suptitle("Reliability study: every attack (lighter: quiet machine, darker: one core busy)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_loss_figure(o: Outcome, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = o.details["rows"]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    markers = {"lockstep": "o", "realtime": "s", "realtime 1 kHz": "^"}
    for mode in dict.fromkeys(r["mode"] for r in rows):
        rs = [r for r in rows if r["mode"] == mode]
        base = mode.removesuffix(", Fast DDS defaults")
        # the Fast DDS defaults (3 s heartbeats) dashed, beside the profile's solid lines
        kw = dict(marker=markers.get(base, "x"), label=mode, linestyle="--" if base != mode else "-")
        x = [100 * r["loss"] for r in rs]
        axes[0].plot(x, [(r.get("states") or 0) / r["states_expected"] for r in rs], **kw)
        axes[1].plot(x, [r.get("fallback_steps") or 0 for r in rs], **kw)
        axes[2].plot(x, [r.get("latency_p99_ms") for r in rs], **kw)
    axes[2].set_yscale("log")
    for ax, title in zip(axes, ("states recorded / expected", "steps in fallback", "state -> answer p99 [ms]")):
        ax.set_xlabel("UDP packets dropped [%]")
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _hostile_section(hostile: list[dict] | None) -> list[str]:
    """Counts by area of the hostile-input study (drill_studies.hostile), as last run."""
    if not hostile:
        return []
    total, held = sum(r["cases"] for r in hostile), sum(r["held"] for r in hostile)
    lines = [f"## Hostile input: {held} of {total} refused as required", "",
             "Files, flags, requests and bags a careless or malicious user hands the tools (`ros2 run "
             "drill_studies hostile`, every case in docs/hostile_input.md and in `tests/test_hostile.py`): "
             "each must give the documented exit code and a one-line reason, no traceback, within 60 s.", "",
             "| area | cases | refused as required | not |", "|---|---:|---:|---|"]
    lines += [f"| {r['area']} | {r['cases']} | {r['held']} | {', '.join(r['failed']) or '-'} |" for r in hostile]
    return lines + [""]


def write_doc(results: dict[str, list[Outcome]], out: Path, command: str, mach: dict,
              hostile: list[dict] | None = None) -> Path:
    lines = ["# Reliability: attacks and faults, and what the system does", "",
             f"Generated by `{command}` on {mach['cpu']} ({mach['cores']} cores), {mach['date']}; "
             f"rclpy {mach['versions'].get('ros-rclpy')}. Every row is a real run of the nodes as processes "
             "(loopback only, own ROS domain), judged by what a user sees: exit codes, the bag and its "
             "integrity verdict, the plant's counters and logs. The same functions are asserted by "
             "`tests/test_reliability.py`.", "",
             "![states recorded of expected, exit codes and fallback steps per attack](figures/reliability/reliability.png)", ""]
    lines += _hostile_section(hostile)
    for label, outs in results.items():
        n_ok = sum(o.ok for o in outs)
        lines += [f"## {label}: {n_ok} of {len(outs)} as required", "",
                  "| item | attack | required | as required | states recorded / expected | fallback steps "
                  "| exit code | observed | wall [s] | run at |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for o in outs:
            rec = f"{'-' if o.states_recorded is None else o.states_recorded}" + \
                (f" / {o.states_expected}" if o.states_expected else "")
            lines.append(f"| {o.item} | {o.attack} | {o.expected} | {'yes' if o.ok else '**NO**'} | {rec} | "
                         f"{'-' if o.fallback_steps is None else o.fallback_steps} | "
                         f"{'-' if o.exit_code is None else o.exit_code} | {o.observed.replace('|', '/')} | "
                         f"{o.wall_s:.1f} | {o.details.get('ran', '')} |")
        lines.append("")
        for o in outs:
            if o.details.get("rows"):
                lines += [f"### Lossy link ({label})", "",
                          "Plant, controllers, recorder and runner in a network namespace of the study's own "
                          "(loopback only), iptables dropping UDP packets on that loopback at random, and no "
                          "shared memory: every process sees an empty read-only /dev/shm (a mount namespace of "
                          "its own), so Fast DDS cannot register its shared-memory transport, which rmw_fastrtps "
                          "adds with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` whatever `FASTDDS_BUILTIN_TRANSPORTS` "
                          "or an XML profile say, and every sample crosses the lossy loopback as UDP (column "
                          "\"UDP datagrams\": at least five per step). Rows marked *Fast DDS defaults* run "
                          "without a profile: a reliable stream repairs a lost sample at the writer's next "
                          "heartbeat, every 3 s by default, and in-order delivery holds back every sample after "
                          "it, so one lost packet stalls the loop for up to 3 s: lockstep crawls (the runner "
                          "gives up, exit 1, the record says how far it got) and realtime spends most of the run "
                          "in fallback. The other rows run with `config/fastdds_lossy_link.xml` (20 ms "
                          "heartbeats, immediate answers to them). Not judged: the defaults rows. The "
                          "Fig. 9-like scenario "
                          "(constant, switch to SMC-III at 4 s, WOB step at 7 s, 10 s).", "",
                          f"![lossy link](figures/reliability/lossy_link_{'loaded' if 'busy' in label else 'quiet'}.png)",
                          "",
                          "| mode | loss | UDP datagrams delivered / dropped | states recorded / expected | record complete "
                          "| identical to clean | watchdog episodes | fallback steps | state->answer p99 / max [ms] "
                          "| exit | wall [s] |",
                          "|---|---|---|---|---|---|---|---|---|---|---|"]
                for r in o.details["rows"]:
                    mode = r["mode"] if r.get("judged", True) else f"*{r['mode']}*"
                    lines.append(f"| {mode} | {r['loss']:.1%} | {r.get('udp_datagrams', '-')} / "
                                 f"{r['dropped_packets']} | {r.get('states')} / "
                                 f"{r.get('states_expected')} | "
                                 f"{r.get('complete')} | {r.get('identical_to_clean', '-')} | {r.get('timeouts')} | "
                                 f"{r.get('fallback_steps')} | {r.get('latency_p99_ms', float('nan')):.1f} / "
                                 f"{r.get('latency_max_ms', float('nan')):.1f} | "
                                 f"{r['exit_code']} | {r['wall_s']:.0f} |")
                lines.append("")
    lines += [GUARANTEES, ""]
    path = out / "reliability.md"
    path.write_text("\n".join(lines))
    return path


GUARANTEES = """## The design behind the rows

**Nothing recorded is lost silently.** The recorder reads the plant's durable record path
(`/drill/record/{state,clock,torque_cmd}`: the bytes of every state and clock sample the plant
publishes and of every command it receives; `drill_plant.qos.RECORD_STREAM_QOS`), whose writers keep
512 samples; a reliable KEEP_LAST writer drops a sample a reader has not acknowledged only once 512
newer ones exist. The live streams are volatile: no late joiner gets a burst of history. The recorder reports its progress on
`/drill/recorder_status` at least every 16 states; a lockstep plant started with
`recorder:=drill_recorder` (the scenario runner does this) never publishes more than
`recorder_window` (64) states ahead of what the recorder has written with every answer (each state up
to `answered_through_sequence` is recorded with its active controller's answer or a flagged timeout;
the record path's durable history of 512 reaches the recorder whenever its match completes, and a
controller never needs to match the recorder at all), so it waits for a slow
recorder instead of outrunning it (row "recorder frozen"), and fails with exit code 1 when the
recorder makes no progress for `recorder_timeout` (row "recorder killed"). A recorder reports
itself matched to the plant's record path before the first state goes out, so the head of the run
is recorded too. At the end the plant waits
until the recorder confirms the last state and its answer. The recorder checks every message: DDS
publication sequence numbers per writer (a jump is a loss in transit), the state sequence (head,
gaps, tail against the plant's final `RunStatus`), and in lockstep that every state has its
controller's answer unless the plant flagged a timeout. Its verdict goes into the bag (MCAP
metadata `drill_integrity`, and `custom_data` in metadata.yaml) and its exit code (3: incomplete).
A realtime run does not wait for the recorder; what it loses is counted and reported the same way.

**No false success.** The plant publishes its `RunStatus` (latched `/drill/run_status`): completed,
or failed with the reason (divergence, recorder lost, a second plant). A failed run exits 1 (2 for a
refused second plant); `scenario` exits 1 with the reason and the bag path, and the bag holds the
final status. The drive has a default torque limit of +-60 kN m (`max_torque`, `min_torque`; a top
drive's rating), every limited step is flagged `FAULT_TORQUE_SATURATED` and counted.

**Who may drive.** A command counts only if it names the active controller, its publisher belongs to
the node of that name (DDS publisher GID matched against the graph), it answers the newest state
once (a second answer and an answer to a state not yet published are refused, counted and flagged
`FAULT_COMMAND_SEQUENCE`), and it carries the stamp of the state it answers. Only the active
controller's commands reach the plant's queue (a DDS content filter on `controller`, which Fast DDS
evaluates in each writer), so a flood from other controllers cannot crowd them out. A second plant, or a second controller of one name, hears
the first one's latched announcement on `/drill/announce` and exits 2.

**What this is not: authentication.** DDS without security authenticates nobody: any process in
the domain can create a node with the active controller's name before it starts, or publish on any
topic. The checks above stop mistakes and naive attacks (a wrong name, a duplicate, a replayed or
premature answer, a flood), not an adversary. The remedy is SROS2 (DDS-Security: authentication,
access control per topic, encryption) with one enclave per node:
`ros2 security create_keystore keys`, `ros2 security create_enclave keys /drill/plant` (and one per
controller and the recorder), then every process with `ROS_SECURITY_KEYSTORE=keys
ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce` and `--ros-args --enclave /drill/plant`.
**It cannot run here:** the Fast DDS 3.2.2 library in the PyPI wheels is built without the security
plugins (`nm -D libfastdds.so` shows no PKI-DH, permissions or AES-GCM symbols) and `sros2` (the
`ros2 security` tools) is not on PyPI. On a ROS 2 install with security enabled the graph runs
unchanged under enclaves; we have not been able to test that.

**Discovery is per pair, and a spectator is not waited for.** DDS matches each reader with each
writer on its own, and with one core busy one pair can match a second or more after another. The
plant starts when its active controller (and the recorder it names) are matched, so nothing a run
must have is lost to this; a spectator that matches later (the live view, an echo) misses the start
of the run. That was the one-way silence the benchmark saw with one core busy: a 0.46 s lockstep run
ended before the view had matched the new plant's state writer, while the view had long been matched
to the controller (it sent on 115 commands and no state; the plant and view logs were kept). To watch
a whole run, start the plant with `wait_for_start:=true` and call `/drill/start` once `live` logs
`/drill/state: 1 publisher(s) matched`, as the benchmark now does. An earlier guess blamed Fast DDS's
shared-memory health check (a port whose listener is starved past `healthy_check_timeout_ms`, 1 s,
is taken for dead and made anew). It is withdrawn: freezing a listener (SIGSTOP) for 1 to 5 s, with
its writer running or started while it was frozen, never stopped delivery for good (it resumed each
time), and a 3 s timeout (an XML profile) did not slow matching: two-node matches took 0.2-1.2 s
in 8 runs with it, 0.2-0.6 s in 8 without. Once, three stops
ago, a recorder got every state and no command for 10 s; its logs were not kept and the cause is not
known. The lockstep plant failed that run (exit 1): loud, not lost.

**The test suite under load.** `make test`, and `.ci/run` on a fresh clone, are run with one core kept
busy (`python3 -c "while True: pass"`): 5 of 5 fresh-clone runs passed on 2026-12-15 (commit 1e48cca,
416-452 s each). What such runs found, each fixed where it was wrong: the recorder logged a state at
the next step's time when its executor took `/clock` first (now each message at its own stamp: one
lockstep run has the same log times whatever the load); the live view's rate limiter dropped states
queued during a stall (its burst is now half a second); the benchmark started a short run before the
view had matched the plant (above); the killed-controller test timed the watchdog from what a lagging
listener had seen, then from the stamp of a late answer, instead of from when the plant took the last
answer (the plant's warning now says when); a `/drill/start` whose answer was lost (judged by the
plant's run status); the Foxglove decoding test compared Foxglove's file order with our log-time
order; two test sessions on one machine could take one domain (each test now locks its domain).

**Parameters.** Every parameter is declared with a description and, where a change while running is
not supported (all of the plant's, a controller's name, period and gains file), `read_only`:
`ros2 param set` is refused with the reason. A controller's gains may change while it runs: the
new set is validated by building the law (a bad value is refused with the law's message) and takes
effect at the next state, with the law's integrals kept; the change is logged and recorded
(`/parameter_events` is in every bag). Integers are accepted where a number is declared, both as
`-p name:=100` and in `ros2 param set`.

**A lossy link.** The lossy-link rows run every process inside a network namespace the study
creates (`ip netns add`, loopback only, deleted afterwards) and a mount namespace whose /dev/shm is
an empty read-only tmpfs, so Fast DDS runs on UDP alone, data and discovery, and iptables drops
that loopback's UDP packets at random (`-m statistic --mode random`); nothing leaves the namespace.
Reliable DDS repairs a lost sample when a heartbeat of its writer reveals the gap, and delivers in
order, so what a loss costs is the heartbeat period: 3 s with the Fast DDS defaults (the rows
marked so: lockstep crawls and the runner gives up, realtime runs mostly on fallback torque), 20 ms
with the profile `drill_bringup/config/fastdds_lossy_link.xml`, which a rig on a lossy link should
use (`FASTDDS_DEFAULT_PROFILES_FILE=ros2_ws/install/drill_bringup/share/drill_bringup/config/fastdds_lossy_link.xml`
for every process). In lockstep the plant also sends an unanswered state again, identical, every
`lockstep_resend` (0.2 s) and the controller answers a repeated state with its cached command: a
lost exchange costs time, never a different run. Only an exchange still missing after
`lockstep_timeout` (10 s in these rows: a controller switch changes the plant's content filter,
which reaches the incoming controller's writer by discovery, itself lossy) runs on the fallback
torque, and then it is flagged and counted. Required (issue 14): bit-identical and complete up to
5 % loss; 20 % is shown to find the limits. Realtime runs cannot wait: read their rows for watchdog
episodes, fallback steps and the state-to-answer latency the recorder measured on its wall clock
(bags are on simulated time); at 1 kHz the watchdog is 3 ms, shorter than any repair, so compare
each row with the clean one. A run whose record lost messages says so (verdict and exit code). The
tests run the 5 % case with the profile (`tests/test_reliability.py`) and skip, saying why, where `ip`, `iptables` or root are missing.
"""


@interruptible("reliability", "its nodes are stopped")
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs", help="folder for reliability.md/.json and figures/")
    ap.add_argument("--work", default=None, help="folder for the runs' bags and logs (default: a temp folder)")
    ap.add_argument("--load", action="store_true", help="run every attack again with one core kept busy")
    ap.add_argument("--only", nargs="*", default=None, choices=sorted(ATTACKS), help="run only these attacks")
    ap.add_argument("--render", action="store_true",
                    help="only write the doc and figures again from OUT/reliability.json (no runs)")
    ap.add_argument("--hostile-only", action="store_true",
                    help="run only the hostile-input study; the attacks keep their results in OUT/reliability.json")
    args = ap.parse_args(argv)
    import tempfile
    if args.render or args.hostile_only:
        data = json.loads((Path(args.out) / "reliability.json").read_text())
        if args.hostile_only:
            data["hostile"] = _run_hostile()
            (Path(args.out) / "reliability.json").write_text(json.dumps(data, indent=1))
        results = {k: [Outcome(**d) for d in v] for k, v in data["results"].items()}
        _write_outputs(results, Path(args.out), data["machine"], data.get("command", "ros2 run drill_studies reliability"),
                       data.get("hostile"))
        return 0 if all(o.ok for outs in results.values() for o in outs) else 1
    out = Path(args.out)
    work = Path(args.work or tempfile.mkdtemp(prefix="drill_reliability_"))
    names = args.only or list(ATTACKS)
    results: dict[str, list[Outcome]] = {}
    for label, loaded in [("quiet machine", False)] + ([("one core busy", True)] if args.load else []):
        hog = _load_hog() if loaded else None
        outs = []
        try:
            for name in names:
                o = run_attack(name, work / ("loaded" if loaded else "quiet"))
                o.details["name"] = name
                o.details["ran"] = time.strftime("%Y-%m-%d %H:%M")
                outs.append(o)
                print(f"[{label}] {name}: {'ok' if o.ok else 'NOT AS REQUIRED'} ({o.wall_s:.1f} s) {o.observed}",
                      flush=True)
        finally:
            if hog is not None:
                processes.stop(hog)
        results[label] = outs
    mach = machine()
    out.mkdir(parents=True, exist_ok=True)
    previous = out / "reliability.json"
    if args.only and previous.exists():
        # rerun of some attacks: the others keep their last results (their rows say when they ran)
        old = json.loads(previous.read_text())["results"]
        for label, outs in old.items():
            fresh = {o.details["name"]: o for o in results.get(label, [])}
            results[label] = [fresh.get(d["details"].get("name"), Outcome(**d)) for d in outs] + \
                [o for n, o in fresh.items() if n not in {d["details"].get("name") for d in outs}]
    command = "ros2 run drill_studies reliability" + (" --load" if args.load else "")
    hostile = _run_hostile()
    (out / "reliability.json").write_text(json.dumps(
        {"machine": mach, "command": command, "results": {k: [asdict(o) for o in v] for k, v in results.items()},
         "hostile": hostile}, indent=1))
    _write_outputs(results, out, mach, command, hostile)
    return 0 if all(o.ok for outs in results.values() for o in outs) else 1


def _run_hostile() -> list[dict]:
    import tempfile
    from . import hostile
    with tempfile.TemporaryDirectory(prefix="drill_hostile_") as tmp:
        outcomes = hostile.run_all(hostile.CASES, Path(tmp), progress=True)
    return hostile.area_counts(outcomes)


def _write_outputs(results: dict[str, list[Outcome]], out: Path, mach: dict, command: str,
                   hostile: list[dict] | None = None) -> None:
    write_figure(results, out / "figures" / "reliability" / "reliability.png")
    for label, outs in results.items():
        for o in outs:
            if o.details.get("rows"):
                write_loss_figure(o, out / "figures" / "reliability" /
                                  f"lossy_link_{'loaded' if 'busy' in label else 'quiet'}.png")
    print(write_doc(results, out, command, mach, hostile))


if __name__ == "__main__":
    sys.exit(main())
