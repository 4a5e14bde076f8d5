"""Reports from bags: ``ros2 run drill_tools report bags/<name> [bags/<other> ...]``.

Exit 0 when every run completed; 1 when a bag cannot be read or a run did not complete
(failed, stopped, or an incomplete record: the metrics and figure are still written, of what
was recorded, and the verdict is printed with its reason).

For each bag: the metrics of the offline table (same module, same
definitions) as JSON and text, and a PNG in the paper's layout (table and bit
speed; torque; s) marking controller switches and WOB steps; a run with an observer also
gets ``<label>_estimate.png`` (bit speed: truth, estimate, telemetry frames) and its estimate's
RMS error. With several bags, also one comparison figure and one table.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from drill_controller.metrics import run_metrics
from drill_plant.run_result import RunResult
from drill_plant.timebase import from_stamp

from .bag import BagError, read_messages, read_run_metadata, run_verdict
from .figures import EstimateTrace, RunTrace, plot_comparison, plot_estimate, plot_run, trace_of
from drill_plant.tool_main import interruptible, tool_description


def read_run(bag: str | Path) -> tuple[RunResult, dict[str, Any]]:
    """A recorded run as the one run-result type, and the bag's run metadata.

    Row k is state k (measured angles and speeds, as the plant published them), the
    command that answered it (``commanded_torque``, law diagnostics), the torque that
    acted from t_k on (``applied_torque``: what state k+1 reports) and the plant's
    faults. A lockstep plant may send an unanswered state again (identical): one row
    per state. ``status`` and ``message`` are the run's verdict
    (:func:`drill_tools.bag.run_verdict`): the plant's last recorded RunStatus and the recorder's
    integrity record.
    """
    states, cmds = [], {}
    for topic, msg, _t in read_messages(bag, ["/drill/state", "/drill/torque_cmd"]):
        if topic == "/drill/state":
            states.append(msg)
        else:
            cmds.setdefault((msg.state_sequence, msg.controller), msg)
    if not states:
        raise BagError(f"no /drill/state messages in {bag}")
    states = sorted({m.sequence: m for m in reversed(states)}.values(), key=lambda m: m.sequence)
    n = len(states)
    cols = {k: np.full(n, np.nan) for k in ("commanded", "applied", "s", "eq", "sw")}
    for i, m in enumerate(states):
        c = cmds.get((m.sequence, m.active_controller))
        nxt = states[i + 1] if i + 1 < n and states[i + 1].sequence == m.sequence + 1 else None
        cols["applied"][i] = nxt.applied_torque if nxt is not None else np.nan
        if c is not None:
            cols["commanded"][i], cols["s"][i] = c.torque, c.sliding_surface
            cols["eq"][i], cols["sw"][i] = c.equivalent_torque, c.switching_torque
        else:  # no answer recorded: what the plant applied next
            cols["commanded"][i] = cols["applied"][i] if nxt is not None else m.commanded_torque
    if np.isnan(cols["applied"][-1]):
        cols["applied"][-1] = cols["commanded"][-1]
    meta = read_run_metadata(bag)
    status, message = run_verdict(bag, [m.sequence for m in states])
    angles = np.array([list(m.angles) for m in states]) if len(states[0].angles) else None
    velocities = np.array([list(m.velocities)
                           for m in states]) if len(states[0].velocities) else None
    if angles is None or velocities is None:  # a bag of an older recorder: speeds only
        velocities = np.column_stack([[m.table_speed for m in states],
                                      [m.bit_speed for m in states]])
        angles = np.full_like(velocities, np.nan)
    time = np.array([from_stamp(m.header.stamp) for m in states])
    run = RunResult(
        time=time, angles=angles, velocities=velocities,
        commanded_torque=cols["commanded"], applied_torque=cols["applied"],
        bit_torque=np.array([m.bit_torque for m in states]),
        phase=np.array([m.friction_phase for m in states]),
        weight_on_bit=np.array([m.weight_on_bit for m in states]),
        active=np.array([m.active_controller for m in states], dtype=object),
        diagnostics={"sliding_surface": cols["s"], "equivalent": cols["eq"],
                     "switching": cols["sw"]},
        flags=np.array([m.faults for m in states]), status=status, message=message,
        control_period=float(np.median(np.diff(time))) if n > 1 else float("nan"))
    return run, meta


def read_estimate(bag: str | Path) -> EstimateTrace | None:
    """The observer's estimates of a recorded run against its true states, with the telemetry
    frames (None when the run had no observer: no ``/drill/state_estimate`` in the bag)."""
    topics = ["/drill/state", "/drill/state_estimate", "/drill/state_estimate/uncertainty",
              "/drill/telemetry"]
    got: dict[str, dict] = {t: {} for t in topics}
    frames = []
    for topic, msg, _t in read_messages(bag, topics):
        if topic == "/drill/telemetry":
            frames.append((from_stamp(msg.sample_stamp), from_stamp(msg.header.stamp),
                           dict(zip(msg.names, msg.values)).get("bit_speed", np.nan)))
        else:
            got[topic].setdefault(msg.sequence, msg)
    both = sorted(set(got["/drill/state"]) & set(got["/drill/state_estimate"]))
    if not both:
        return None
    unc = got["/drill/state_estimate/uncertainty"]
    std = np.array([unc[k].velocity_std[-1] if k in unc and len(unc[k].velocity_std) else np.nan
                    for k in both])
    return EstimateTrace(np.array([from_stamp(got["/drill/state"][k].header.stamp) for k in both]),
                         np.array([got["/drill/state"][k].bit_speed for k in both]),
                         np.array([got["/drill/state_estimate"][k].bit_speed for k in both]), std,
                         sorted(f for f in frames if np.isfinite(f[2])))


def run_label(bag: str | Path, meta: dict[str, Any]) -> str:
    """The name of a bag's run: its scenario's name, else the bag folder's."""
    return json.loads(meta["scenario"])["name"] if "scenario" in meta else Path(bag).name


