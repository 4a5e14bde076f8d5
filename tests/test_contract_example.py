"""The controller of docs/controller_contract.md, run as written against a lockstep plant."""
import json
import re
from pathlib import Path

from drill_msgs.msg import RunStatus
from graph import LATCHED, Graph, Listener, run_lockstep

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "drill_example_controller"


def test_the_contract_shows_the_example_package_as_it_is():
    doc = (ROOT / "docs" / "controller_contract.md").read_text()
    code = re.search(r"## 8\. .*?```python\n(.*?)```", doc, re.S).group(1)
    assert code == (EXAMPLE / "drill_example_controller" / "my_pi.py").read_text()
    imports = set(re.findall(r"^(?:from|import) (\w+)", code, re.M))
    assert imports == {"math", "rclpy",
                       "drill_msgs"}, "the example uses nothing of ours but drill_msgs"
    deps = set(re.findall(r"<depend>(\w+)</depend>", (EXAMPLE / "package.xml").read_text()))
    assert deps == {"rclpy", "drill_msgs"}


def test_the_contract_example_drives_a_lockstep_run_cleanly(tmp_path):
    lis = Listener({"/drill/run_status": (RunStatus, LATCHED)}, name="contract_watch")
    try:
        with Graph(tmp_path) as g:
            ctl = g.start("my_pi", "drill_example_controller", "my_pi")
            run_lockstep(g, lis, "my_pi")
            assert ctl.poll() is None, "the example controller died"
    finally:
        lis.close()
    counters = json.loads(lis.get("/drill/run_status")[-1].counters)
    assert lis.get("/drill/run_status")[-1].last_sequence == 200
    for key in ("fallback_steps", "timeouts", "commands_rejected", "commands_duplicate",
                "commands_spoofed", "commands_late", "commands_future"):
        assert counters.get(key, 0) == 0, (key, counters)


def test_the_contract_example_runs_a_shipped_scenario_as_its_controller_under_test(tmp_path):
    """`scenario NAME --controller-under-test my_pi`: the user's node, started by the user,
    replaces the scenario's controller under test; the run records to a complete bag and reports as
    ours do."""
    import yaml

    from drill_bringup.scenario import load_scenario
    from drill_tools.report import bag_metrics, read_run
    short = load_scenario("fig9_smc3").to_dict()
    short.update(name="fig9_short", duration=8.0, timeline=[{"time": 0.0, "activate": "constant"},
                                                            {"time": 4.0, "activate": "smc3"}])
    (tmp_path / "fig9_short.yaml").write_text(yaml.safe_dump(short))
    bag = tmp_path / "bag"
    with Graph(tmp_path) as g:
        ctl = g.start("my_pi", "drill_example_controller", "my_pi")
        run = g.start("scenario", "drill_bringup", "scenario", str(tmp_path / "fig9_short.yaml"),
                      "--controller-under-test", "my_pi", "--bag", str(bag))
        assert run.wait(300) == 0, g.log("scenario")[-2000:]
        assert ctl.poll() is None, "the example controller died"
    result, meta = read_run(bag)
    assert result.status == "completed" and len(result.time) == 801
    assert list(result.active[:400]) == ["constant"] * 400 and set(result.active[400:]) == {
        "my_pi"}
    scenario = json.loads(meta["scenario"])
    assert scenario["controllers"]["my_pi"] == {"external": True, "target_speed": 3.0}
    assert "smc3" not in scenario["controllers"]
    assert bag_metrics(result, meta)["stick_events_after_switch_on"] >= 0


def test_an_absent_controller_under_test_is_named_in_one_line(tmp_path):
    with Graph(tmp_path) as g:
        run = (g.start("scenario", "drill_bringup", "scenario", "fig9_smc3",
                       "--controller-under-test", "nobody_here", "--external-wait", "3", "--bag",
                       str(tmp_path / "bag")))
        assert run.wait(120) == 1
        assert "external controller(s) ['nobody_here'] did not appear in 3 s" in g.log("scenario")
