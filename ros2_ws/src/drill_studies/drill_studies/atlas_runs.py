"""The atlas's tasks: the runs of one chunk through one compiled batch, and their CSV rows.

A chunk's runs share a string size and a control period (:func:`drill_studies.atlas.chunks_of`),
so they run as one batch of the closed loop (:mod:`drill_plant.closed_loop`) that keeps only what
the metrics read (:class:`drill_plant.run_result.SpeedRecord`); the rows are made from its arrays
at once (:func:`drill_controller.metrics.batch_window_metrics`), equal to the bit to
:func:`run_row` of each run's full record. Runs on estimates (a ``sensing`` cell) and plugin laws
without a compiled kernel go their own ways (:mod:`drill_controller.sensed_batch`,
:mod:`drill_controller.sampled`).
"""
from __future__ import annotations

import math
import threading
from typing import Any, Sequence

import numpy as np

from drill_controller.metrics import (batch_window_metrics, compute_metrics, settled,
                                      undershoot_ratio)
from drill_controller.registry import make_law
from drill_controller.sampled import needs_sampling, run_sampled_spec
from drill_plant.closed_loop import LoopSpec, run_batch
from drill_plant.run_result import RunResult, SpeedRecord

from .atlas_spec import AtlasSpec

#: the last window of the metrics [s]
WINDOW = 20.0


# -- one run ---------------------------------------------------------------------
def loop_spec_of(spec: AtlasSpec, run: dict[str, Any]) -> tuple[LoopSpec, float, float]:
    """(LoopSpec, target speed, switch-on time) of one atlas run."""
    base = spec.base
    cell = {k: run[k] for k in spec.grid_keys}
    drawn = {k: run[k] for k in spec.sampled_parameters()} if run["sample"] >= 0 else {}
    params = spec.plant_parameters(cell, drawn)
    acts = base.activations
    pre = [e for e in acts[:-1]]
    laws, activations = [], []
    for e in pre:
        laws.append(base.make_controller(e.activate))
        activations.append((e.time, len(laws) - 1))
    law, law_params = spec.law_spec(run["controller"], cell)
    tested = make_law(law, law_params, name=run["controller"])
    laws.append(tested)
    switch_on = acts[-1].time if len(acts) > 1 else 0.0
    activations.append((switch_on, len(laws) - 1))
    max_torque = cell.get("max_torque", math.inf)
    ls = LoopSpec(params, laws, activations, base.wob_steps, drive_limits=(
        -max_torque, max_torque), actuator_delay=cell.get("actuator_delay", 0.0))
    return ls, float(getattr(tested, "target_speed", math.nan)), switch_on


def run_row(spec: AtlasSpec, run: dict[str, Any], result: RunResult, target: float,
            switch_on: float) -> dict:
    """The CSV row of one run: its identity, grid cell, sample, drawn parameters and metrics."""
    return _row(run, result.time, result.table_speed, result.bit_speed, result.applied_torque,
                result.phase, result.status != "completed", target, switch_on)


def _row(run: dict[str, Any], time: np.ndarray, table_speed: np.ndarray, bit_speed: np.ndarray,
         applied_torque: np.ndarray, phase: np.ndarray, diverged: bool, target: float,
         switch_on: float) -> dict:
    """:func:`run_row` of a run's arrays (the rows it reached)."""
    m = compute_metrics(time, table_speed, bit_speed, applied_torque, phase, target, switch_on,
                        window=WINDOW)
    row = {k: v for k, v in run.items() if k != "cell"}
    row.update({"settled": not diverged and settled(time, table_speed, bit_speed, target,
                                                    WINDOW),
                "settling_time": m["settling_time"] if not diverged else None,
                "stick_events_after_switch_on": m["stick_events_after_switch_on"],
                "ssi_last_window": m["ssi_last_window"],
                "utr": undershoot_ratio(time, bit_speed, target, WINDOW),
                "bit_speed_mean_last_window": m["bit_speed_mean_last_window"],
                "torque_peak_to_peak": m["torque_peak_to_peak"],
                "torque_total_variation_per_s": m["torque_total_variation_per_s"],
                "diverged": diverged})
    return row


def _simulate(spec: AtlasSpec, runs: Sequence[dict[str, Any]], records: bool = True
              ) -> tuple[list[RunResult | None], list[tuple[LoopSpec, float, float]],
                         tuple[SpeedRecord, list[int]] | None]:
    """Runs of one string size through one batch: (results, (LoopSpec, target speed, switch-on)
    of each run, (lean batch, the runs it holds) or None).

    With ``records`` every run has its :class:`RunResult`; without, the compiled batch keeps only
    what the metrics read (:class:`SpeedRecord`) and its runs are left in it (``results`` None
    there) for :func:`_batch_rows`.
    """
    built = [loop_spec_of(spec, r) for r in runs]
    base = spec.base
    period = float(runs[0]["control_period"])  # a chunk holds one period (chunks_of)
    every = max(1, round(base.control_period / period))  # rows at the base period
    chains = [_sensing_chain(spec, r, period) for r in runs]
    results: list[RunResult | None] = [None] * len(runs)
    sensed = [i for i, c in enumerate(chains) if c is not None]
    if sensed:  # the laws on estimates: runs of one cell share their filter (run_sensed_batch)
        from drill_controller.sensed_batch import run_sensed_batch
        for i, res in zip(sensed, run_sensed_batch([built[i][0] for i in sensed], [
            chains[i] for i in sensed], base.duration, period, base.step, every)):
            results[i] = res
    truth = [i for i, c in enumerate(chains) if c is None]
    # a plugin law: sampled from Python, run by run
    if any(needs_sampling(built[i][0]) for i in truth):
        for i in truth:
            results[i] = run_sampled_spec(built[i][0], base.duration, period, base.step, every)
    elif truth:
        batch = run_batch([built[i][0] for i in truth], base.duration, period, base.step,
                          record_every=every, lean=not records,
                          workspace=None if records else _thread_workspace())
        if not records:
            return results, built, (batch, truth)
        for j, i in enumerate(truth):
            results[i] = batch.run(j)
    return results, built, None


