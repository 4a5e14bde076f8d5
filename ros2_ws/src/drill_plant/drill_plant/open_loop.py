"""Fig. 2 analogue: open-loop stick-slip under a constant table torque.

Usage::

    ros2 run drill_plant open_loop [--preset liu] [--torque 3300] [--duration 100] [--out
    out/fig2.png]
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .parameters import ParameterError, load_parameters
from .plotting import plt, save, speeds_axes
from .regimes import classify_regime
from .simulate import simulate
from .tool_main import interruptible, tool_description


@interruptible("open_loop")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_plant open_loop``: a constant-torque run, plotted (module docstring)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--preset", default="liu", help="preset name or YAML file")
    ap.add_argument("--torque", type=float, default=3300.0, help="constant table torque [N m]")
    ap.add_argument("--wob", type=float, default=None, help="weight on bit [N] (default: preset)")
    ap.add_argument("--duration", type=float, default=100.0, help="simulated time [s]")
    ap.add_argument("--out", default="out/fig2_open_loop.png", help="PNG to write")
    args = ap.parse_args(argv)
    try:
        overrides = {} if args.wob is None else {"weight_on_bit": args.wob}
        params = load_parameters(args.preset, **overrides)
    except ParameterError as exc:
        print(f"open_loop: {exc}", file=sys.stderr)
        return 2
    res = simulate(params, args.torque, args.duration)
    tail = res.time >= args.duration / 2
    regime = classify_regime(res.bit_speed[tail], res.phase[tail])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    speeds_axes(ax, res.time, res.table_speed, res.bit_speed,
                f"{args.preset}: u = {args.torque:g} N m, WOB = {params.weight_on_bit / 1e3:g} kN "
                f"({regime})")
    path = save(fig, args.out)
    summary = {"figure": str(path), "regime": regime, "torque": args.torque,
               "weight_on_bit": params.weight_on_bit,
               "bit_speed_max": float(np.max(res.bit_speed[tail])),
               "stuck_fraction": float(np.mean(res.phase[tail] == 0))}
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
