"""The scorecard: its set, the external runs' scenarios, and a law's page."""
import json
import math
import re

import pytest

from drill_studies.scorecard import (ScorecardError, external_runs, item_spec, load_set,
                                     scenario_of, score, summarize)

SET = load_set()


def test_the_set_is_versioned_and_every_item_is_a_valid_spec_for_every_reference():
    assert SET.version == 2 and set(SET.references) == {"smc3", "soft_torque", "z_torque",
                                                        "stiff_pi"}
    assert list(SET.items) == ["fig9", "fig11", "wob_steps", "delay", "saturation", "fig9_surface",
                               "fig9_mud_pulse", "mc_1x", "mc_2x"]
    for name, item in SET.items.items():
        spec = item_spec(name, item, {"cut": {"law": "smc1"}, **SET.references})
        assert spec.control_period("z_torque") == 0.001 and spec.control_period("cut") == 0.01
    mc = item_spec("mc_2x", SET.items["mc_2x"], SET.references)
    assert mc.samples == 10 and mc.bounds_scale == 2.0 and len(mc.runs()) == 4 * 4 * 10
    assert item_spec("mc_1x", SET.items["mc_1x"], SET.references,
                     samples=SET.external_samples).samples == 2


def test_an_external_run_is_the_item_cell_and_draw_with_the_node_under_test():
    spec = item_spec("mc_1x", SET.items["mc_1x"], SET.references, samples=2)
    runs = external_runs(spec, "my_pi", 3.0)
    assert [(r["target_speed"], r["weight_on_bit"], r["sample"]) for r in runs] == [
        (3.0, 30000.0, 0), (3.0, 30000.0, 1), (3.0, 40000.0, 0), (3.0, 40000.0, 1)]
    reference = [r for r in spec.runs() if r["controller"] == "smc3" and r["target_speed"] == 3.0]
    for mine, theirs in zip(runs, reference):  # the same true strings as the references meet
        assert {k: mine[k] for k in spec.sampled_parameters()} == {
            k: theirs[k] for k in spec.sampled_parameters()}
    sc = scenario_of(spec, runs[3], "my_pi")
    assert (sc.controller_under_test == "my_pi" and sc.is_external("my_pi")
            and sc.target_speed() == 3.0)
    assert sc.plant_overrides["weight_on_bit"] == 40000.0
    assert sc.plant_overrides["table_inertia"] == runs[3]["table_inertia"]
    delay = item_spec("saturation", SET.items["saturation"], SET.references)
    sc = scenario_of(delay, external_runs(delay, "my_pi", 3.0)[0], "my_pi")
    assert sc.plant_node["max_torque"] == 5000.0 and sc.plant_node["min_torque"] == -5000.0
    assert external_runs(item_spec("fig11", SET.items["fig11"], SET.references), "my_pi",
                         3.0) == []


def test_a_sensing_item_runs_the_law_on_the_estimate_not_the_truth():
    from drill_studies.scorecard import run_offline
    spec = item_spec("fig9_surface", SET.items["fig9_surface"], {"smc3": {"law": "smc3"}})
    (row, rec), = run_offline(spec)
    assert row["sensing"] == "surface"
    (truth_row,
     truth), = run_offline(item_spec("fig9", SET.items["fig9"], {"smc3": {"law": "smc3"}}))
    assert len(rec.time) == len(truth.time) == 20001
    # 92 s against 87 s
    assert row["settled"] and row["settling_time"] != truth_row["settling_time"]
    assert not (rec.commanded_torque[3400:] == truth.commanded_torque[3400:]).all()


def test_summaries_count_settled_runs_and_take_medians_of_the_settled():
    rows = [{"settled": True, "settling_time": 80.0, "ssi_last_window": 0.0,
             "torque_total_variation_per_s": 1.0, "torque_peak_to_peak": 2.0},
            {"settled": False, "settling_time": None, "ssi_last_window": 1.0,
             "torque_total_variation_per_s": 3.0, "torque_peak_to_peak": 4.0}]
    s = summarize(rows)
    assert (s["runs"], s["settled"], s["settling_time"], s["ssi_last_window"]) == (2, 1, 80.0, 0.5)
    assert 0 < s["settled_interval"][0] < 0.5 < s["settled_interval"][1] < 1


def test_a_plugin_law_gets_a_page_beside_the_references(tmp_path):
    page = score("damped_pi", out=tmp_path, items=["fig9", "saturation"])
    assert list(page["items"]["fig9"]) == ["damped_pi", "smc3", "soft_torque", "z_torque",
                                           "stiff_pi"]
    assert all(s["runs"] == 1 for s in page["items"]["fig9"].values())
    # SMC-III on Fig. 9 settles (docs/paper_reproduction.md); the stiff PI does not
    # (docs/robustness.md)
    assert (page["items"]["fig9"]["smc3"]["settled"] == 1
            and page["items"]["fig9"]["stiff_pi"]["settled"] == 0)
    assert json.loads((tmp_path / "scorecard.json").read_text())["set_version"] == 2
    md = (tmp_path / "scorecard.md").read_text()
    assert "| **damped_pi (under test)** |" in md and "Set version **2**" in md
    assert (tmp_path / "scorecard_bit_speed.png").stat().st_size > 10_000
    assert math.isfinite(page["items"]["saturation"]["damped_pi"]["torque_peak_to_peak"])
    assert page["items"]["saturation"]["damped_pi"]["torque_peak_to_peak"] <= 10_000.0


@pytest.mark.parametrize("args,message", [
    (("no_such_law",), "unknown control law 'no_such_law'"),
    (("smc3", False, None, ["fig99"]), "unknown item(s) ['fig99']"),
    (("1bad", True), "the node name must be a node name"),
    (("my_pi", True, None, None, 3.0, 60.0, None, "__bags__"), "exists and is not empty"),
])
def test_what_cannot_be_scored_is_refused_in_one_line(tmp_path, args, message):
    if args[-1] == "__bags__":
        (tmp_path / "bags" / "old_run").mkdir(parents=True)
        args = (*args[:-1], tmp_path / "bags")
    with pytest.raises(ScorecardError, match=re.escape(message)):
        score(*args)
