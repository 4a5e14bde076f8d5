"""Integration: the plant and controller nodes as real processes, seen as a user sees them."""
import math
import os
import re
import signal
import time

import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from drill_msgs.msg import DrillState, RecorderStatus, TorqueCommand
from drill_msgs.srv import SwitchController
from drill_plant.qos import RECORD_QOS as RECORD
from graph import LATCHED, QOS, Graph, Listener, stamp

pytestmark = pytest.mark.ros

STATE = {"/drill/state": (DrillState, QOS)}
PLANT_RT = ["--ros-args", "-p", "initial_controller:=constant", "-p", "initial_torque:=6000.0"]


@pytest.fixture
def listener():
    lis = Listener({**STATE, "/drill/torque_cmd": (TorqueCommand, QOS), "/clock": (Clock, QOS)},
                   use_sim_time=True)
    yield lis
    lis.close()


def test_plant_publishes_at_its_rate_and_clock_drives_sim_time(tmp_path, listener):
    with Graph(tmp_path) as g:
        g.start("plant", "drill_plant", "plant", *PLANT_RT)
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=6000.0")
        listener.wait_for(lambda: len(listener.get("/drill/state")) > 20, 20, "states")
        n0 = len(listener.get("/drill/state"))
        # the rate over the next 200 states (2 s at 100 Hz), by the plant's own write times: a late
        # joiner's history or a catch-up burst would show as states written a fraction of a period
        # apart
        listener.wait_for(lambda: len(listener.get("/drill/state")) >= n0 + 200, 20,
                          "200 more states")
        states = listener.get("/drill/state")
        written = np.array(listener.write_times("/drill/state"))
        # states of the run, not the listener's durable history: stamps after the listener's first
        periods = np.diff(written[n0:n0 + 200])
        assert periods.min() >= 0.01 / 4, (
            f"two states {periods.min() * 1e3:.2f} ms apart (a burst)")
        assert 0.0095 < np.median(periods) < 0.0105, (
            f"median period {np.median(periods) * 1e3:.2f} ms")
        dt = np.diff([stamp(m) for m in states[-100:]])
        np.testing.assert_allclose(dt, 0.01, atol=1e-6)
        assert np.all(np.diff([m.sequence for m in states]) == 1)
        # a node with use_sim_time follows /clock
        now = listener.node.get_clock().now().nanoseconds * 1e-9
        assert abs(now - stamp(listener.get("/drill/state")[-1])) < 0.2
        assert listener.get("/clock")
        # the listener may match the controller's publisher late on a busy machine: wait for it
        listener.wait_for(lambda: listener.get("/drill/torque_cmd"), 20, "commands")
        cmds = listener.get("/drill/torque_cmd")
        assert cmds and cmds[-1].controller == "constant" and cmds[-1].torque == 6000.0
        assert states[-1].applied_torque == 6000.0 and states[-1].active_controller == "constant"
        # the installed plant runs the compiled integration step and says so
        assert "compiled integrator" in g.log("plant")


@pytest.fixture
def received_listener():
    """The plant's record of the commands it received (durable: late matching loses none)."""
    lis = Listener({"/drill/record/torque_cmd": (TorqueCommand, RECORD)}, name="received_listener")
    yield lis
    lis.close()


