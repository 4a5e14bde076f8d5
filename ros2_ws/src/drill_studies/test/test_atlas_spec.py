"""Atlas specs: validation names the key; expansion is fixed by the spec alone."""
import json

import pytest

from drill_studies.atlas import chunks_of
from drill_studies.atlas_table import wilson
from drill_studies.atlas_spec import AtlasSpecError, parse_spec

GOOD = {"name": "t", "base": "fig9_smc3", "controllers": ["smc1", "smc3"],
        "grid": {"preset": ["liu", "liu_n4"], "target_speed": [2.0, 4.0]},
        "uncertainty": {"samples": 3, "seed": 7, "bounds_scale": 2.0,
                        "relative": {"static_friction_coefficient": 0.1}}}


def test_expansion_crosses_controllers_cells_and_samples():
    spec = parse_spec(GOOD)
    runs = spec.runs()
    assert len(runs) == 2 * 4 * 3 and [r["run_id"] for r in runs] == list(range(24))
    assert (spec.sampled_parameters() == ["pipe_damping", "pipe_stiffness",
                                          "static_friction_coefficient", "table_inertia",
                                          "table_viscous_damping"])
    # the true plants depend on (seed, cell, sample), not on the controller
    smc1 = [r for r in runs if r["controller"] == "smc1"]
    smc3 = [r for r in runs if r["controller"] == "smc3"]
    for a, b in zip(smc1, smc3):
        assert {k: v for k, v in a.items() if k not in ("run_id", "controller")} == \
               {k: v for k, v in b.items() if k not in ("run_id", "controller")}
    # within 2x the Table-2 bounds around the estimates (J_t-hat 800, M_jt 150)
    assert all(500.0 <= r["table_inertia"] <= 1100.0 for r in runs)
    assert len({r["table_inertia"] for r in smc1}) == len(smc1)


def test_chunks_hold_one_string_size_and_do_not_depend_on_workers():
    spec = parse_spec(GOOD)
    chunks = chunks_of(spec, spec.runs(), 5)
    for c in chunks:
        assert len({r["preset"] for r in c}) == 1 and len(c) <= 5
    assert sorted(r["run_id"] for c in chunks for r in c) == list(range(24))


def test_a_law_runs_at_its_design_period_in_chunks_of_its_own():
    """Z-Torque's 1 ms filters need its 1 ms loop: the atlas runs it there (the others at the base
    scenario's 10 ms) unless the spec says otherwise, and a chunk holds one period."""
    spec = parse_spec({**GOOD, "controllers": {"smc3": {"law": "smc3"}, "z_torque": {
        "law": "z_torque"}, "z_slow": {"law": "z_torque", "control_period": 0.01}}})
    periods = {r["controller"]: r["control_period"] for r in spec.runs()}
    assert periods == {"smc3": 0.01, "z_torque": 0.001, "z_slow": 0.01}
    for c in chunks_of(spec, spec.runs(), 7):
        assert len({r["control_period"] for r in c}) == 1
    with pytest.raises(AtlasSpecError, match="control_period"):
        parse_spec({**GOOD, "controllers": {"z": {"law": "z_torque", "control_period": -1.0}}})


@pytest.mark.parametrize("change, match", [
    ({"controllers": ["smc9"]}, "controllers: unknown controller 'smc9'"),
    ({"controllers": []}, "controllers must be"),
    ({"grid": {"preset": ["moon"]}}, "grid.preset must list presets"),
    ({"grid": {"weight_on_bit": [-1.0]}}, "grid.weight_on_bit values must be finite numbers >= 0"),
    ({"grid": {"flux": [1.0]}}, "grid.flux: unknown key"),
    ({"grid": {"target_speed": "fast"}}, "grid.target_speed must be a non-empty list"),
    ({"grid": {"surface_gain": [-0.3]}}, "surface_gain must be a finite number > 0"),
    ({"uncertainty": {"samples": -2}}, r"uncertainty.samples must be an integer in \[0, 10000\]"),
    ({"uncertainty": {"samples": 10**9}},
     r"uncertainty.samples must be an integer in \[0, 10000\], got 1000000000"),
    ({"grid": {"weight_on_bit": [1e300]}},
     "grid.weight_on_bit: weight on bit 1e\\+300 N above the limit 500000 N"),
    ({"grid": {"target_speed": [-1e300]}},
     r"grid.target_speed: values must be within \+-50 rad/s"),
    ({"grid": {"weight_on_bit": [float(w) for w in range(0, 400000, 40)],
               "target_speed": [0.01 * k for k in range(1000)]}},
     "6e\\+07 runs .* an atlas has at most 1000000"),
    ({"uncertainty": {"relative": {"warp": 0.1}}},
     "uncertainty.relative.warp: not a plant parameter"),
    ({"base": "nope"}, "base: unknown scenario 'nope'"),
    ({"colour": "red"}, "unknown key"),
])
def test_a_bad_spec_names_the_key(change, match):
    with pytest.raises(AtlasSpecError, match=match):
        parse_spec({**GOOD, **change})