#: each thread's record arrays of the lean batch, written again chunk after chunk (a Dask worker
#: may run tasks in several threads; a chunk's record is read before its thread's next chunk)
_WORKSPACES = threading.local()


def _thread_workspace() -> dict[str, Any]:
    if not hasattr(_WORKSPACES, "records"):
        _WORKSPACES.records = {}
    return _WORKSPACES.records


def _sensing_chain(spec: AtlasSpec, run: dict[str, Any], period: float):
    """The sensing chain of a run with a ``sensing`` cell (None for the truth): on the cell's
    nominal string, the one the controller may know, not the run's drawn true string."""
    mode = run.get("sensing", "truth")
    if mode == "truth":
        return None
    from drill_controller.sensing import Sensing, SensingChain
    parts: dict[str, dict[str, Any]] = {"telemetry": {}, "sensors": {}}
    for key in spec.grid_keys:
        part, _, setting = key.partition(".")
        if part in parts and setting:
            value = run[key]
            parts[part][setting] = int(value) if setting in ("bit_speed_bits", "overhead_bits",
                                                             "seed") else value
    if mode in ("truth", "surface"):
        parts["telemetry"] = {}  # no link to set
    sensing = Sensing.from_dict({"mode": mode, **parts})
    return SensingChain(sensing, spec.plant_parameters({k: run[k] for k in spec.grid_keys}),
                        period)


def simulate_runs(spec: AtlasSpec, runs: Sequence[dict[str, Any]]) -> list[RunResult]:
    """Full records of some runs (one batch): for example figures and tests."""
    return _simulate(spec, runs)[0]


def rows_and_records(spec: AtlasSpec,
                     runs: Sequence[dict[str, Any]]) -> list[tuple[dict[str, Any], RunResult]]:
    """(CSV row, full record) of runs of one string size and period (one batch): the
    scorecard's."""
    results, built, _ = _simulate(spec, runs)
    return [(run_row(spec, r, res, b[1], b[2]), res) for r, res, b in zip(runs, results, built)]


def _batch_rows(spec: AtlasSpec, runs: Sequence[dict[str, Any]],
                built: list[tuple[LoopSpec, float, float]], batch: SpeedRecord,
                held: list[int]) -> dict[int, dict[str, Any]]:
    """The rows of the runs ``held`` of a compiled batch (run ``held[j]`` is the batch's run j),
    from the batch's arrays: the completed runs with a target speed all at once
    (:func:`batch_window_metrics`, the values :func:`run_row` gives), the others run by run."""
    target = np.array([built[i][1] for i in held], dtype=float)
    switch_on = np.array([built[i][2] for i in held], dtype=float)
    with np.errstate(invalid="ignore"):  # a diverged run's NaN rows: its row is made below
        m = batch_window_metrics(batch.time, batch.table_speed, batch.bit_speed,
                                 batch.applied_torque, batch.phase, target, switch_on, WINDOW)
    out = {}
    for j, i in enumerate(held):
        if batch.status[j] != 0 or not math.isfinite(target[j]):
            s = batch.rows(j)
            out[i] = _row(runs[i], batch.time[s], batch.table_speed[j, s], batch.bit_speed[j, s],
                          batch.applied_torque[j, s], batch.phase[j, s], bool(batch.status[j]),
                          target[j], switch_on[j])
            continue
        row = {k: v for k, v in runs[i].items() if k != "cell"}
        settling = float(m["settling_time"][j])
        row.update({"settled": bool(m["settled"][j]),
                    "settling_time": None if math.isnan(settling) else settling,
                    "stick_events_after_switch_on": int(m["stick_events_after_switch_on"][j]),
                    **{k: float(m[k][j]) for k in ("ssi_last_window", "utr",
                                                   "bit_speed_mean_last_window",
                                                   "torque_peak_to_peak",
                                                   "torque_total_variation_per_s")},
                    "diverged": False})
        out[i] = row
    return out


def run_chunk(spec: AtlasSpec, runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A Dask task: the rows of a chunk of runs (all of one string size), through one batch.

    ``spec`` is the client's parsed spec, presets included: a worker reads no file of the client's.
    The compiled batch's rows come from its arrays (no per-run record is built).
    """
    results, built, held = _simulate(spec, runs, records=False)
    from_batch = _batch_rows(spec, runs, built, *held) if held else {}
    return [from_batch[i] if i in from_batch else run_row(spec, r, results[i], *built[i][1:])
            for i, r in enumerate(runs)]
