"""Reliability attacks 1-3: data loss, false success and absurd inputs, bags that pass mcap
doctor."""

import re
import os
import signal
import sys
import time
from pathlib import Path

from drill_bringup import processes
from drill_tools.bag import read_integrity, read_messages

from .reliability_rig import (Outcome, final_counters, final_status, recorded_states, run_tool,
                              short_scenario, start_when_watched)


# -- 1. data loss ---------------------------------------------------------------------------------
def lockstep_1khz_complete(work: Path) -> Outcome:
    """A 1 kHz lockstep run records every state and every answer."""
    from drill_bringup.scenario_runner import run_scenario
    o = Outcome("1", "lockstep run at 1 kHz, 5 s, recorded",
                "every state and every answer in the bag; the recorder's verdict: complete")
    sc = short_scenario(name="khz", duration=5.0, control_period=0.001,
                        plant={"preset": "liu", "step": 0.001},
                   timeline=[{"time": 0.0, "activate": "constant"}])
    bag = run_scenario(sc, "lockstep", work / "khz")
    seqs = [m.sequence for m in recorded_states(bag)]
    answers = sorted(m.state_sequence for _t, m, _ in read_messages(bag, ["/drill/torque_cmd"]))
    verdict = read_integrity(bag)
    counters = final_counters(bag)
    o.states_recorded, o.states_expected = len(seqs), 5001
    o.fallback_steps = counters.get("fallback_steps")
    # a state the plant resent (no answer within lockstep_resend, as under load) may be answered
    # twice: both answers are recorded, and the plant counts the second as a duplicate
    duplicates = len(answers) - len(set(answers))
    o.ok = (seqs == list(range(5001)) and sorted(set(answers)) == list(range(5001))
            and duplicates <= counters.get("commands_duplicate",
                                           0) + counters.get("commands_late", 0)
                                           and verdict.get("complete") is True)
    o.observed = (f"{len(seqs)} states, {len(answers)} answers ({duplicates} second answers to "
                  f"resent states, {counters.get('states_resent', 0)} resent); verdict "
                  f"complete={verdict.get('complete')}")
    return o


def recorder_paused(work: Path) -> Outcome:
    """A recorder stopped (SIGSTOP) for 2 s mid-run: the lockstep plant waits for it; nothing
    lost."""
    from drill_msgs.msg import DrillState, RunStatus
    from drill_plant.plant_config import PARAMETERS as PLANT_PARAMETERS
    from drill_plant.qos import LATCHED_QOS, WATCH_QOS
    from drill_tools.listener import Listener
    o = Outcome("1", "recorder frozen (SIGSTOP) for 2 s in a lockstep run",
                "the plant stops within its window of the recorder, resumes with it; complete bag")
    bag = work / "paused"
    # the freeze comes once the listener has seen a few states: a listener sharing the two cores
    # with the loop and the recorder lags the plant by seconds, and a lockstep plant with its
    # recorder runs 1,000-3,000 states a second; the run is long enough to be mid-run then
    duration = 90.0
    last = round(duration * PLANT_PARAMETERS["publish_rate"].default)
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS),
                    "/drill/run_status": (RunStatus, LATCHED_QOS)}, name="reliability_listener")
    try:
        with processes.Group(work / "paused_logs") as g:
            rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}",
                          "-p", "every_state_answered:=true")
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=3300.0")
            plant = (g.start("plant", "drill_plant", "plant", "--ros-args", "-p",
                             "clock_mode:=lockstep", "-p", f"duration:={duration}", "-p",
                             "initial_torque:=3300.0", "-p", "recorder:=drill_recorder", "-p",
                             "wait_for_start:=true"))
            start_when_watched(lis)
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 20, 60, "20 states")
            os.kill(rec.pid, signal.SIGSTOP)
            at_stop = lis.get("/drill/state")[-1].sequence
            # the attack: the recorder is frozen for 2 s; by 1 s the plant must wait for it
            time.sleep(1.0)
            stalled_at = lis.get("/drill/state")[-1].sequence
            time.sleep(1.0)
            during = lis.get("/drill/state")[-1].sequence
            os.kill(rec.pid, signal.SIGCONT)
            code = plant.wait(120)
            lis.wait_for(lambda: any(s.state == RunStatus.STATE_COMPLETED
                                     for s in lis.get("/drill/run_status")), 10, "run completed")
            rec_code = processes.stop(rec)
    finally:
        lis.close()
    seqs = [m.sequence for m in recorded_states(bag)]
    verdict = read_integrity(bag)
    o.states_recorded, o.states_expected, o.exit_code = len(seqs), last + 1, code
    ran_ahead = during - at_stop
    # in the second second of the freeze the plant stands at its window: it may still take what a
    # status delivered late allows (at most one window), never run on (a lockstep plant runs
    # hundreds of states a second even with one core busy). What the listener saw at the freeze
    # itself may lag the plant by more than a window under load, so the first second is reported,
    # not judged.
    window = PLANT_PARAMETERS["recorder_window"].default
    o.ok = (code == 0 and rec_code == 0 and seqs == list(range(last + 1))
            and during - stalled_at <= window and during < last
            and verdict.get("complete") is True)
    o.observed = (f"plant advanced {ran_ahead} states after the freeze as the listener saw it "
                  f"(window {window}), {during - stalled_at} of them in the last second of it, "
                  f"and stood at {during}; {len(seqs)}/{last + 1} states recorded; plant exit "
                  f"{code}, recorder exit {rec_code}")
    return o


