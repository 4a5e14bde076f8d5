"""Integration: a realtime plant keeps time like a rig (docs/ros_graph.md, "Timing").

One state per wall period, never a catch-up burst; a plant that falls behind reports the
overrun (counter, fault bit, log) and never blames its controller for its own stall; a lockstep
run with no answers ends; a controller left running answers a second run as a fresh one.
"""
import json
import re
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from drill_msgs.msg import DrillState, RunStatus, TorqueCommand
from drill_bringup import processes
from graph import LATCHED, QOS, Graph, Listener

pytestmark = pytest.mark.ros

FAULT_TIMEOUT, FAULT_OVERRUN = DrillState.FAULT_COMMAND_TIMEOUT, DrillState.FAULT_OVERRUN


def _listener():
    return Listener({"/drill/state": (DrillState, QOS), "/drill/run_status": (RunStatus, LATCHED),
                     "/drill/torque_cmd": (TorqueCommand, QOS)})


def _start_plant(g, lis, tag, *params):
    """Start a plant that holds state 0 until this listener has matched its state writer (the live
    streams are volatile: a listener that matches late never sees what came before), then start
    it."""
    plant = g.start(tag, "drill_plant", "plant", "--ros-args", "-p", "wait_for_start:=true",
                    *params)
    lis.wait_matched("/drill/state", 30)
    lis.wait_matched("/drill/run_status", 30)
    assert lis.start_plant(), "the plant refused /drill/start"
    return plant


def _final(lis, timeout=30.0):
    lis.wait_for(lambda: (st := lis.get("/drill/run_status")) and st[-1].state in (2, 3), timeout,
                 "the plant's final run status")
    return lis.get("/drill/run_status")[-1]


def _run_states(lis):
    """The states of the run, one per sequence, with the plant's write time of each [s]."""
    seen = {}
    for m, w in zip(lis.get("/drill/state"), lis.write_times("/drill/state")):
        seen.setdefault(m.sequence, (m, w))
    keys = sorted(seen)
    return [seen[k][0] for k in keys], np.array([seen[k][1] for k in keys])


@pytest.mark.parametrize("rate", [100, 1000])
def test_a_frozen_realtime_plant_never_bursts_blames_no_one_and_reports_the_overrun(
    tmp_path, rate):
    period = 1.0 / rate
    lis = _listener()
    try:
        with Graph(tmp_path) as g:
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=6000.0")
            # at 1 kHz a Python controller on 2 cores is late by 3 periods now and then (its own
            # lateness, counted as such): 10 periods keep that apart from a stall of 300
            plant = _start_plant(g, lis, "plant", "-p", "initial_torque:=6000.0",
                                 "-p", f"publish_rate:={rate:.1f}", "-p", "duration:=3.0",
                                 "-p", f"command_timeout:={0.03 if rate == 100 else 0.01}")
            # the states are the plant's record of time; its answers are in its counters
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 100, 30,
                         "the loop running, seen by the listener")
            os.kill(plant.pid, signal.SIGSTOP)
            frozen_at = time.time()
            time.sleep(0.3)  # the fault itself: the plant frozen for 0.3 s
            os.kill(plant.pid, signal.SIGCONT)
            status = _final(lis)
            assert plant.wait(30) == 0
            log = g.log("plant")
    finally:
        lis.close()
    states, written = _run_states(lis)
    seq = np.array([m.sequence for m in states])
    successive = np.diff(seq) == 1  # a 1 kHz stream may outrun an in-process Python listener
    gaps = np.diff(written)[successive]
    assert successive.sum() > 0.5 * len(states)
    assert gaps.min() >= period / 4, f"two states {gaps.min() * 1e3:.3f} ms apart (a burst)"
    # the freeze: one gap of about 0.3 s between two successive states, then one state per period
    frozen = np.flatnonzero(successive & (np.diff(written) >= 0.25))
    assert len(frozen) == 1, f"{len(frozen)} gaps of a freeze"
    after = int(frozen[0]) + 1  # the first state written after the freeze
    assert written[after] > frozen_at
    assert any(m.faults & FAULT_OVERRUN
               for m in states[after:after + 3]), "no state says the plant overran"
    assert not any(m.faults & FAULT_TIMEOUT for m in states[after - 2:after + 4]), \
        "the plant blamed its controller for its own stall"
    counters = json.loads(status.counters)
    assert counters["overruns"] >= 1 and counters["overrun_max_lag"] >= 0.25
    assert counters["overrun_periods"] >= round(0.25 / period)
    # simulated time fell behind the wall clock by the periods lost, never caught up in a burst
    assert status.last_sequence == round(3.0 / period)
    assert "overrun at t =" in log


