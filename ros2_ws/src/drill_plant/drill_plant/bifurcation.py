"""Fig. 4: bifurcation diagrams of the bit speed against a constant table torque.

Usage::

    ros2 run drill_plant bifurcation [--preset liu_n4] [--wob 20e3 30e3 40e3 50e3]
        [--duration 300] [--discard 200] [--resolution 25] [--out
        docs/figures/fig4_bifurcation.png]

For every WOB, a batch of constant-torque runs from rest (vectorised), the
local extrema of the bit speed over the kept window plotted against u, and
the regime of each run (drill_plant.regimes) written as CSV and JSON bands.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .parameters import ParameterError, load_parameters
from .plotting import plt, save
from .progress import Progress
from .regimes import classify_regimes
from .simulate import simulate_batch
from .tool_main import interruptible, tool_description


def torque_grid(tau_s: float, resolution: float, low: float = 0.4,
                high: float = 2.6) -> np.ndarray:
    """Torques from low*tau_s to high*tau_s every ``resolution`` N m."""
    return np.arange(low * tau_s, high * tau_s + resolution / 2, resolution)


def sweep_one(preset: str, wob: float, torques: np.ndarray, duration: float, discard: float,
              step: float, show_progress: bool, steady_tolerance: float = 0.01) -> dict:
    """The regime and the bit-speed extrema [rad/s] of each constant table torque of ``torques``
    [N m] at one WOB [N], after ``discard`` [s]."""
    params = load_parameters(preset, weight_on_bit=wob)
    prog = Progress(f"WOB {wob / 1e3:g} kN") if show_progress else None
    res = simulate_batch(params, torques, duration, record_period=0.05, record_from=discard,
                         step=step, progress=prog)
    w = res.bit_speed
    interior = (w[1:-1] > w[:-2]) & (w[1:-1] >= w[2:]) | (w[1:-1] < w[:-2]) & (w[1:-1] <= w[2:])
    extrema = [np.unique(np.round(np.concatenate([w[1:-1, j][interior[:, j]], [
        w[:, j].min(), w[:, j].max()]]), 4)) for j in range(len(torques))]
    return {"wob": wob, "torques": torques.tolist(),
            "regimes": classify_regimes(w, res.phase, steady_tolerance).tolist(),
            "extrema": [e.tolist() for e in extrema]}


def bands(torques: list[float], regimes: list[str]) -> list[dict]:
    """Contiguous torque ranges of one regime."""
    out = []
    for u, r in zip(torques, regimes):
        if out and out[-1]["regime"] == r:
            out[-1]["u_max"] = u
        else:
            out.append({"regime": r, "u_min": u, "u_max": u})
    return out


@interruptible("bifurcation")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_plant bifurcation``: the open-loop bifurcation sweep (module docstring)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--preset", default="liu_n4")
    ap.add_argument("--wob", type=float, nargs="+", default=[20e3, 30e3, 40e3, 50e3], help="[N]")
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--discard", type=float, default=200.0)
    ap.add_argument("--resolution", type=float, default=25.0, help="torque step [N m]")
    ap.add_argument("--step", type=float, default=0.02, help="integration step [s]")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--steady-tolerance", type=float, default=0.01,
                    help="max - min of the bit speed below which a run counts as steady [rad/s]")
    ap.add_argument("--out", default="out/fig4_bifurcation.png")
    args = ap.parse_args(argv)
    try:
        params = load_parameters(args.preset)
    except ParameterError as exc:
        print(f"bifurcation: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    jobs = [(args.preset, w, torque_grid(params.static_friction_torque(w), args.resolution),
             args.duration, args.discard, args.step, i == 0, args.steady_tolerance)
            for i, w in enumerate(args.wob)]
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        results = list(pool.map(sweep_one, *zip(*jobs)))
    wall = time.perf_counter() - t0
    fig, axes = plt.subplots(2, 2, figsize=(9, 6.5))
    colors = {"stuck": "black", "stick_slip": "red", "steady": "blue", "other": "orange"}
    for ax, r, letter in zip(axes.ravel(), results, "abcd"):
        for u, ext, reg in zip(r["torques"], r["extrema"], r["regimes"]):
            ax.plot(np.full(len(ext), u), ext, ".", ms=1.5, color=colors[reg])
        ax.set_title(f"({letter}) WOB = {r['wob'] / 1e3:g} kN", fontsize=9)
        ax.set_xlabel("constant torque u [N m]")
        ax.set_ylabel("bit speed extrema [rad/s]")
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{args.preset}: bit-speed extrema over {args.discard:g}-{args.duration:g} s "
                 "(black stuck, red stick-slip, blue steady, orange other)", fontsize=9)
    png = save(fig, args.out)
    summary = {"preset": args.preset, "resolution": args.resolution, "wall_time_s": wall,
               "bands": {str(r["wob"]): bands(r["torques"], r["regimes"]) for r in results}}
    Path(png).with_suffix(".json").write_text(json.dumps(summary, indent=1))
    with open(Path(png).with_suffix(".csv"), "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["weight_on_bit_N", "regime", "u_min_Nm", "u_max_Nm"])
        for wob, bl in summary["bands"].items():
            for b in bl:
                wr.writerow([wob, b["regime"], b["u_min"], b["u_max"]])
    print(json.dumps({"figure": str(png), "wall_time_s": round(wall, 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
