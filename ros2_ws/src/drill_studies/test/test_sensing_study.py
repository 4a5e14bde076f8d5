"""The sensing study's runs: the law on the chain's estimate, scored as the atlas scores."""
import pytest

from drill_studies.sensing_study import CASES, jobs, run_case


@pytest.mark.slow
def test_smc3_on_wired_pipe_estimates_is_scored_with_its_estimate_error():
    r = run_case("smc3", [c[0] for c in CASES].index("wired pipe"), keep=True)
    assert r["case"] == "wired pipe" and r["frames"] > 19_000  # one frame per control period
    assert r["rms_steady"] < 0.01 and r["settled"]
    assert len(r["trace"]["time"]) == len(r["trace"]["estimate"]) > 3000


def test_the_truth_case_has_no_estimate_error_and_the_plan_covers_every_law_and_case():
    r = run_case("stiff_pi", 0)
    assert r["rms_stick_slip"] == 0.0 == r["rms_steady"] and r["frames"] == 0
    plan = jobs(2)
    assert {(j["law"], j["case"]) for j in plan if "samples" not in j and "sensors" not in j} >= {
        (law, c) for law in ("smc1", "smc2", "smc3", "soft_torque", "stiff_pi") for c in range(len(CASES))}
    assert sum(1 for j in plan if j.get("samples")) == 2 * 3 * 2 * 2