def test_a_plant_that_overruns_step_after_step_still_finds_a_dead_controller(tmp_path):
    """Stopped 20 ms in every 25 (every step an overrun), the plant forgives its own stalls, not
    the silence."""
    import threading
    lis = _listener()
    stop = threading.Event()
    try:
        with Graph(tmp_path) as g:
            c = g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                        "torque:=6000.0")
            plant = _start_plant(g, lis, "plant", "-p", "initial_torque:=6000.0", "-p",
                                 "fallback:=constant", "-p", "fallback_torque:=1000.0")
            lis.wait_for(lambda: len(lis.get("/drill/torque_cmd")) > 20, 30, "the loop running")

            def stall():  # the fault itself: the plant runs 5 ms in every 25
                while not stop.is_set():
                    os.kill(plant.pid, signal.SIGSTOP)
                    time.sleep(0.02)
                    os.kill(plant.pid, signal.SIGCONT)
                    time.sleep(0.005)
            stalls = threading.Thread(target=stall, daemon=True)
            stalls.start()
            try:
                lis.wait_for(lambda: sum(bool(m.faults & FAULT_OVERRUN) for m in lis.get(
                    "/drill/state")) > 20, 30, "steps that overran")
                killed = time.time()
                os.kill(c.pid, signal.SIGKILL)
                c.wait(5)
                pattern = (r"\[WARN\] \[([\d.]+)\] \[drill_plant\]: no valid command from "
                           r"'constant' since t = ([\d.]+) s .*from t = ([\d.]+) s")
                lis.wait_for(lambda: re.search(pattern, g.log("plant")), 30,
                             "the plant's fallback")
            finally:  # the plant running again before it is stopped
                stop.set()
                stalls.join(2)
                os.kill(plant.pid, signal.SIGCONT)
            logged, t_taken, t_fallback = (
                float(v) for v in re.findall(pattern, g.log("plant"))[-1])
    finally:
        lis.close()
    # the stalls are forgiven: not the first overrun step after the last answer taken (the command
    # timeout is 3 periods, 0.03 s)
    assert t_fallback - t_taken > 0.03, (t_taken, t_fallback)
    # but for at most 0.5 s of wall time: the silence is found within about half a second of the
    # kill (0.5 s + the command timeout + a stalled tick; wall time on this host's clock, since how
    # many steps fit in it depends on how the stalls and the load fall)
    assert logged - killed <= 1.0, (killed, logged, t_taken, t_fallback)


def test_a_realtime_plant_sharing_its_core_with_a_busy_loop_still_never_bursts(tmp_path):
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip(
            "needs two cores: the plant and a busy loop on one, the controller on the other")
    cores = sorted(os.sched_getaffinity(0))
    lis = _listener()
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        os.sched_setaffinity(busy.pid, {cores[0]})
        with Graph(tmp_path) as g:
            c = g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                        "torque:=6000.0")
            plant = _start_plant(g, lis, "plant", "-p", "initial_torque:=6000.0",
                                 "-p", "publish_rate:=1000.0", "-p", "duration:=2.0")
            os.sched_setaffinity(plant.pid, {cores[0]})
            os.sched_setaffinity(c.pid, set(cores[1:]))
            status = _final(lis, 60)
            assert plant.wait(30) == 0
            log = g.log("plant")
    finally:
        busy.kill()
        busy.wait()
        lis.close()
    states, written = _run_states(lis)
    successive = np.diff([m.sequence for m in states]) == 1
    gaps = np.diff(written)[successive]
    assert gaps.min() >= 0.001 / 4, f"two states {gaps.min() * 1e3:.3f} ms apart (a burst)"
    counters = json.loads(status.counters)
    flagged = sum(bool(m.faults & FAULT_OVERRUN) for m in states)
    # every overrun is counted, and flagged on the state after it (of those the listener kept)
    assert flagged <= counters["overruns"]
    if len(states) == status.last_sequence + 1:
        assert flagged == counters["overruns"]
    assert status.last_sequence == 2000
    assert (counters["overruns"] > 0) == ("overrun at t =" in log)


