"""Figures in the paper's layout, shared by the offline reproduction and the bag reports."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from drill_plant.plotting import TORQUE_STYLE, plt, save, speeds_axes


@dataclass
class RunTrace:
    """What a figure needs from a run (offline result or bag), SI units."""

    label: str
    time: np.ndarray
    table_speed: np.ndarray
    bit_speed: np.ndarray
    torque: np.ndarray
    sliding_surface: np.ndarray | None = None
    switches: list[tuple[float, str]] = field(default_factory=list)  # (time, controller)
    wob_steps: list[tuple[float, float]] = field(default_factory=list)  # (time, N)


def trace_of(run, label: str) -> RunTrace:
    """The figure view of a :class:`drill_plant.run_result.RunResult` (commanded torque, s,
    switches, WOB steps)."""
    t, active, wob = run.time, list(run.active), run.weight_on_bit
    switches = [(float(t[i]), active[i]) for i in range(1, len(t)) if active[i] != active[i - 1]]
    steps = [(float(t[i]), float(wob[i])) for i in range(1, len(t)) if wob[i] != wob[i - 1]]
    s = run.diagnostics.get("sliding_surface")
    has_s = s is not None and bool(np.any(np.isfinite(s) & (s != 0)))
    return RunTrace(label, t, run.table_speed, run.bit_speed, run.commanded_torque, s if has_s
                    else None, switches, steps)


def _marks(ax, trace: RunTrace) -> None:
    for t, name in trace.switches:
        ax.axvline(t, color="grey", linestyle=":", linewidth=0.8)
        ax.annotate(name, (t, 1.0), xycoords=("data", "axes fraction"), fontsize=7,
                    rotation=90, va="top", ha="right", color="grey")
    for t, w in trace.wob_steps:
        ax.axvline(t, color="purple", linestyle="-.", linewidth=0.8)
        ax.annotate(f"WOB {w / 1e3:g} kN", (t, 0.02), xycoords=("data", "axes fraction"),
                    fontsize=7, rotation=90, va="bottom", ha="right", color="purple")


def plot_run(trace: RunTrace, path: str | Path, title: str = "",
             with_surface: bool = True) -> Path:
    """(a) table and bit speed, (b) torque - the paper's Figs. 6, 7, 9 - and (c) s if present and
    wanted."""
    panels = 3 if with_surface and trace.sliding_surface is not None else 2
    fig, axes = plt.subplots(panels, 1, figsize=(7, 2.3 * panels + 0.4), sharex=True)
    speeds_axes(axes[0], trace.time, trace.table_speed, trace.bit_speed, title or trace.label)
    axes[0].set_xlabel("")
    axes[1].plot(trace.time, trace.torque, **TORQUE_STYLE)
    axes[1].set_ylabel("torque [N m]")
    axes[1].grid(True, alpha=0.3)
    if panels == 3:
        axes[2].plot(trace.time, trace.sliding_surface, color="green", linewidth=1.0)
        axes[2].set_ylabel("sliding surface s")
        axes[2].grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        _marks(ax, trace)
    return save(fig, path)


def plot_comparison(traces: Sequence[RunTrace], path: str | Path, title: str = "",
                    quantity: str = "speeds") -> Path:
    """One panel per run, stacked (Figs. 10/11), or torque/s overlays (Fig. 8)."""
    if quantity == "speeds":
        fig, axes = plt.subplots(len(traces), 1, figsize=(7, 2.5 * len(traces) + 0.4), sharex=True)
        axes = np.atleast_1d(axes)
        for ax, tr in zip(axes, traces):
            speeds_axes(ax, tr.time, tr.table_speed, tr.bit_speed, tr.label)
            _marks(ax, tr)
    else:
        fig, axes = plt.subplots(2, 1, figsize=(7, 5.4), sharex=True)
        styles = ["b-", "g-.", "r--", "k:"]
        for tr, st in zip(traces, styles):
            axes[0].plot(tr.time, tr.torque, st, linewidth=0.9, label=tr.label)
            if tr.sliding_surface is not None:
                axes[1].plot(tr.time, tr.sliding_surface, st, linewidth=0.9, label=tr.label)
        axes[0].set_ylabel("torque [N m]")
        axes[1].set_ylabel("sliding surface s")
        axes[1].set_xlabel("time [s]")
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path)


@dataclass
class EstimateTrace:
    """The observer against the truth in one run (a bag with ``/drill/state_estimate``), SI
    units."""

    time: np.ndarray
    bit_speed: np.ndarray
    estimate: np.ndarray
    estimate_std: np.ndarray | None = None
    #: each telemetry frame: (sample time, arrival time, bit speed value) [s, s, rad/s]
    frames: list[tuple[float, float, float]] = field(default_factory=list)


def plot_estimate(trace: EstimateTrace, path: str | Path, title: str = "") -> Path:
    """Bit speed: the truth, the observer's estimate (with its 2-sigma band) and each telemetry
    frame as a bar from its sample to its arrival at the value it carried."""
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(trace.time, trace.bit_speed, color="black", lw=0.8,
            label="bit speed (truth, /drill/state)")
    ax.plot(trace.time, trace.estimate, color="tab:red", lw=0.8,
            label="estimate (/drill/state_estimate)")
    if trace.estimate_std is not None:
        ax.fill_between(trace.time, trace.estimate - 2 * trace.estimate_std,
                        trace.estimate + 2 * trace.estimate_std, color="tab:red", alpha=0.15, lw=0,
                        label="estimate +- 2 sigma")
    for i, (sample, arrival, value) in enumerate(trace.frames):
        ax.plot([sample, arrival], [value, value], color="tab:blue", lw=1.5,
                label="telemetry frame: sample to arrival" if i == 0 else None)
        ax.plot([arrival], [value], "o", color="tab:blue", ms=4)
    ax.set(xlabel="time [s]", ylabel="[rad/s]", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    return save(fig, path)