def test_killed_controller_triggers_fallback_and_restart_recovers(tmp_path, listener,
                                                                  received_listener):
    with Graph(tmp_path) as g:
        g.start("plant", "drill_plant", "plant", *PLANT_RT, "-p", "fallback:=constant",
                "-p", "fallback_torque:=1000.0")
        c = g.start("constant", "drill_controller", "constant", "--ros-args", "-p",
                    "torque:=6000.0")
        # the controller's own answers, and the clock running on them (6,000 N m is also the
        # initial torque)
        listener.wait_for(lambda: len(listener.get("/drill/torque_cmd")) > 5
                          and (st := listener.get("/drill/state")) and st[-1].sequence > 5, 20,
                          "commands from the controller")
        fallback_line = re.compile(r"no valid command from 'constant' since t = ([\d.]+) s \(it "
                                   r"answered state (\d+) last\): fallback 'constant' \(1000 N "
                                   r"m\) from t = ([\d.]+) s")

        # (taken at, state answered last, fallback from) of each fallback the plant logged
        def fallbacks():
            return fallback_line.findall(g.log("plant"))

        def in_fallback():
            """The plant's log ends inside a fallback episode: one logged and not ended by "normal
            operation". A loaded machine can starve the live controller too: an episode may have
            begun (and may or may not have ended) before the kill; the one the dead controller
            leaves never ends."""
            log = g.log("plant")
            ends = [m.end() for m in fallback_line.finditer(log)]
            return bool(ends) and ends[-1] > log.rfind("normal operation")
        # the kill falls in normal operation, so the episode it opens is its own (a starved
        # controller's episode can outlast its answers: the watchdog judges the oldest unanswered
        # state)
        listener.wait_for(lambda: not in_fallback(), 20, "normal operation before the kill")
        os.kill(c.pid, signal.SIGKILL)
        c.wait(5)
        listener.wait_for(lambda: any(m.faults & DrillState.FAULT_COMMAND_TIMEOUT
                                      for m in listener.get("/drill/state")), 10, "timeout fault")
        listener.wait_for(lambda: listener.get("/drill/state")[-1].applied_torque == 1000.0, 5,
                          "fallback")
        # the watchdog fires 3 control periods of simulated time after the plant took the dead
        # controller's last answer. Timed from what the plant logs, not from what the listener saw:
        # a busy listener can be seconds behind the plant, and a starved controller's answers
        # arrive late.
        listener.wait_for(in_fallback, 10, "the plant's fallback log")
        t_taken, k_last, t_fallback = (float(v) for v in fallbacks()[-1])
        listener.wait_for(lambda: stamp(listener.get("/drill/state")[-1]) >= t_fallback - 1e-9,
                          10, "the fallback's state")
        received_listener.wait_for(lambda: received_listener.get("/drill/record/torque_cmd"), 20,
                                   "the plant's record of the commands")
        received = [m.state_sequence for m in received_listener.get("/drill/record/torque_cmd")
                    if m.controller == "constant"]
        assert received
        # silent once the state after its last answer has been out 0.03 s (+ half a period of tick
        # jitter) of wall time, judged at a step: the step at t_taken + 0.04 on time, a late tick a
        # period later; an overrun step (the plant's own stall) starts the wait again from its end:
        # up to 0.04 s more each
        overruns = sum(1 for m in listener.get("/drill/state")
                       if m.faults & DrillState.FAULT_OVERRUN
                       and t_taken < stamp(m) <= t_fallback + 1e-9)
        assert 0.04 - 1e-6 <= t_fallback - t_taken <= 0.06 + 0.04 * overruns + 1e-6, (
            t_fallback - t_taken, overruns)
        faulted = [m for m in listener.get("/drill/state")
                   if m.faults & DrillState.FAULT_COMMAND_TIMEOUT and stamp(m) > t_taken]
        assert stamp(faulted[0]) == pytest.approx(
            t_fallback, abs=1e-6), "the first faulted state is the fallback's"
        # the plant took every answer it received (its record path has each command as received,
        # published before the command is judged). Not every answer the listener saw: a writer
        # killed between its sends to two readers reaches one and not the other. Judged when the
        # episode began after the dead controller's last answer; one that began earlier (starved
        # just before the kill) took answers while in it.
        if faulted[0].sequence > max(received):
            assert k_last >= max(received), ("an answer the plant received was lost", k_last,
                                             max(received))
        assert g.procs["plant"].poll() is None, "the plant must survive"
        g.start("constant2", "drill_controller", "constant", "--ros-args", "-p", "torque:=5000.0")
        listener.wait_for(lambda: listener.get("/drill/state")[-1].applied_torque == 5000.0, 20,
                          "recovery")
        last = listener.get("/drill/state")[-1]
        assert not last.faults & DrillState.FAULT_COMMAND_TIMEOUT
        assert "fallback" in g.log("plant") and "normal operation" in g.log("plant")