def test_a_lockstep_run_without_answers_fails_after_max_lockstep_timeouts(tmp_path):
    lis = _listener()
    try:
        with Graph(tmp_path) as g:
            # the active controller never comes: the plant starts without a match, then times out
            # started once this listener has matched it: the run ends within a second, and its
            # final status reaches only the readers matched by then
            plant = _start_plant(g, lis, "plant", "-p", "clock_mode:=lockstep",
                                 "-p", "initial_controller:=nobody", "-p", "start_timeout:=0.5",
                                 "-p", "lockstep_timeout:=0.1", "-p", "max_lockstep_timeouts:=5",
                                 "-p", "duration:=200.0")
            assert plant.wait(30) == 1
            status = _final(lis)
    finally:
        lis.close()
    assert status.state == RunStatus.STATE_FAILED
    assert "no answer from 'nobody' to 5 consecutive states" in status.reason
    assert len({m.sequence for m in lis.get("/drill/state")}) <= 5


def _lockstep_run(g, tag, controller):
    lis = _listener()
    try:
        plant = g.start(tag, "drill_plant", "plant", "--ros-args", "-p", "wait_for_start:=true",
                        "-p", "clock_mode:=lockstep", "-p", f"initial_controller:={controller}",
                        "-p", "initial_torque:=3300.0", "-p", "duration:=1.0")
        # the streams are live: every writer matched before the run starts (a controller offers
        # commands once it hears a plant)
        for topic in ("/drill/state", "/drill/run_status", "/drill/torque_cmd"):
            lis.wait_matched(topic, 30)
        assert lis.start_plant(), "the plant refused /drill/start"
        assert plant.wait(60) == 0, g.log(tag)[-800:]
        _final(lis)
        lis.wait_for(lambda: {m.state_sequence for m in lis.get("/drill/torque_cmd")} >= set(
            range(101)), 10, "every answer")
    finally:
        lis.close()
    answers = {}
    for m in lis.get("/drill/torque_cmd"):
        answers.setdefault(m.state_sequence, (m.torque, m.sliding_surface))
    return answers


def test_a_controller_left_running_answers_a_second_run_as_a_fresh_one(tmp_path):
    watch = Listener({}, name="carry_watch")
    try:
        with Graph(tmp_path) as g:
            g.start("smc3", "drill_controller", "smc3")
            watch.wait_node("smc3", 30, subscribes="/drill/state")
            first = _lockstep_run(g, "plant1", "smc3")
            second = _lockstep_run(g, "plant2", "smc3")
            log = g.log("smc3")
    finally:
        watch.close()
    assert len(first) == 101
    assert second == first, (
        "the second run's commands differ from the first's (state carried over)")
    assert "new run" in log


