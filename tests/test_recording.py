"""Integration: scenarios through the ROS graph, recorded bags, determinism, recovery, reports."""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from drill_tools.bag import BagError, read_messages, recover
from drill_tools.report import bag_metrics, read_run
from drill_bringup.scenario import load_scenario, run_offline, scenario_from_dict
from drill_bringup.scenario_runner import run_scenario
from graph import LATCHED, QOS, Graph, Listener

pytestmark = pytest.mark.ros

SHORT = {
    "name": "short_switch_wob", "description": "test", "duration": 20.0, "control_period": 0.01,
    "plant": {"preset": "liu", "step": 0.01},
    "controllers": {"constant": {"law": "constant", "params": {"torque": 3300.0}},
            "smc3": {"law": "smc3"}},
    "timeline": [{"time": 0.0, "activate": "constant"}, {"time": 5.0, "activate": "smc3"},
                 {"time": 12.0, "weight_on_bit": 40000.0}],
}


def states_of(bag):
    return [m for t, m, _ in read_messages(bag, ["/drill/state"])]


def test_lockstep_runs_are_bit_identical_and_follow_the_timeline(tmp_path):
    sc = scenario_from_dict(SHORT)
    streams = []
    for i in range(2):
        bag = run_scenario(sc, "lockstep", tmp_path / f"run{i}")
        st = states_of(bag)
        assert [m.sequence for m in st] == list(range(2001))
        streams.append([(m.sequence, tuple(m.angles), tuple(m.velocities), m.applied_torque,
                         m.bit_torque, m.weight_on_bit, m.active_controller) for m in st])
    assert streams[0] == streams[1]
    st = states_of(tmp_path / "run0")
    first_smc3 = next(m for m in st if m.active_controller == "smc3")
    assert first_smc3.sequence == 500
    first_wob = next(m for m in st if m.weight_on_bit == 40000.0)
    assert first_wob.sequence == 1200
    cmds = {(m.state_sequence, m.controller) for _, m,
            _ in read_messages(tmp_path / "run0", ["/drill/torque_cmd"])}
    assert (500, "smc3") in cmds and (500, "constant") not in cmds and (499, "constant") in cmds


@pytest.mark.parametrize("duration", [
    pytest.param(45.0, id="through_the_switch_45s"),
    # the whole figure: make test-all, `paper`
    pytest.param(None, id="whole_200s", marks=pytest.mark.slow)])
def test_fig9_through_ros_matches_the_offline_run(tmp_path, duration):
    sc = load_scenario("fig9_smc3")
    if duration is not None:
        sc = scenario_from_dict({**sc.to_dict(), "duration": duration})
    bag = run_scenario(sc, "lockstep", tmp_path / "fig9")
    run, meta = read_run(bag)
    ros = bag_metrics(run, meta)
    off_run = run_offline(sc)
    off = off_run.metrics()
    # same engine and laws; the only difference is time through ns stamps (1e-9 s)
    assert run.status == "completed" and len(run.time) == len(off_run.result.time)
    np.testing.assert_allclose(run.bit_speed, off_run.result.bit_speed, rtol=0, atol=1e-8)
    np.testing.assert_allclose(run.angles, off_run.result.angles, rtol=0, atol=1e-6)
    np.testing.assert_allclose(run.applied_torque, off_run.result.applied_torque, rtol=1e-9,
                               atol=1e-6)
    np.testing.assert_allclose(run.bit_torque, off_run.result.bit_torque, rtol=1e-9, atol=1e-6)
    assert list(run.active) == list(off_run.result.active)
    assert ros["settling_time"] == pytest.approx(off["settling_time"], abs=0.011, nan_ok=True)
    assert ros["stick_events_after_switch_on"] == off["stick_events_after_switch_on"]
    for key in ("final_abs_s", "torque_peak_to_peak", "ssi_last_window",
                "bit_speed_mean_last_window"):
        assert ros[key] == pytest.approx(off[key], rel=1e-6, abs=1e-9), key
    assert json.loads(meta["scenario"])["name"] == "fig9_smc3" and meta["git_revision"]