def test_wob_step_by_topic_and_rejections(tmp_path, listener):
    with Graph(tmp_path) as g:
        g.start("plant", "drill_plant", "plant", *PLANT_RT, "-p", "real_time_factor:=8.0")
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=6000.0")
        listener.wait_for(lambda: listener.get("/drill/state")
                          and stamp(listener.get("/drill/state")[-1]) > 40
                          and listener.get("/drill/state")[-1].friction_phase
                          == DrillState.PHASE_SLIP, 60, "steady rotation")
        pub = listener.publisher(Float64, "/drill/wob")
        before = listener.get("/drill/state")[-1]
        assert before.weight_on_bit == 30000.0 and before.friction_phase == DrillState.PHASE_SLIP
        for bad in (float("nan"), -5.0, 1e9, float("inf")):
            pub.publish(Float64(data=bad))
        listener.wait_for(lambda: any(m.faults & DrillState.FAULT_WOB_REJECTED
                                      for m in listener.get("/drill/state")), 10,
                                      "rejection fault")
        # 30 more states (0.3 s of run) carry no trace of the refused values
        n_seen = len(listener.get("/drill/state"))
        listener.wait_for(lambda: len(listener.get("/drill/state")) >= n_seen + 30, 10,
                          "30 more states")
        assert all(m.weight_on_bit == 30000.0 for m in listener.get("/drill/state"))
        assert all(math.isfinite(m.bit_torque) for m in listener.get("/drill/state"))
        pub.publish(Float64(data=40000.0))
        listener.wait_for(lambda: listener.get("/drill/state")[-1].weight_on_bit == 40000.0, 10,
                          "WOB step")
        k40 = next(m.sequence for m in listener.get("/drill/state") if m.weight_on_bit == 40000.0)
        listener.wait_for(lambda: listener.get("/drill/state")[-1].sequence > k40 + 1, 10,
                          "a state after the step")
        after = listener.get("/drill/state")[-1]
        # slipping: T_b = mu_b(w_b) R_b W, so the torque rises with W right away
        assert after.bit_torque > before.bit_torque * 1.2
        log = g.log("plant")
        assert log.count("/drill/wob rejected") == 4
        assert "must be a finite number" in log and "above the limit" in log


def test_live_switch_takes_effect_within_one_control_period(tmp_path, listener):
    # lockstep: "within one period" must not depend on how busy the machine is (realtime latency is
    # logged by the plant and measured by the benchmarks). The plant waits up to 10 s for the
    # incoming controller's first answer: a first sample lost at a new match is repaired only at
    # the next Fast DDS heartbeat (3 s by default; open, docs/suite_runs.md); the switch semantics
    # hold either way
    with Graph(tmp_path) as g:
        g.start("plant", "drill_plant", "plant", *PLANT_RT, "-p", "clock_mode:=lockstep",
                "-p", "lockstep_timeout:=10.0")
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=6000.0")
        listener.wait_for(lambda: len(listener.get("/drill/state")) > 100, 30, "states")
        # a controller process started mid-run
        g.start("smc3", "drill_controller", "smc3")
        listener.wait_for(lambda: "smc3" in listener.node.get_node_names(), 20,
                          "smc3 in the graph")
        # the commands are a live stream: the listener sees smc3's only once it has matched its
        # writer
        listener.wait_matched("/drill/torque_cmd", 30, publishers=2)
        res = listener.call(SwitchController, "/drill/switch_controller",
                            SwitchController.Request(activate_controller="nope", strictness=2))
        assert not res.ok and "not running" in res.message
        # the plant discovers the new node on its own (up to ~1 s): a strict switch is refused
        # until then
        deadline = time.monotonic() + 10
        while True:
            res = listener.call(SwitchController, "/drill/switch_controller",
                                SwitchController.Request(activate_controller="smc3", strictness=2))
            if res.ok or time.monotonic() > deadline:
                break
            assert "not running" in res.message
            time.sleep(0.2)
        assert res.ok, res.message
        listener.wait_for(lambda: any(m.active_controller == "smc3"
                                      for m in listener.get("/drill/state")), 5, "switch")
        k = next(m.sequence for m in listener.get("/drill/state") if m.active_controller == "smc3")
        # event-driven: the answer to state k and the state after it reach the listener on a busy
        # machine too
        listener.wait_for(lambda: any(c.state_sequence == k and c.controller == "smc3"
                                      for c in listener.get("/drill/torque_cmd"))
                          and any(m.sequence == k + 1 for m in listener.get("/drill/state")),
                          20, "smc3's answer to the first state naming it, and the next state")
        states = listener.get("/drill/state")
        assert abs(stamp(next(m for m in states if m.sequence == k)) - res.switch_time) < 1e-9
        cmds = {(c.state_sequence, c.controller): c for c in listener.get("/drill/torque_cmd")}
        assert (k, "smc3") in cmds, "the incoming controller answers the first state that names it"
        assert (k, "constant") not in cmds, "the outgoing controller stops at the boundary"
        nxt = next(m for m in states if m.sequence == k + 1)
        assert nxt.applied_torque == pytest.approx(cmds[(k, "smc3")].torque)
        assert "switch to 'smc3' completed" in g.log("plant")