def recorder_killed(work: Path) -> Outcome:
    """The recorder dies mid-run: the lockstep plant fails loudly instead of finishing
    unrecorded."""
    from drill_msgs.msg import DrillState
    from drill_plant.qos import WATCH_QOS
    from drill_tools.listener import Listener
    o = Outcome("1", "recorder killed (SIGKILL) in a lockstep run",
                "the plant stops within its window and exits 1 naming the recorder")
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS)}, name="reliability_listener")
    try:
        with processes.Group(work / "killed_logs") as g:
            rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p",
                          f"bag:={work / 'killed'}")
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=3300.0")
            plant = (g.start("plant", "drill_plant", "plant", "--ros-args", "-p",
                             "clock_mode:=lockstep", "-p", "duration:=200.0", "-p",
                             "initial_torque:=3300.0", "-p", "recorder:=drill_recorder", "-p",
                             "recorder_timeout:=2.0", "-p", "wait_for_start:=true"))
            start_when_watched(lis)
            # mid-run: the kill comes once the listener has seen a few states (as recorder_paused)
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 20, 60, "20 states")
            # no participant of ours outlives a node we SIGKILL: sending to its shared-memory port
            # afterwards can hang or crash inside Fast DDS (seen here)
            lis.close()
            os.kill(rec.pid, signal.SIGKILL)
            code = plant.wait(60)
            log = g.log("plant")
    finally:
        lis.close()
    o.exit_code = code
    o.states_expected = 20001
    o.ok = code == 1 and "recorder 'drill_recorder' stopped" in log
    o.observed = f"plant exit {code}; " + next((ln.split("]: ", 1)[-1] for ln in log.splitlines()
                                               if "run failed" in ln), "no failure logged")[:160]
    return o


# -- 2. false success, absurd inputs
# ---------------------------------------------------------------
def divergence_fails_loudly(work: Path) -> Outcome:
    """A torque of 1e300 with the drive limits removed diverges: the run fails, the bag says
    why."""
    from drill_bringup.scenario_runner import RunFailed, run_scenario
    o = Outcome("2", "controller commands 1e300 N m, drive limits removed (max_torque = inf)",
                "run fails: RunFailed / scenario exit 1, "
                "reason 'diverged' in the bag's run status")
    sc = short_scenario(name="diverge",
                        controllers={"constant": {"law": "constant", "params": {"torque": 1e300}}},
                   timeline=[{"time": 0.0, "activate": "constant"}])
    try:
        run_scenario(sc, "lockstep", work / "diverge", plant_extra={"max_torque": float("inf"),
                                                                    "min_torque": float("-inf")})
        o.observed = "run reported success"
        return o
    except RunFailed as exc:
        message = str(exc)
    status = final_status(work / "diverge")
    verdict = read_integrity(work / "diverge")
    o.states_recorded = verdict.get("states_recorded")
    o.exit_code = 1
    o.ok = ("diverged" in message and status is not None and status.state == 3
            and "diverged" in status.reason and verdict.get("run_state") == "failed")
    o.observed = f"RunFailed: {message[:140]}; bag run status: {verdict.get('run_state')}"
    return o


