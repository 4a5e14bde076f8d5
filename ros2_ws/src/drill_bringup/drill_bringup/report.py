"""Reports from bags: ``ros2 run drill_bringup report bags/<name> [bags/<other> ...]``.

For each bag: the metrics of the offline table (same module, same
definitions) as JSON and text, and a PNG in the paper's layout (table and bit
speed; torque; s) marking controller switches and WOB steps. With several
bags, also one comparison figure and one table.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from drill_controller.metrics import compute_metrics

from .bag import BagError, read_messages, read_run_metadata
from .figures import RunTrace, plot_comparison, plot_run


def load_run(bag: str | Path) -> tuple[RunTrace, np.ndarray, dict[str, Any]]:
    """Trace, friction phases and run metadata of a recorded run.

    Row k is state k and the command that answered it (as the offline result).
    """
    states, cmds = [], {}
    for topic, msg, _t in read_messages(bag, ["/drill/state", "/drill/torque_cmd"]):
        if topic == "/drill/state":
            states.append(msg)
        else:
            cmds.setdefault((msg.state_sequence, msg.controller), msg)
    if not states:
        raise BagError(f"no /drill/state messages in {bag}")
    # a lockstep plant may send an unanswered state again (identical): one row per state
    states = sorted({m.sequence: m for m in reversed(states)}.values(), key=lambda m: m.sequence)
    n = len(states)
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states])
    wt = np.array([m.table_speed for m in states])
    wb = np.array([m.bit_speed for m in states])
    phase = np.array([m.friction_phase for m in states])
    active = [m.active_controller for m in states]
    torque = np.full(n, np.nan)
    s = np.full(n, np.nan)
    for i, m in enumerate(states):
        c = cmds.get((m.sequence, m.active_controller))
        if c is not None:
            torque[i], s[i] = c.torque, c.sliding_surface
        else:  # no answer recorded: what the plant applied next
            torque[i] = states[i + 1].applied_torque if i + 1 < n else m.applied_torque
    switches = [(t[i], active[i]) for i in range(1, n) if active[i] != active[i - 1]]
    wob = np.array([m.weight_on_bit for m in states])
    steps = [(t[i], wob[i]) for i in range(1, n) if wob[i] != wob[i - 1]]
    meta = read_run_metadata(bag)
    label = json.loads(meta["scenario"])["name"] if "scenario" in meta else Path(bag).name
    has_s = bool(np.any(np.isfinite(s) & (s != 0)))
    trace = RunTrace(label, t, wt, wb, torque, s if has_s else None, switches, steps)
    return trace, phase, meta


def run_metrics(trace: RunTrace, phase: np.ndarray, meta: dict, target_speed: float | None = None) -> dict:
    switch_on = trace.switches[-1][0] if trace.switches else 0.0
    period = float(np.median(np.diff(trace.time))) if len(trace.time) > 1 else None
    if target_speed is None and "scenario" in meta:
        sc = json.loads(meta["scenario"])
        name = trace.switches[-1][1] if trace.switches else sc["timeline"][0]["activate"]
        params = sc["controllers"].get(name, {}).get("params") or {}
        from drill_controller.registry import make_law
        target_speed = getattr(make_law(sc["controllers"][name]["law"], params), "target_speed", np.nan)
    return compute_metrics(trace.time, trace.table_speed, trace.bit_speed, trace.torque, phase,
                           float(target_speed if target_speed is not None else np.nan), switch_on,
                           trace.sliding_surface, period)


def _text(name: str, m: dict) -> str:
    return "\n".join([f"== {name}"] + [f"  {k}: {v:.6g}" if isinstance(v, float) else f"  {k}: {v}"
                                       for k, v in m.items()])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bags", nargs="+", help="bag folders")
    ap.add_argument("--out", default=None, help="output folder (default: <bag>/report)")
    ap.add_argument("--target-speed", type=float, default=None,
                    help="Omega_d [rad/s] (default: from the scenario stored in the bag)")
    args = ap.parse_args(argv)
    rows, traces = {}, []
    for bag in args.bags:
        try:
            trace, phase, meta = load_run(bag)
        except BagError as exc:
            print(f"report: {exc}", file=sys.stderr)
            return 1
        m = run_metrics(trace, phase, meta, args.target_speed)
        out = Path(args.out) if args.out else Path(bag) / "report"
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{trace.label}_metrics.json").write_text(json.dumps(m, indent=1))
        png = plot_run(trace, out / f"{trace.label}.png")
        print(_text(trace.label, m))
        print(f"  figure: {png}")
        rows[trace.label], traces = m, traces + [trace]
    if len(traces) > 1:
        out = Path(args.out) if args.out else Path(args.bags[0]).parent / "comparison"
        out.mkdir(parents=True, exist_ok=True)
        png = plot_comparison(traces, out / "comparison.png", " vs ".join(t.label for t in traces))
        keys = ["settling_time", "stick_events_after_switch_on", "ssi_last_window",
                "bit_speed_mean_last_window", "torque_peak_to_peak"]
        table = ["| run | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
        table += [f"| {name} | " + " | ".join(str(r[k] if not isinstance(r[k], float) else f"{r[k]:.4g}")
                                             for k in keys) + " |" for name, r in rows.items()]
        (out / "comparison.md").write_text("\n".join(table) + "\n")
        print("\n".join(table))
        print(f"comparison figure: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