def test_a_lockstep_plant_filters_its_commands_once_a_second_writer_matches(tmp_path):
    # docs/ros_graph.md: while the active controller is the one command writer, a lockstep plant
    # reads the commands unfiltered (a filter costs every command's writer a deserialization, on
    # the loop's critical path); a second writer, matched mid-run, puts the filter on, and the
    # flood that follows never reaches the plant's queue
    import json

    from drill_msgs.msg import RunStatus
    lis = Listener({**STATE, "/drill/run_status": (RunStatus, LATCHED)}, name="filter_watch")
    try:
        with Graph(tmp_path) as g:
            g.start("constant", "drill_controller", "constant")
            plant = g.start("plant", "drill_plant", "plant", "--ros-args", "-p",
                            "clock_mode:=lockstep", "-p", "duration:=200.0", "-p",
                            "initial_torque:=3300.0")
            lis.wait_for(lambda: len(lis.get("/drill/state")) > 100, 60, "the running loop")
            assert "command filter on" not in g.log("plant")
            g.start_module("flooder", "drill_studies.attack_nodes", "flood", "--as", "idle",
                           "--count", "2000")
            assert plant.wait(240) == 0, g.log("plant")[-1500:]
            lis.wait_for(lambda: (st := lis.get("/drill/run_status"))
                         and st[-1].state == RunStatus.STATE_COMPLETED, 30, "the completed run")
            counters = json.loads(lis.get("/drill/run_status")[-1].counters)
            assert "flooded 2000 commands" in g.log("flooder"), g.log("flooder")[-800:]
            assert ("command filter on (2 command writers matched): only constant reach the "
                    "plant's queue") in g.log("plant")
    finally:
        lis.close()
    assert counters["commands_ignored"] == 0, counters
    assert counters["timeouts"] == counters["fallback_steps"] == 0, counters


@pytest.mark.parametrize("args,match", [
    (["-p", "preset:=nope"], "unknown preset 'nope'"),
    (["-p", "clock_mode:=fast"], "clock_mode must be realtime or lockstep"),
    (["-p", "publish_rate:=-1.0"], "publish_rate must be a finite number > 0"),
    (["-p", "fallback:=panic"], "fallback must be one of"),
])
def test_plant_bad_parameters_fail_at_start_with_a_named_message(tmp_path, args, match):
    with Graph(tmp_path) as g:
        p = g.start("plant", "drill_plant", "plant", "--ros-args", *args)
        assert p.wait(20) == 2
        assert match in g.log("plant")