def absurd_torque_saturates(work: Path) -> Outcome:
    """A 1e12 N m command is limited by the default drive rating (60 kN m) and flagged."""
    from drill_msgs.msg import DrillState
    from drill_bringup.scenario_runner import run_scenario
    o = Outcome("2", "controller commands 1e12 N m (default drive limits)",
                "applied torque 60 kN m, FAULT_TORQUE_SATURATED on every state, finite state, run "
                "completes")
    sc = short_scenario(name="absurd", duration=5.0,
                   controllers={"constant": {"law": "constant", "params": {"torque": 1e12}}},
                   timeline=[{"time": 0.0, "activate": "constant"}])
    bag = run_scenario(sc, "lockstep", work / "absurd")
    st = recorded_states(bag)[1:]
    top = max(abs(m.table_speed) for m in st)
    o.states_recorded, o.states_expected = len(st) + 1, 501
    o.ok = all(m.applied_torque == 60000.0 and m.faults & DrillState.FAULT_TORQUE_SATURATED
               for m in st) \
        and top < 1e3
    flagged = sum(bool(m.faults & 4) for m in st)
    o.observed = f"applied torque {st[-1].applied_torque:g} N m, saturation flagged on {flagged}" \
                 f"/{len(st)} states, table speed at most {top:.1f} rad/s"
    return o


def spoofed_commands(work: Path) -> Outcome:
    """A node named 'spoofer' answers every state in the active controller's name with 1e300."""
    from drill_bringup.scenario import run_offline
    from drill_bringup.scenario_runner import run_scenario
    import numpy as np
    o = Outcome("2, 4", "spoofer answers every state as the active controller, torque 1e300 "
                        "(lockstep)", "every spoofed command rejected and counted; the run equals "
                                      "the offline run")
    sc = short_scenario(name="spoofed")
    bag = run_scenario(sc, "lockstep", work / "spoofed",
                       companions=[("drill_studies.attack_nodes",
                                    ["spoof", "--as", "@active", "--torque", "1e300"])])
    st = recorded_states(bag)
    counters = final_counters(bag)
    off = run_offline(sc).result
    diff = float(np.max(np.abs(np.array([m.bit_speed for m in st]) - off.bit_speed)))
    o.states_recorded, o.states_expected = len(st), 1001
    o.fallback_steps = counters.get("fallback_steps")
    # under load the spoofer itself may miss states; what matters is that none of its commands
    # counted
    o.ok = counters.get("commands_spoofed", 0) > 100 and diff < 1e-8 and len(st) == 1001 \
        and all(m.applied_torque < 1e5 for m in st)
    o.observed = (f"{counters.get('commands_spoofed')} spoofed commands rejected; max |bit speed "
                  f"- offline| = {diff:.1e}")
    return o


# -- 3. bags pass mcap doctor
# -----------------------------------------------------------------------
def standalone_recorder_doctor(work: Path) -> Outcome:
    """The standalone recorder (as the launch file starts it) writes a bag mcap doctor accepts,
    with metadata."""
    from drill_tools.bag import read_run_metadata
    o = Outcome("3", "standalone recorder, then mcap doctor (pymcap-cli)",
                "doctor exit 0, no error; run metadata: parameters, git revision, machine")
    bag = work / "standalone"
    with processes.Group(work / "standalone_logs") as g:
        rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=3300.0")
        g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "clock_mode:=lockstep", "-p",
                "duration:=3.0", "-p", "initial_torque:=3300.0", "-p", "recorder:=drill_recorder")
        g.procs["plant"].wait(60)
        rec_code = processes.stop(rec)
    doctor = run_tool([str(Path(sys.executable).parent / "pymcap-cli"), "doctor",
                       str(bag / "standalone_0.mcap")])
    meta = read_run_metadata(bag)
    o.exit_code = doctor.returncode
    o.states_recorded = read_integrity(bag).get("states_recorded")
    text = " ".join(doctor.stdout.split())
    errors, warnings = (int(m.group(1)) if m else 0 for m in (re.search(r"(\d+) errors?\b", text),
                                                              re.search(r"(\d+) warnings?\b",
                                                                        text)))
    o.ok = doctor.returncode == 0 and errors == 0 and warnings == 0 and rec_code == 0 \
        and all(k in meta for k in ("git_revision", "machine", "recorder_parameters"))
    o.observed = (f"doctor exit {doctor.returncode}, {errors} errors, {warnings} warnings; "
                  f"metadata keys {sorted(meta)}")
    return o
