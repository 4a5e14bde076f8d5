"""Integration: the bag tools on the committed example bag, and the benchmark smoke run."""
import subprocess
import time
from pathlib import Path

import pytest

from drill_bringup.processes import find_executable, node_env
from drill_msgs.msg import DrillState
from graph import QOS, Graph, Listener, stamp

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "bags" / "examples" / "example_smc3_switch"


def run(pkg, exe, *args, timeout=180):
    return subprocess.run([str(find_executable(pkg, exe)), *args], capture_output=True, text=True,
                          env=node_env(), timeout=timeout)


def test_hil_regression_passes_on_the_example_bag_and_fails_on_a_changed_law():
    ok = run("drill_bringup", "hil_regression", str(EXAMPLE), "--controller", "smc3")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert '"compared": 1501' in ok.stdout and '"max_abs_difference": 0.0' in ok.stdout
    changed = run("drill_bringup", "hil_regression", str(EXAMPLE), "--controller", "smc3",
                  "--param", "surface_gain=0.31")
    assert changed.returncode == 1 and "FAILED" in changed.stderr


def test_replay_republishes_states_with_their_timing(tmp_path):
    lis = Listener({"/drill/state": (DrillState, QOS)})
    try:
        with Graph(tmp_path) as g:
            t0 = time.monotonic()
            p = g.start("replay", "drill_tools", "replay", str(EXAMPLE), "--rate", "10",
                        "--topics", "/drill/state", "/clock", "--wait-subscribers", "1")
            assert p.wait(90) == 0
            wall = time.monotonic() - t0
        lis.wait_for(lambda: len(lis.get("/drill/state")) >= 3001, 30.0, "every replayed state")
        got = lis.get("/drill/state")
    finally:
        lis.close()
    assert [m.sequence for m in got] == list(range(3001))
    assert stamp(got[-1]) == pytest.approx(30.0)
    assert wall > 2.9  # 30 s of simulated time at rate 10 (the bag is on simulated time)