@pytest.mark.parametrize("k, n, lo, hi",
                         [(0, 10, 0.0, 0.2775), (10, 10, 0.7225, 1.0), (50, 100, 0.4038, 0.5962)])
def test_wilson_interval(k, n, lo, hi):
    a, b = wilson(k, n)
    assert a == pytest.approx(lo, abs=1e-4) and b == pytest.approx(hi, abs=1e-4)


@pytest.mark.parametrize("error", [-0.3, 0.0, 0.25])
def test_an_estimate_error_axis_derives_every_law_from_the_cell_string(error):
    from drill_controller.model_inputs import model_inputs
    from drill_plant.parameters import load_parameters
    spec = parse_spec({"name": "e", "base": "field_well_a", "controllers": ["smc3", "soft_torque"],
                       "grid": {"preset": ["well_a"], "estimate_error": [error]}})
    cell = spec.cells()[0]
    truth = model_inputs("smc3", load_parameters("well_a"))["estimates"]
    law, params = spec.law_spec("smc3", cell)
    assert params["estimates"]["table_inertia"] == pytest.approx(
        truth["table_inertia"] * (1 + error))
    assert params["estimates"]["bound_pipe_stiffness"] == pytest.approx(
        0.2 * truth["pipe_stiffness"] * (1 + error))
    _law, soft = spec.law_spec("soft_torque", cell)
    assert soft["tuning_frequency"] == pytest.approx(
        model_inputs("soft_torque", load_parameters("well_a"))["tuning_frequency"] * (1 + error))


def test_an_estimate_error_of_minus_one_is_refused():
    with pytest.raises(AtlasSpecError, match="estimate_error"):
        parse_spec({"name": "e", "base": "fig9_smc3", "controllers": ["smc3"],
                    "grid": {"estimate_error": [-1.0]}})


@pytest.mark.parametrize("change", [{}, {"uncertainty": None}, {"controllers": {
    "smc3": {"law": "smc3"}, "z_torque": {"law": "z_torque", "control_period": 0.001}}}])
@pytest.mark.parametrize("size", [1, 4, 5, 7, 100])
def test_chunk_ranges_are_the_chunks_of_the_runs_without_making_them(change, size):
    from drill_studies.atlas import chunk_ranges, run_ids
    src = {k: v for k, v in {**GOOD, **change}.items() if v is not None}
    spec = parse_spec(src)
    chunks = chunks_of(spec, spec.runs(), size)
    ranges = chunk_ranges(spec, size)
    assert [[r["run_id"] for r in c] for c in chunks] == [run_ids(c) for c in ranges]
    assert [spec.runs_in(c) for c in ranges] == chunks
    assert spec.n_runs == len(spec.runs())


def test_the_success_counter_counts_each_row_in_its_cell():
    from drill_studies.atlas_table import _fmt, summary
    spec = parse_spec(GOOD)
    rows = [{"controller": r["controller"], **{k: _fmt(r[k]) for k in spec.grid_keys},
             "settled": "true" if r["run_id"] % 3 else "false",
             "diverged": "true" if r["run_id"] % 7 == 0 else "false"} for r in spec.runs()]
    got = summary(spec, iter(rows))
    for name in spec.controllers:
        mine = [r for r in rows if r["controller"] == name]
        assert got[name]["runs"] == len(mine) == 12
        assert got[name]["settled"] == sum(r["settled"] == "true" for r in mine)
        assert got[name]["diverged"] == sum(r["diverged"] == "true" for r in mine)
        for cell in spec.cells():
            sel = [r for r in mine if all(r[k] == _fmt(v) for k, v in cell.items())]
            c = got[name]["cells"][json.dumps(cell, sort_keys=True)]
            settled = sum(r["settled"] == "true" for r in sel)
            assert (c["runs"], c["settled"]) == (len(sel), settled)
            assert len(sel) == 3


def test_the_default_chunk_is_100_runs_or_fewer_to_make_8_chunks():
    from drill_studies.atlas import DEFAULT_CHUNK, MIN_CHUNKS, default_chunk_size

    def spec_of(samples):
        return parse_spec({"name": "c", "base": "fig9_smc3", "controllers": ["smc3"],
                           "uncertainty": {"samples": samples, "seed": 1}})
    assert (DEFAULT_CHUNK, MIN_CHUNKS) == (100, 8)
    assert default_chunk_size(spec_of(10_000)) == 100
    assert default_chunk_size(spec_of(800)) == 100
    assert default_chunk_size(spec_of(75)) == 10
    assert default_chunk_size(spec_of(5)) == 1