# 20 s of a 1 kHz lockstep run: make test-all (the recorder under load: the reliability tests)
@pytest.mark.slow
def test_1khz_bag_has_every_message_and_opens_in_other_tools(tmp_path):
    sc = scenario_from_dict({**SHORT, "duration": 5.0, "control_period": 0.001,
                             "plant": {"preset": "liu", "step": 0.001},
                             "timeline": [{"time": 0.0, "activate": "constant"}]})
    bag = run_scenario(sc, "lockstep", tmp_path / "khz")
    seqs = [m.sequence for m in states_of(bag)]
    assert seqs == list(range(5001))
    cmd_seqs = sorted(m.state_sequence for _, m, _ in read_messages(bag, ["/drill/torque_cmd"]))
    assert sorted(set(cmd_seqs)) == list(range(5001))
    # a state resent after lockstep_resend (a starved controller) may be answered twice: both are
    # recorded, and the plant counts the second
    counters = json.loads([m for _, m,
                           _ in read_messages(bag, ["/drill/run_status"])][-1].counters)
    assert len(cmd_seqs) - 5001 <= counters.get("commands_duplicate",
                                                0) + counters.get("commands_late", 0)
    # rosbags (independent reader) sees the same counts
    from rosbags.rosbag2 import Reader
    with Reader(bag) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        assert counts["/drill/state"] == 5001 and counts["/drill/torque_cmd"] == len(cmd_seqs)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    doctor = subprocess.run([str(Path(sys.executable).parent / "pymcap-cli"), "doctor",
                             str(bag / "khz_0.mcap")], capture_output=True, text=True)
    assert doctor.returncode == 0, doctor.stdout + doctor.stderr
    # log times on the simulated clock: 5 s of run are 5 s of bag, whatever the wall time was
    from mcap.reader import make_reader
    with open(bag / "khz_0.mcap", "rb") as f:
        logs = [(ch.topic, m.log_time, m.publish_time) for _s, ch,
                m in make_reader(f).iter_messages(
            topics=["/drill/state", "/drill/torque_cmd"])]
    state_logs = sorted(t for topic, t, _p in logs if topic == "/drill/state")
    assert state_logs[0] == 0 and state_logs[-1] == 5_000_000_000
    assert set(t for topic, t, _p in logs if topic == "/drill/torque_cmd") <= set(state_logs)
    assert "passed MCAP doctor checks" in " ".join(doctor.stdout.split()), doctor.stdout[-400:]
    assert all(p == t for _topic, t, p in logs), "publish time on the same clock"
    assert meta["duration"]["nanoseconds"] == 5_000_000_000


def test_a_companion_that_exits_is_logged_and_the_run_goes_on(tmp_path, capfd):
    # a companion (an attacker of the reliability study) is not the system under test: its exit
    # is no failure of the run, which ends complete. This one exits at once (a standard-library
    # module refusing a missing file, long before the run's nodes are in the graph).
    sc = scenario_from_dict({**SHORT, "duration": 2.0,
                             "timeline": [{"time": 0.0, "activate": "constant"}]})
    bag = run_scenario(sc, "lockstep", tmp_path / "run",
                       companions=[("json.tool", ["/nonexistent/companion.json"])])
    assert [m.sequence for m in states_of(bag)] == list(range(201))
    assert "companion 'json.tool /nonexistent/companion.json' exited with 2" in \
        capfd.readouterr().err


def test_a_foreign_clock_is_flagged_recorded_and_fails_the_run(tmp_path):
    from drill_bringup.scenario_runner import RunFailed
    from rosgraph_msgs.msg import Clock
    sc = scenario_from_dict({**SHORT, "duration": 3.0,
                             "timeline": [{"time": 0.0, "activate": "smc3"}]})
    with Graph(tmp_path / "fake") as g:
        g.start_module("fake_clock", "drill_studies.attack_nodes", "fake_clock", "--time", "1e9")
        # in the graph before the plant starts (a 3 s lockstep run takes a fraction of a second)
        lis = Listener({"/clock": (Clock, QOS)}, name="fake_clock_watch")
        try:
            lis.wait_for(lambda: any(m.clock.sec >= 10**9 for m in lis.get("/clock")), 30,
                         "the fake clock")
        finally:
            lis.close()
        # the plant knows only the writers its own discovery has found, which on a busy machine
        # lags the listener's by a second or more: it listens to the graph for 5 s before state 0
        with pytest.raises(
            RunFailed, match="FAULT_FOREIGN_CLOCK: a node other than the plant published /clock"):
            run_scenario(sc, "lockstep", tmp_path / "run", plant_extra={"discovery_time": 5.0})
    flagged = [m.sequence for m in states_of(tmp_path / "run") if m.faults & 128]
    assert len(flagged) > 150, "states while the fake clock ran are not flagged"
    # named once discovery has its name (an endpoint may be seen before its node's name)
    assert "/clock is also published by [" in (tmp_path / "run_logs" / "plant.log").read_text()
    # the bag's /clock is the plant's alone
    clocks = [m.clock.sec for _, m, _ in read_messages(tmp_path / "run", ["/clock"])]
    assert clocks and max(clocks) <= 3
    run, _meta = read_run(tmp_path / "run")
    assert run.status == "faulted" and "FAULT_FOREIGN_CLOCK" in run.message