def test_report_and_truncated_bag_errors(tmp_path):
    rep = run("drill_tools", "report", str(EXAMPLE), "--out", str(tmp_path / "r"))
    assert rep.returncode == 0 and (tmp_path / "r" / "example_smc3_switch.png").exists()
    assert "stick_events_after_switch_on" in rep.stdout
    bad = tmp_path / "bad"
    bad.mkdir()
    data = (EXAMPLE / "example_smc3_switch_0.mcap").read_bytes()
    (bad / "bad_0.mcap").write_bytes(data[: len(data) // 3])
    rep = run("drill_tools", "report", str(bad))
    assert rep.returncode == 1 and "bag_recover" in rep.stderr
    fixed = run("drill_tools", "bag_recover", str(bad), "--out", str(tmp_path / "fixed"))
    assert fixed.returncode == 0 and "recovered" in fixed.stdout


@pytest.mark.slow  # a benchmark: every stage of `bench --smoke` (make test-all)
def test_benchmark_smoke_run(tmp_path):
    out = run("drill_studies", "bench", "--smoke", "--out", str(tmp_path), timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    doc = (tmp_path / "benchmarks_smoke.md").read_text()
    assert "| lockstep / ping-pong |" in doc and "lost: **0**" in doc
    assert "| lockstep slowdown with `live`, one client |" in doc and "Live view (`live`" in doc
    # in a log (stderr not a terminal): a line per stage, no progress bar
    assert "[bench] live:" in out.stderr and "\r" not in out.stderr


def _lockstep_bag(folder, seconds=3.0, rate=100, run_states=(), state_type=None):
    """A bag as the recorder writes a lockstep run (simulated log times), with a parameter event.

    ``run_states``: RunStatus (state, reason) written at the start, the middle and the end.
    ``state_type``: another type name stored for /drill/state (the bytes stay DrillState's).
    """
    from drill_tools.synthetic_bag import write_state_bag
    n = int(seconds * rate) + 1
    at = {round(i * (n - 1) / max(1, len(run_states) - 1)): rs for i, rs in enumerate(run_states)}
    return write_state_bag(folder, [k / rate for k in range(n)], state_type=state_type, clock=True,
                           parameter_event_at=10, run_status=at)


@pytest.mark.parametrize("run_states,code,verdict", [
    ([(0, ""), (1, ""), (2, "duration reached")], 0, "completed"),
    ([(0, ""), (1, ""), (3, "diverged: bit speed 1e6 rad/s")], 1,
     "run failed: diverged: bit speed 1e6 rad/s"),
    ([(0, ""), (1, "")], 1, "run incomplete: the record ends while the run was running"),
    ([], 1, "run incomplete: no run status recorded")])
def test_report_takes_the_verdict_from_the_recorded_run_status(tmp_path, run_states, code,
                                                               verdict):
    import json
    _lockstep_bag(tmp_path / "run", run_states=run_states)
    rep = run("drill_tools", "report", str(tmp_path / "run"), "--out", str(tmp_path / "r"),
              "--target-speed", "5")
    assert rep.returncode == code, rep.stderr
    status = json.loads((tmp_path / "r" / "run_metrics.json").read_text())["status"]
    if code:
        assert verdict in rep.stderr and "Traceback" not in rep.stderr
        assert status == verdict.split()[1].rstrip(":")
    else:
        assert status == "completed" and rep.stderr == ""


def test_report_refuses_a_bag_whose_state_topic_has_another_type(tmp_path):
    _lockstep_bag(tmp_path / "run", state_type="std_msgs/msg/String", run_states=[(2, "")])
    rep = run("drill_tools", "report", str(tmp_path / "run"))
    assert rep.returncode == 1 and "Traceback" not in rep.stderr
    assert "/drill/state holds std_msgs/msg/String, not drill_msgs/msg/DrillState" in rep.stderr
    assert len(rep.stderr.strip().splitlines()) == 1


def test_replay_sends_the_stored_bytes_volatile_in_simulated_time_without_graph_topics(tmp_path):
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.qos import DurabilityPolicy
    bag = tmp_path / "run"
    stored = _lockstep_bag(bag)
    lis = Listener({})
    raw = []
    lis.node.create_subscription(DrillState, "/drill/state",
                                 lambda data: raw.append((time.monotonic(), data)), QOS, raw=True)
    events = []
    lis.node.create_subscription(ParameterEvent, "/parameter_events",
                                 lambda m: events.append(m.node), QOS)
    try:
        with Graph(tmp_path / "replay") as g:
            p = g.start("replay", "drill_tools", "replay", str(bag), "--rate", "1",
                        "--wait-subscribers", "1")
            lis.wait_for(lambda: lis.node.get_publishers_info_by_topic("/drill/state"), 30,
                         "the replay's writer")
            offered = lis.node.get_publishers_info_by_topic("/drill/state")[0].qos_profile
            assert p.wait(60) == 0, g.log("replay")
        lis.wait_for(lambda: len(raw) >= len(stored), 10, "every replayed state")
    finally:
        lis.close()
    assert offered.durability == DurabilityPolicy.VOLATILE
    assert [d for _t, d in raw] == stored, "the replayed bytes are not the stored bytes"
    took = raw[-1][0] - raw[0][0]
    assert took == pytest.approx(
        3.0, rel=0.05), f"3 s of simulated time replayed in {took:.2f} s at --rate 1"
    assert "/smc3" not in events, "a recorded parameter event was replayed into the graph"


def _bag_of_states(folder, stamps, data=None, type_name="drill_msgs/msg/DrillState"):
    """A bag of /drill/state messages at the given simulated times (``data``: other bytes for
    each)."""
    from drill_tools.synthetic_bag import write_state_bag
    write_state_bag(folder, stamps, data=data, bit_speed=lambda k: 0.0,
                    state_type=None if type_name == "drill_msgs/msg/DrillState" else type_name)


@pytest.mark.parametrize("make,args,match", [
    (lambda p: _bag_of_states(p, [0.0, 0.01]), ["--rate", "1e-300"],
     "--rate must be 0 (as fast as possible) or in"),
    (lambda p: _bag_of_states(p, [0.0, 0.01]), ["--topics", "/foo"], "cannot replay ['/foo']"),
    (lambda p: _bag_of_states(p, [0.0, 0.01]), ["--topics", "/clock", "--wait-subscribers", "1"],
     "no messages of ['/clock']"),
    (lambda p: _bag_of_states(p, [0.0, 0.01], type_name="std_msgs/msg/String"), [],
     "/drill/state holds std_msgs/msg/String (cdr), not drill_msgs/msg/DrillState"),
    (lambda p: _bag_of_states(p, [0.0, 0.01], data=b"\x00\x01\x00\x00\xff\xff\xff"), [],
     "does not decode as drill_msgs/msg/DrillState"),
])
def test_replay_refuses_what_it_cannot_send_in_one_line(tmp_path, make, args, match):
    make(tmp_path / "bag")
    out = run("drill_tools", "replay", str(tmp_path / "bag"), *args, timeout=60)
    assert out.returncode == 2, out.stderr
    assert match in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_replay_announces_a_long_gap_and_ends_on_sigterm_within_it(tmp_path):
    import signal
    _bag_of_states(tmp_path / "bag", [0.0, 0.01, 1e6])
    lis = Listener({"/drill/state": (DrillState, QOS)})
    try:
        with Graph(tmp_path / "replay") as g:
            p = g.start("replay", "drill_tools", "replay", str(tmp_path / "bag"),
                        "--wait-subscribers", "1")
            # the second state sent: the replay's next step is the gap of 1e6 s
            lis.wait_for(lambda: len(lis.get("/drill/state")) >= 2, 60, "states before the gap")
            t0 = time.monotonic()
            p.send_signal(signal.SIGTERM)
            assert p.wait(10) == 0
            assert time.monotonic() - t0 < 5
            log = g.log("replay")
            assert "s away (a gap in the bag's log times; Ctrl-C ends the replay)" in log, log
            assert "Traceback" not in log
    finally:
        lis.close()
