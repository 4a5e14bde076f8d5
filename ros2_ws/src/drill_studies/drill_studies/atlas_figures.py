"""Figures of an atlas: success-rate maps, settling-time distributions, example failures."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from drill_plant.plotting import TORQUE_STYLE, plt, save

from .atlas_runs import simulate_runs
from .atlas_table import read_rows
from .atlas_spec import AtlasSpec


def _axes(spec: AtlasSpec) -> list[str]:
    """The grid axes with more than one value (the first two make the maps)."""
    return [k for k in spec.grid_keys if len(spec.grid[k]) > 1]


def _value(row: dict, key: str):
    v = row[key]
    try:
        return float(v)
    except ValueError:
        return v


def success_maps(spec: AtlasSpec, rows: list[dict], out: Path) -> list[Path]:
    """Per controller, the settled rate over the first two varying grid axes (others pooled)."""
    axes = _axes(spec)
    if not axes:
        return []
    xk = axes[0]
    yk = axes[1] if len(axes) > 1 else None
    xs = spec.grid[xk]
    ys = spec.grid[yk] if yk else [None]
    names = list(spec.controllers)
    ncols = min(4, len(names))
    nrows = math.ceil(len(names) / ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(3.4 * ncols, 3.0 * nrows), squeeze=False)
    for ax in axs.ravel()[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(axs.ravel(), names):
        rate = np.full((len(ys), len(xs)), np.nan)
        counts = np.zeros((len(ys), len(xs)), dtype=int)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                sel = [r for r in rows if r["controller"] == name and _value(r, xk) == x
                       and (yk is None or _value(r, yk) == y)]
                if sel:
                    rate[i, j] = np.mean([r["settled"] == "true" for r in sel])
                    counts[i, j] = len(sel)
        ax.imshow(100 * rate, origin="lower", cmap="RdYlGn", vmin=0, vmax=100, aspect="auto")
        for i in range(len(ys)):
            for j in range(len(xs)):
                if counts[i, j]:
                    ax.text(j, i, f"{100 * rate[i, j]:.0f}", ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(xs)), [str(x) for x in xs], fontsize=7, rotation=45)
        ax.set_yticks(range(len(ys)), [str(y) for y in ys] if yk else [""], fontsize=7)
        ax.set_xlabel(xk)
        if yk:
            ax.set_ylabel(yk)
        ax.set_title(name, fontsize=9)
    fig.suptitle(f"{spec.name}: runs settled [%] (red 0 - green 100; pooled over the other axes "
                 "and samples)", fontsize=9)
    return [save(fig, out / f"{spec.name}_success.png")]


def settling_distributions(spec: AtlasSpec, rows: list[dict], out: Path) -> list[Path]:
    """Settling-time histograms per controller (settled runs only); the figure's paths."""
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for name in spec.controllers:
        t = [float(r["settling_time"]) for r in rows if r["controller"] == name
             and r["settled"] == "true" and r["settling_time"] != ""]
        if t:
            ax.hist(t, bins=30, histtype="step", label=f"{name} ({len(t)} settled)")
    ax.set_xlabel("settling time after switch-on [s]")
    ax.set_ylabel("runs")
    ax.legend(fontsize=7)
    ax.set_title(f"{spec.name}: settling times of the runs that settled", fontsize=9)
    return [save(fig, out / f"{spec.name}_settling.png")]


def example_failures(spec: AtlasSpec, rows: list[dict], out: Path,
                     per_controller: int = 1) -> list[Path]:
    """Time series of the first failing runs of each controller (simulated again, full record)."""
    runs = {r["run_id"]: r for r in spec.runs()}
    picks = []
    for name in spec.controllers:
        fails = [r for r in rows if r["controller"] == name and r["settled"] != "true"]
        picks += [runs[int(r["run_id"])] for r in fails[:per_controller]]
    if not picks:
        return []
    results = []
    # a batch needs one string size: simulate each pick on its own
    for run in picks:
        results += simulate_runs(spec, [run])
    fig, axs = plt.subplots(len(picks), 2, figsize=(9, 2.2 * len(picks)), squeeze=False)
    for (a0, a1), run, res in zip(axs, picks, results):
        cell = {k: run[k] for k in spec.grid_keys}
        a0.plot(res.time, res.table_speed, label="table", lw=0.8)
        a0.plot(res.time, res.bit_speed, label="bit", lw=0.8)
        a0.set_ylabel("speed [rad/s]")
        a0.set_title(
            f"{run['controller']} {json.dumps(cell)} sample {run['sample']}: {res.status}",
            fontsize=7)
        a0.legend(fontsize=6)
        a1.plot(res.time, res.applied_torque / 1e3, **TORQUE_STYLE)
        a1.set_ylabel("applied torque [kN m]")
    for ax in axs[-1]:
        ax.set_xlabel("time [s]")
    return [save(fig, out / f"{spec.name}_failures.png")]


def make_figures(spec: AtlasSpec, out: Path) -> list[Path]:
    """Every figure of an atlas folder (success maps, settling times, example failures)."""
    rows = read_rows(out / "atlas.csv")
    return success_maps(spec, rows, out) + settling_distributions(spec, rows, out) + \
        example_failures(spec, rows, out)