def test_recorder_on_a_full_disk_stops_in_one_line_and_the_bag_is_recoverable(tmp_path):
    import resource
    from drill_bringup.processes import find_executable, node_env, stop
    bag = tmp_path / "full"
    log = open(tmp_path / "recorder.log", "w")
    # a file-size limit stands in for a full disk: a write past it fails (EFBIG; Python ignores
    # SIGXFSZ)
    rec = (subprocess.Popen([str(find_executable("drill_tools", "record")), "--ros-args", "-p",
                             f"bag:={bag}"], env=node_env(), stdout=log, stderr=subprocess.STDOUT,
                             start_new_session=True, preexec_fn=lambda: resource.setrlimit(
                                 resource.RLIMIT_FSIZE, (100_000, 100_000))))
    try:
        with Graph(tmp_path) as g:
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "publish_rate:=1000.0",
                    "-p", "initial_torque:=3300.0")
            g.start("constant", "drill_controller", "constant")
            code = rec.wait(120)
    finally:
        stop(rec)
        log.close()
    text = (tmp_path / "recorder.log").read_text()
    assert code == 4, text[-2000:]
    assert text.count("cannot write") == 1 and "File too large" in text and "bag_recover" in text
    assert "Traceback" not in text
    assert (bag / "metadata.yaml").exists()
    folder, count = recover(bag, tmp_path / "recovered")
    assert count > 100


def test_killed_recorder_is_recoverable(tmp_path):
    from drill_msgs.msg import RecorderStatus
    bag = tmp_path / "killed"
    with Graph(tmp_path) as g:
        lis = Listener({"/drill/recorder_status": (RecorderStatus, LATCHED)},
                       name="killed_recorder_watch")
        try:
            rec = g.start("recorder", "drill_tools", "record", "--ros-args", "-p", f"bag:={bag}")
            g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "publish_rate:=1000.0",
                    "-p", "initial_torque:=3300.0")
            g.start("constant", "drill_controller", "constant")
            # killed once it has written well over a chunk of states and commands (the status says
            # so)
            lis.wait_for(lambda: (st := lis.get("/drill/recorder_status"))
                         and st[-1].states_written > 2000 and st[-1].commands_written > 2000, 60,
                         "2,000 states and commands recorded")
            status = lis.get("/drill/recorder_status")[-1]
        finally:
            # closed before the kill: a participant sending to a SIGKILLed node's shared-memory
            # port can hang or crash inside Fast DDS (seen here: a segfault in destroy_node)
            lis.close()
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(5)
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(BagError, match="bag_recover"):
        list(read_messages(bag))
    folder, count = recover(bag, tmp_path / "recovered")
    st = states_of(folder)
    assert count > 1000 and len(st) > 500
    seq = [m.sequence for m in st]
    assert all(b > a for a, b in zip(seq, seq[1:])), "in order, no duplicate"
    # a realtime 1 kHz run does not wait for its recorder: on a busy machine the writer's history
    # can overrun it (a third of the states, seen with one core busy), so no share of the run is
    # promised. Any gap up to the recorder's last report must be in that report, never silent.
    gaps = sum(b - a - 1 for a, b in zip(seq, seq[1:]) if b <= status.last_state_sequence)
    assert gaps <= status.messages_lost, (gaps, status.messages_lost)