@pytest.mark.parametrize("exe,args,match", [
    ("smc2", ["-p", "delta:=-1.0"], "delta must be a finite number > 0"),
    ("smc3", ["-p", "table_term:=torque"], "table_term must be one of"),
])
def test_controller_bad_gain_fails_with_a_named_message(tmp_path, exe, args, match):
    with Graph(tmp_path) as g:
        p = g.start(exe, "drill_controller", exe, "--ros-args", *args)
        assert p.wait(20) == 2
        assert match in g.log(exe)


def test_plant_reads_a_params_file(tmp_path, listener):
    from drill_bringup.processes import find_executable
    cfg = find_executable("drill_plant",
                          "plant").parents[2] / "share/drill_plant/config/plant.yaml"
    assert cfg.exists()
    with Graph(tmp_path) as g:
        g.start("constant", "drill_controller", "constant")
        g.start("plant", "drill_plant", "plant", "--ros-args", "--params-file", str(cfg))
        listener.wait_for(lambda: len(listener.get("/drill/state")) > 5, 20, "states")
        assert listener.get("/drill/state")[-1].weight_on_bit == 35000.0


def test_drive_saturation_is_applied_and_flagged(tmp_path, listener):
    with Graph(tmp_path) as g:
        g.start("plant", "drill_plant", "plant", *PLANT_RT, "-p", "max_torque:=2000.0")
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=6000.0")
        listener.wait_for(lambda: any(m.commanded_torque == 6000.0
                                      for m in listener.get("/drill/state")), 20, "commands")
        k = next(m.sequence for m in listener.get("/drill/state") if m.commanded_torque == 6000.0)
        listener.wait_for(lambda: listener.get("/drill/state")[-1].sequence > k, 10,
                          "the state after a command")
        last = listener.get("/drill/state")[-1]
        assert last.applied_torque == 2000.0 and last.faults & DrillState.FAULT_TORQUE_SATURATED


def test_sigterm_finalises_the_bag(tmp_path):
    from drill_tools.bag import read_messages
    bag = tmp_path / "term"
    with Graph(tmp_path) as g:
        rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
        g.start("plant", "drill_plant", "plant", *PLANT_RT)
        g.start("constant", "drill_controller", "constant")
        status = Listener({"/drill/recorder_status": (RecorderStatus, LATCHED)},
                          name="status_listener")
        try:
            status.wait_for(lambda: any(m.states_written > 200 for m in status.get(
                "/drill/recorder_status")), 60, "the recorder writing states")
        finally:
            status.close()
        os.kill(rec.pid, signal.SIGTERM)
        assert rec.wait(10) == 0
    assert (bag / "metadata.yaml").exists()
    seqs = [m.sequence for _, m, _ in read_messages(bag, ["/drill/state"])]
    assert len(seqs) > 100 and seqs == list(range(seqs[0], seqs[0] + len(seqs)))


def test_a_field_string_preset_runs_in_the_plant_node(tmp_path, listener):
    with Graph(tmp_path) as g:
        # a step above the string's RK4 limit is refused, naming the limit (exit 2)
        bad = g.start("plant_bad_step", "drill_plant", "plant", "--ros-args", "-p",
                      "preset:=well_a", "-p", "step:=0.01")
        assert bad.wait(60) == 2
        assert "stability limit" in g.log("plant_bad_step")
        g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "preset:=well_a",
                "-p", "initial_controller:=constant", "-p", "initial_torque:=15000.0")
        g.start("constant", "drill_controller", "constant", "--ros-args", "-p", "torque:=15000.0")
        listener.wait_for(lambda: len(listener.get("/drill/state")) > 50, 60, "states of well_a")
        st = listener.get("/drill/state")[-1]
        assert len(st.velocities) == 251 and st.weight_on_bit == 100e3
        assert all(math.isfinite(v) for v in st.velocities)
        assert "well_a" in g.log("plant") and "251 bodies" in g.log("plant")
