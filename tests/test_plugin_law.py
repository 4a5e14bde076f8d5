"""A plugin law (examples/drill_example_law) as a controller node: `ros2 run drill_controller law
damped_pi`."""
import json

from drill_msgs.msg import RunStatus
from graph import LATCHED, Graph, Listener, run_lockstep


def test_the_plugin_law_node_drives_a_lockstep_run_cleanly(tmp_path):
    lis = Listener({"/drill/run_status": (RunStatus, LATCHED)}, name="plugin_watch")
    try:
        with Graph(tmp_path) as g:
            ctl = g.start("damped_pi", "drill_controller", "law", "damped_pi", "--ros-args",
                          "-p", "target_speed:=3.0")
            lis.wait_node("damped_pi", 60, subscribes="/drill/state")
            run_lockstep(g, lis, "damped_pi")
            assert ctl.poll() is None, g.log("damped_pi")[-1500:]
    finally:
        lis.close()
    status = lis.get("/drill/run_status")[-1]
    counters = json.loads(status.counters)
    assert status.last_sequence == 200
    for key in ("fallback_steps", "timeouts", "commands_rejected", "commands_duplicate",
                "commands_spoofed"):
        assert counters.get(key, 0) == 0, (key, counters)


def test_an_unknown_law_name_is_refused_in_one_line(tmp_path):
    with Graph(tmp_path) as g:
        p = g.start("nolaw", "drill_controller", "law", "no_such_law")
        assert p.wait(60) == 2
        err = g.log("nolaw").strip().splitlines()
        assert err and "unknown control law 'no_such_law'" in err[-1] and "damped_pi" in err[-1]


def test_a_scenario_with_the_plugin_law_records_like_its_offline_run(tmp_path):
    """The scenario runner starts a plugin law as `law NAME`; the bag's run equals the offline run
    (the plugin sampled from Python through the compiled cycle)."""
    import numpy as np

    from drill_bringup.scenario import run_offline, scenario_from_dict
    from drill_bringup.scenario_runner import run_scenario
    from drill_tools.report import read_run
    sc = scenario_from_dict({
        "name": "plugin", "duration": 6.0, "control_period": 0.01,
        "plant": {"preset": "liu", "step": 0.01},
        "controllers": {"constant": {"law": "constant", "params": {"torque": 3300.0}},
                        "damped_pi": {"law": "damped_pi", "params": {"target_speed": 3.0}}},
        "timeline": [{"time": 0.0, "activate": "constant"},
                     {"time": 3.0, "activate": "damped_pi"}]})
    bag = run_scenario(sc, "lockstep", tmp_path / "plugin")
    run, _meta = read_run(bag)
    off = run_offline(sc).result
    assert list(run.active) == list(off.active) and "damped_pi" in set(run.active)
    np.testing.assert_allclose(run.bit_speed, off.bit_speed, rtol=0, atol=1e-6)
    np.testing.assert_allclose(run.applied_torque, off.applied_torque, rtol=1e-7, atol=1e-4)


def test_a_controller_on_the_events_executor_drives_a_lockstep_run_cleanly(tmp_path):
    """`executor:=events` (rclpy's EventsExecutor): SMC-III answers every state of a lockstep run
    from t = 0, with no timeout or fallback, and the node stops on Ctrl-C with exit 0."""
    from drill_bringup import processes
    lis = Listener({"/drill/run_status": (RunStatus, LATCHED)}, name="events_watch")
    try:
        with Graph(tmp_path) as g:
            ctl = g.start("smc3", "drill_controller", "smc3", "--ros-args", "-p",
                          "executor:=events")
            lis.wait_node("smc3", 60, subscribes="/drill/state")
            run_lockstep(g, lis, "smc3")
            assert ctl.poll() is None, g.log("smc3")[-1500:]
            assert processes.stop(ctl) == 0, g.log("smc3")[-1500:]
    finally:
        lis.close()
    status = lis.get("/drill/run_status")[-1]
    counters = json.loads(status.counters)
    assert status.last_sequence == 200 and counters["commands"] == 200, counters
    for key in ("fallback_steps", "timeouts", "commands_rejected", "commands_duplicate",
                "commands_spoofed"):
        assert counters.get(key, 0) == 0, (key, counters)


def test_an_unknown_executor_is_refused_in_one_line(tmp_path):
    with Graph(tmp_path) as g:
        p = g.start("smc3", "drill_controller", "smc3", "--ros-args", "-p", "executor:=turbo")
        assert p.wait(60) == 2
        err = g.log("smc3").strip().splitlines()
        assert err and "executor must be one of ['single_threaded', 'events']" in err[-1], err