def load_run(bag: str | Path) -> tuple[RunTrace, np.ndarray, dict[str, Any]]:
    """Figure view, friction phases and run metadata of a recorded run (see :func:`read_run`)."""
    run, meta = read_run(bag)
    return trace_of(run, run_label(bag, meta)), run.phase, meta


def bag_metrics(run: RunResult, meta: dict, target_speed: float | None = None) -> dict:
    """Metrics of a recorded run (:func:`drill_controller.metrics.run_metrics`), target from the
    scenario."""
    switches = [i for i in range(1, len(run.time)) if run.active[i] != run.active[i - 1]]
    switch_on = float(run.time[switches[-1]]) if switches else 0.0
    if target_speed is None and "scenario" in meta:
        sc = json.loads(meta["scenario"])
        name = run.active[switches[-1]] if switches else sc["timeline"][0]["activate"]
        spec = sc["controllers"].get(name, {})
        if spec.get("external"):  # the user's node: the scenario keeps its target for the metrics
            target_speed = spec.get("target_speed", np.nan)
        else:
            from drill_controller.registry import make_law
            target_speed = getattr(make_law(spec["law"], spec.get("params") or {}), "target_speed",
                                   np.nan)
    return run_metrics(run, float(target_speed if target_speed is not None else np.nan), switch_on)


def _text(name: str, m: dict) -> str:
    return "\n".join([f"== {name}"] + [f"  {k}: {v:.6g}" if isinstance(v, float) else f"  {k}: {v}"
                                       for k, v in m.items()])


@interruptible("report")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_tools report BAG ...``: metrics and figures of recorded runs."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("bags", nargs="+", help="bag folders")
    ap.add_argument("--out", default=None, help="output folder (default: <bag>/report)")
    ap.add_argument("--target-speed", type=float, default=None,
                    help="Omega_d [rad/s] (default: from the scenario stored in the bag)")
    args = ap.parse_args(argv)
    rows, traces, code = {}, [], 0
    for bag in args.bags:
        try:
            run, meta = read_run(bag)
        except BagError as exc:
            print(f"report: {exc}", file=sys.stderr)
            return 1
        trace = trace_of(run, run_label(bag, meta))
        m = bag_metrics(run, meta, args.target_speed)
        out = Path(args.out) if args.out else Path(bag) / "report"
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{trace.label}_metrics.json").write_text(json.dumps(m, indent=1))
        png = plot_run(trace, out / f"{trace.label}.png")
        print(_text(trace.label, m))
        print(f"  figure: {png}")
        est = read_estimate(bag)
        if est is not None:
            err = est.estimate - est.bit_speed
            m["estimate_rms_error"] = float(np.sqrt(np.nanmean(err ** 2)))
            (out / f"{trace.label}_metrics.json").write_text(json.dumps(m, indent=1))
            print(f"  observer: bit-speed estimate RMS error {m['estimate_rms_error']:.4f} rad/s "
                  f"over {len(err)} states, {len(est.frames)} telemetry frames; figure: "
                  + plot_estimate(est, out / f"{trace.label}_estimate.png",
                                  f"{trace.label}: estimate vs truth"))
        if run.status != "completed":
            # the metrics are of what was recorded; the run itself did not complete
            print(f"report: {bag}: run {run.status}: {run.message}", file=sys.stderr)
            code = 1
        rows[trace.label], traces = m, traces + [trace]
    if len(traces) > 1:
        out = Path(args.out) if args.out else Path(args.bags[0]).parent / "comparison"
        out.mkdir(parents=True, exist_ok=True)
        png = plot_comparison(traces, out / "comparison.png", " vs ".join(t.label for t in traces))
        keys = ["settling_time", "stick_events_after_switch_on", "ssi_last_window",
                "bit_speed_mean_last_window", "torque_peak_to_peak"]
        table = ["| run | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
        table += [f"| {name} | " + " | ".join(str(r[k] if not isinstance(r[k], float)
                                                  else f"{r[k]:.4g}")
                                             for k in keys) + " |" for name, r in rows.items()]
        (out / "comparison.md").write_text("\n".join(table) + "\n")
        print("\n".join(table))
        print(f"comparison figure: {png}")
    return code


if __name__ == "__main__":
    sys.exit(main())
