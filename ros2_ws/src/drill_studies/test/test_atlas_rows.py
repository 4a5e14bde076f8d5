"""The atlas's rows from a compiled batch's arrays equal the rows made run by run from full
records, to the last bit of what the CSV holds."""
import numpy as np

from drill_studies.atlas import chunks_of, columns_of
from drill_studies.atlas_runs import (_batch_rows, _simulate, rows_and_records, run_chunk, run_row,
                                      simulate_runs)
from drill_studies.atlas_spec import parse_spec
from drill_studies.atlas_table import _fmt

SPEC = {"name": "rows", "base": "fig9_smc3",
        "controllers": ["smc3", "smc1", "stiff_pi", "z_torque", "constant"],
        "grid": {"weight_on_bit": [30000.0, 80000.0]},
        "uncertainty": {"samples": 3, "seed": 11, "bounds_scale": 3.0}}


def _written(rows, columns):
    return [[_fmt(r.get(c)) for c in columns] for r in rows]


def test_rows_from_the_batch_are_the_rows_from_the_records():
    spec = parse_spec(SPEC)
    columns = columns_of(spec)
    chunks = chunks_of(spec, spec.runs(), 10)
    fast = [r for c in chunks for r in run_chunk(spec, c)]
    slow = [row for c in chunks for row, _ in rows_and_records(spec, c)]
    assert _written(fast, columns) == _written(slow, columns)
    # the set is not trivial: settled and unsettled runs, a law without a target speed
    settled = {r["settled"] for r in fast}
    assert settled == {True, False}
    assert any(r["settling_time"] is None for r in fast)
    assert any(r["controller"] == "constant" for r in fast)


def test_a_diverged_run_of_a_batch_gets_its_row_from_its_record():
    spec = parse_spec({**SPEC, "controllers": ["smc3"]})
    runs = chunks_of(spec, spec.runs(), 6)[0]
    _, built, (batch, held) = _simulate(spec, runs, records=False)
    # as the loop leaves a diverged run: status 1, the rows after its stop NaN, phase -1
    after = batch.time > 100.0
    batch.status[1] = 1
    batch.stop_time[1] = 100.0
    batch.speeds[1, after] = np.nan
    batch.applied_torque[1, after] = np.nan
    batch.phase[1, after] = -1
    rows = _batch_rows(spec, runs, built, batch, held)
    assert rows[1]["diverged"] is True and rows[1]["settled"] is False
    assert rows[1]["settling_time"] is None
    assert all(rows[i]["diverged"] is False for i in (0, 2, 3, 4, 5))
    # the row of the full record cut the same way
    cut = simulate_runs(spec, runs[1:2])[0]
    keep = ~(cut.time > 100.0)
    for name in ("time", "velocities", "applied_torque", "phase"):
        setattr(cut, name, getattr(cut, name)[keep])
    cut.status = "diverged"
    full = run_row(spec, runs[1], cut, *built[1][1:])
    assert _written([rows[1]], columns_of(spec)) == _written([full], columns_of(spec))