def _ros2cli_qos(node, topic):
    """The QoS ``ros2 topic echo`` picks (ros2topic's choose_qos): durable and reliable when every
    publisher offers it, otherwise volatile / best effort; depth 10."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    infos = node.get_publishers_info_by_topic(topic)
    durable = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                  for i in infos)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                                   for i in infos)
    return QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                      else DurabilityPolicy.VOLATILE, reliability=ReliabilityPolicy.RELIABLE
                      if reliable else ReliabilityPolicy.BEST_EFFORT)


def test_a_late_joiner_asking_what_the_publishers_offer_gets_no_history(tmp_path):
    from rosgraph_msgs.msg import Clock
    lis = _listener()
    late = None
    try:
        with Graph(tmp_path) as g:
            bag = tmp_path / "bag"
            g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=6000.0")
            plant = _start_plant(g, lis, "plant", "-p", "initial_torque:=6000.0",
                                 "-p", "duration:=6.0", "-p", "recorder:=drill_recorder")
            # 2 s of run (200 states) are out before the late joiner looks at the graph
            lis.wait_for(lambda: (st := lis.get("/drill/state")) and st[-1].sequence >= 200, 30,
                         "2 s of run")
            qos = {t: _ros2cli_qos(lis.node, t) for t in ("/drill/state", "/clock")}
            joined = time.time()
            late = Listener({"/drill/state": (DrillState, qos["/drill/state"]),
                             "/clock": (Clock, qos["/clock"])}, name="late_joiner")
            late.wait_for(lambda: len(late.get("/drill/state")) >= 20 and len(late.get(
                "/clock")) >= 20, 20, "the late joiner's first 20 states and clock samples")
            assert plant.wait(60) == 0
            rec_code = processes.stop(g.procs["recorder"])
    finally:
        lis.close()
        if late is not None:
            late.close()
    for topic in ("/drill/state", "/clock"):
        written = late.write_times(topic)
        assert min(written) >= joined - 0.011, (
            f"{topic}: a sample written {joined - min(written):.3f} s before the late joiner "
            "joined")
    first = late.get("/drill/state")[0]
    assert first.sequence > 200, f"the late joiner's first state is {first.sequence}: history"
    # the recorder, which needs the history, still has every state
    from drill_tools.bag import read_messages
    states = {m.sequence for _topic, m, _t in read_messages(bag, ["/drill/state"])}
    assert states == set(range(601)), f"{601 - len(states)} states missing from the bag"
    assert rec_code == 0


def test_two_sigints_50_ms_apart_never_cost_the_recorder_its_bag(tmp_path):
    lis = Listener({"/drill/recorder_status": (__import__("drill_msgs.msg",
                                                          fromlist=["RecorderStatus"])
                                                .RecorderStatus, LATCHED)})
    bag = tmp_path / "bag"
    try:
        with Graph(tmp_path) as g:
            rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=6000.0")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "initial_torque:=6000.0",
                    "-p", "publish_rate:=1000.0", "-p", "recorder:=drill_recorder")
            lis.wait_for(lambda: (st := lis.get("/drill/recorder_status"))
                         and st[-1].states_written > 500, 30, "the recorder writing")
            rec.send_signal(signal.SIGINT)
            time.sleep(0.05)  # the fault itself: the second Ctrl-C launch forwards
            rec.send_signal(signal.SIGINT)
            code = rec.wait(30)
            log = g.log("recorder")
    finally:
        lis.close()
    # what the issue asks of it: the bag survives (its exit code is what the record says: 0 or 3)
    assert code is not None, log[-800:]
    assert "Traceback" not in log, log[-1500:]
    assert (bag / "metadata.yaml").is_file(), "no metadata.yaml"
    doctor = subprocess.run([str(__import__("pathlib").Path(sys.executable).parent / "pymcap-cli"),
                             "doctor", str(next(bag.glob("*.mcap")))], capture_output=True,
                             text=True, timeout=120)
    text = " ".join(doctor.stdout.split())
    assert doctor.returncode == 0 and not re.search(r"[1-9]\d* errors?\b", text), text[-800:]


def test_requests_at_absurd_times_are_refused_and_the_plant_lives_on(tmp_path):
    from drill_msgs.srv import SetWeightOnBit, SwitchController
    lis = _listener()
    try:
        with Graph(tmp_path) as g:
            g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=6000.0")
            plant = _start_plant(g, lis, "plant", "-p", "initial_torque:=6000.0")
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 20, 30, "the loop running")
            for t in (float("inf"), float("-inf"), float("nan"), 1e300):
                res = lis.call(SetWeightOnBit, "/drill/set_weight_on_bit",
                               SetWeightOnBit.Request(weight_on_bit=40000.0, at_time=t))
                assert not res.ok and "at_time" in res.message, (t, res.message)
                res = lis.call(SwitchController, "/drill/switch_controller",
                               SwitchController.Request(activate_controller="constant",
                                                        activate_at=t))
                assert not res.ok and "activate_at" in res.message, (t, res.message)
            for w in (float("nan"), -1.0, 1e300):
                res = lis.call(SetWeightOnBit, "/drill/set_weight_on_bit",
                               SetWeightOnBit.Request(weight_on_bit=w, at_time=0.0))
                assert not res.ok and "weight on bit" in res.message, (w, res.message)
            n = len(lis.get("/drill/state"))
            lis.wait_for(lambda: len(lis.get("/drill/state")) > n + 20, 10, "20 more states")
            assert plant.poll() is None, "a request killed the plant"
            assert all(m.weight_on_bit == 30000.0 for m in lis.get("/drill/state"))
    finally:
        lis.close()
