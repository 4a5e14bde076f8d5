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
        (law, c) for law in ("smc1", "smc2", "smc3", "soft_torque", "stiff_pi")
        for c in range(len(CASES))}
    assert sum(1 for j in plan if j.get("samples")) == 2 * 3 * 2 * 2


def test_the_atlas_takes_sensing_as_a_grid_axis():
    from drill_studies.atlas import columns_of
    from drill_studies.atlas_runs import run_chunk
    from drill_studies.atlas_spec import AtlasSpecError, parse_spec
    spec = parse_spec({"name": "s", "base": "fig9_smc3", "controllers": {"smc3": {"law": "smc3"}},
                       "grid": {"sensing": ["truth", "surface"]}})
    assert "sensing" in columns_of(spec)
    # the truth through the compiled batch, the estimate batched apart
    rows = run_chunk(spec, spec.runs())
    assert [r["sensing"] for r in rows] == ["truth", "surface"]
    batched, = run_chunk(spec, spec.runs()[:1])  # the truth alone: the same compiled batch
    assert rows[0] == batched
    assert rows[1]["settled"] and abs(rows[1]["settling_time"] - rows[0]["settling_time"]) > 1.0
    with pytest.raises(AtlasSpecError, match="grid.sensing must list sensing modes"):
        parse_spec({"name": "s", "base": "fig9_smc3", "controllers": ["smc3"],
                    "grid": {"sensing": ["psychic"]}})


@pytest.mark.slow  # three 200 s runs through the one-run loop (about 15 s): make test-all
def test_an_atlas_cell_on_estimates_is_one_batch_and_agrees_with_its_runs_one_by_one():
    """The runs of a sensing cell share one filter (drill_controller.sensed_batch): their rows
    agree with the same runs through the one-run sampled loop, verdict for verdict."""
    from drill_controller.sampled import run_sampled_spec
    from drill_studies.atlas_runs import _sensing_chain, loop_spec_of, run_chunk, run_row
    from drill_studies.atlas_spec import parse_spec
    spec = parse_spec({"name": "s", "base": "fig9_smc3", "controllers": {"smc3": {"law": "smc3"}},
                       "grid": {"sensing": ["mud_pulse"]},
                       "uncertainty": {"samples": 3, "seed": 1,
                                       "relative": {"static_friction_coefficient": 0.1}}})
    runs = spec.runs()
    rows = run_chunk(spec, runs)
    for run, row in zip(runs, rows):
        ls, target, switch_on = loop_spec_of(spec, run)
        one = run_sampled_spec(ls, spec.base.duration, 0.01, spec.base.step, 1,
                               sensing=_sensing_chain(spec, run, 0.01))
        want = run_row(spec, run, one, target, switch_on)
        assert row["settled"] == want["settled"] and row["diverged"] == want["diverged"]
        assert row["settling_time"] == pytest.approx(want["settling_time"], abs=0.5)
        assert row["bit_speed_mean_last_window"] == pytest.approx(
            want["bit_speed_mean_last_window"], abs=1e-3)


def test_the_atlas_takes_the_link_and_sensor_settings_as_grid_axes():
    from drill_studies.atlas import columns_of
    from drill_studies.atlas_runs import _sensing_chain
    from drill_studies.atlas_spec import AtlasSpecError, parse_spec
    spec = parse_spec({"name": "s", "base": "fig9_smc3", "controllers": {"smc3": {"law": "smc3"}},
                       "grid": {"sensing": ["surface", "mud_pulse"],
                                "telemetry.bit_rate": [3.0, 12.0], "telemetry.depth": [6000.0],
                                "sensors.speed_noise": [0.01]}})
    assert {"sensing", "telemetry.bit_rate", "sensors.speed_noise"} <= set(columns_of(spec))
    chains = {(r["sensing"], r["telemetry.bit_rate"]): _sensing_chain(spec, r, 0.01).sensing
              for r in spec.runs()}
    mud = chains["mud_pulse", 12.0]
    assert (mud.telemetry.bit_rate == 12.0 and mud.telemetry.depth == 6000.0
            and mud.sensors.speed_noise == 0.01)
    assert chains["surface", 12.0].telemetry is None and chains["surface",
                                                                3.0].sensors.speed_noise == 0.01
    with pytest.raises(AtlasSpecError, match="grid.telemetry.bit_rate"):
        parse_spec({"name": "s", "base": "fig9_smc3", "controllers": ["smc3"],
                    "grid": {"sensing": ["mud_pulse"], "telemetry.bit_rate": [0.0]}})
    with pytest.raises(AtlasSpecError, match="unknown setting"):
        parse_spec({"name": "s", "base": "fig9_smc3", "controllers": ["smc3"],
                    "grid": {"sensing": ["mud_pulse"], "telemetry.baud": [3.0]}})
