"""``scorecard NAME --external``: the contract's example node scored through the graph."""
import json

import pytest

from drill_controller.metrics import run_metrics
from drill_tools.report import read_run
from graph import Graph


@pytest.mark.slow
def test_the_contract_example_gets_a_scorecard_through_the_graph(tmp_path):
    with Graph(tmp_path) as g:
        ctl = g.start("my_pi", "drill_example_controller", "my_pi")
        card = g.start("scorecard", "drill_studies", "scorecard", "my_pi", "--external",
                       "--items", "fig9,fig11,fig9_surface", "--out", str(tmp_path / "card"),
                       "--bags", str(tmp_path / "bags"))
        assert card.wait(600) == 0, g.log("scorecard")[-2000:]
        assert ctl.poll() is None, "the example controller died"
    page = json.loads((tmp_path / "card" / "scorecard.json").read_text())
    assert page["mode"] == "external" and page["set_version"] == 2
    mine = page["items"]["fig9"]["my_pi"]
    assert mine["runs"] == 1 and list(page["items"]["fig9"])[0] == "my_pi"
    assert "no set-point channel" in page["skipped"]["fig11"] and "fig11" not in page["items"]
    assert "senses for itself" in page["skipped"]["fig9_surface"]
    # the score is the bag's: the recorded run, judged by the shared metrics
    result, _meta = read_run(tmp_path / "bags" / "scorecard_fig9_0")
    assert result.status == "completed" and set(result.active[3300:]) == {"my_pi"}
    m = run_metrics(result, 3.0, 33.0, 20.0)
    assert mine["ssi_last_window"] == pytest.approx(m["ssi_last_window"], abs=1e-12)
    if mine["settled"]:
        assert mine["settling_time"] == pytest.approx(m["settling_time"])
    assert "| **my_pi (under test)** |" in (tmp_path / "card" / "scorecard.md").read_text()