def test_scenario_errors_are_clear(tmp_path):
    from drill_bringup.scenario import ScenarioError
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ncontrollers: {a: {law: smc9}}\ntimeline: [{time: 0, activate: a}]\n")
    with pytest.raises(ScenarioError, match="unknown controller 'smc9'"):
        load_scenario(bad)
    bad.write_text("timeline: [\n")
    with pytest.raises(ScenarioError, match="broken YAML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="activates unknown controller 'b'"):
        scenario_from_dict({**SHORT, "timeline": [{"time": 0.0, "activate": "b"}]})
    with pytest.raises(ScenarioError, match="weight on bit must be >= 0 N"):
        scenario_from_dict({**SHORT, "timeline": SHORT["timeline"] + [{"time": 1.0,
                                                                       "weight_on_bit": -1.0}]})


def _foxglove_decode(mcap: Path) -> dict:
    """Every message of ``mcap`` decoded by Foxglove's libraries (tools/foxglove_decode, node)."""
    import shutil
    tool = Path(__file__).resolve().parents[1] / "tools" / "foxglove_decode"
    if shutil.which("node") is None:
        pytest.skip("node is not installed: the Foxglove decoding check needs it "
                    "(scripts/setup.sh installs its npm packages when node is there)")
    assert (tool / "node_modules" / "@foxglove" / "rosmsg2-serialization").is_dir(), \
        "node is here but tools/foxglove_decode/node_modules is not: run scripts/setup.sh"
    out = subprocess.run(["node", str(tool / "decode.mjs"), str(mcap)], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:] + out.stdout[-2000:]
    return json.loads(out.stdout)


@pytest.mark.parametrize("source", ["recorded now", "example bag"])
def test_bags_decode_with_the_libraries_foxglove_reads_them_with(tmp_path, source):
    if source == "recorded now":
        bag = run_scenario(scenario_from_dict(SHORT), "lockstep", tmp_path / "fox")
    else:
        bag = Path(__file__).resolve().parents[1] / "bags" / "examples" / "example_smc3_switch"
    mcap = next(bag.glob("*.mcap"))
    decoded = _foxglove_decode(mcap)
    assert decoded["errors"] == []
    ours = {}
    for topic, msg, log_time in read_messages(bag, None):
        ours.setdefault(topic, []).append((log_time, msg))
    assert {t for t, e in decoded["topics"].items() if e["count"]} == set(ours)
    for topic, entry in decoded["topics"].items():
        assert entry["count"] == len(ours.get(topic, [])), topic
        assert entry["trailing"] <= 3, (
            f"{topic}: {entry['trailing']} bytes left: the schema does not fit the data")
    # Foxglove's reader streams the file in write order, ours reads in log-time order: under load
    # the recorder writes a message of one controller before an older one of another (at a switch)
    states = sorted(decoded["topics"]["/drill/state"]["messages"],
                    key=lambda f: (f["log_time"], f["msg"]["sequence"]))
    for fox, (log_time, msg) in zip(states, ours["/drill/state"]):
        m = fox["msg"]
        assert fox["log_time"] == log_time
        assert (m["sequence"], m["bit_speed"], m["table_speed"], m["weight_on_bit"],
                m["active_controller"]) == \
            (msg.sequence, msg.bit_speed, msg.table_speed, msg.weight_on_bit,
             msg.active_controller)
        assert (m["velocities"] == list(msg.velocities)
                and m["header"]["stamp"]["nanosec"] == msg.header.stamp.nanosec)
    fox_cmds = sorted((f["log_time"], f["msg"]["state_sequence"], f["msg"]["controller"],
                       f["msg"]["torque"], f["msg"]["sliding_surface"])
                       for f in decoded["topics"]["/drill/torque_cmd"]["messages"])
    our_cmds = sorted((t, m.state_sequence, m.controller, m.torque, m.sliding_surface)
                      for t, m in ours["/drill/torque_cmd"])
    assert fox_cmds == our_cmds


def test_a_field_string_runs_through_ros_like_offline(tmp_path):
    # the shipped field scenario, shortened: 251 bodies, derived model inputs in the controller
    # nodes
    data = yaml.safe_load((Path(load_scenario("field_well_a").source)).read_text())
    data.update(duration=12.0, timeline=[{"time": 0.0, "activate": "stiff_pi"},
                                         {"time": 6.0, "activate": "soft_torque"},
                                         {"time": 9.0, "weight_on_bit": 120000.0}])
    sc = scenario_from_dict(data)
    bag = run_scenario(sc, "lockstep", tmp_path / "field")
    st = states_of(bag)
    assert [m.sequence for m in st] == list(range(1201))
    assert len(st[-1].velocities) == 251 and st[-1].weight_on_bit == 120000.0
    assert next(m for m in st if m.active_controller == "soft_torque").sequence == 600
    off = run_offline(sc).result
    run, _meta = read_run(bag)
    # the same engine and laws; time reaches the nodes as ns stamps, so a located stick event may
    # move by ~1e-9 s
    np.testing.assert_allclose(run.bit_speed, off.bit_speed, rtol=0, atol=1e-6)
    np.testing.assert_allclose(run.applied_torque, off.applied_torque, rtol=1e-7, atol=1e-4)
    assert list(run.active) == list(off.active)
