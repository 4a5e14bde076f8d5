"""The paper's Section 4 reproduced: figures, metrics and docs/paper_reproduction.md.

Usage::

    ros2 run drill_studies paper [--mode offline|ros|both] [--out docs]

``offline`` runs each scenario with the offline engine; ``ros`` runs the same
scenario files through the ROS graph (plant and controller nodes in lockstep,
recorded to bags/) and reads the figures back from the bags.
"""
from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from drill_controller.registry import make_law
from drill_plant.progress import Progress

from drill_tools import figures
from drill_tools.figures import RunTrace, plot_comparison, plot_run
from drill_bringup.scenario import ScenarioRun, load_scenario, run_offline
from drill_plant.tool_main import interruptible, tool_description

#: paper figure -> scenarios, layout
FIGURES: dict[str, tuple[list[str], str]] = {
    "fig6": (["fig6_smc1"], "run"),
    "fig7": (["fig7_smc2"], "run"),
    "fig8": (["fig8_smc2_delta1e-4", "fig8_smc2_delta1e-2", "fig7_smc2"], "torque"),
    "fig9": (["fig9_smc3"], "run"),
    "fig10": (["fig10_smc3", "fig10_baseline"], "speeds"),
    "fig11": (["fig11_smc3", "fig11_baseline"], "speeds"),
}
BASELINE_GAINS = [0.0, 50.0, 150.0, 200.0, 250.0, 300.0, 500.0, 1000.0]
_TEMPLATES = Path(__file__).resolve().parent / "templates"
#: the page's fixed prose; the sections and the sweep are format fields
TEMPLATE = (_TEMPLATES / "paper_reproduction.md").read_text().rstrip("\n")
SWEEP_TEMPLATE = (_TEMPLATES / "paper_sweep.md").read_text()


def trace_of(run: ScenarioRun) -> RunTrace:
    """The figure trace of a scenario run."""
    return figures.trace_of(run.result, run.scenario.name)


def window_stats(trace: RunTrace, phase: np.ndarray, t0: float, t1: float) -> dict[str, float]:
    """Bit speed between ``t0`` and ``t1`` [s]: mean, min and max [rad/s], stick events."""
    m = (trace.time >= t0) & (trace.time <= t1)
    stuck = phase[m] == 0
    return {"bit_mean": float(np.mean(trace.bit_speed[m])),
            "bit_min": float(np.min(trace.bit_speed[m])),
            "bit_max": float(np.max(trace.bit_speed[m])),
            "stick_events": int(np.sum(stuck[1:] & ~stuck[:-1]))}


def _abs(t: float | None, on: float) -> str:
    return "never (not settled at the end)" if t is None else f"{t + on:.1f} s"


def verdicts(metrics: dict[str, dict[str, Any]],
             windows: dict[str, dict[str, dict]]) -> dict[str, tuple[str, str]]:
    """Our result and a verdict per figure, computed from the metrics (rules stated in the
    text)."""
    out: dict[str, tuple[str, str]] = {}
    m6, m7 = metrics["fig6_smc1"], metrics["fig7_smc2"]
    chat6 = m6["torque_peak_to_peak"] > 100.0
    out["fig6"] = (f"settles at {_abs(m6['settling_time'], 33)}; torque p-p over the last 20 s "
                   f"{m6['torque_peak_to_peak']:.0f} N m, TV "
                   f"{m6['torque_total_variation_per_s']:.3g} N m/s",
                   "reproduced" if m6["settling_time"] is not None and chat6 else "not reproduced")
    smooth7 = m7["torque_peak_to_peak"] < 10.0 and m7["stick_events_after_switch_on"] <= 1
    out["fig7"] = (f"stick events after switch-on {m7['stick_events_after_switch_on']}; torque "
                   f"p-p {m7['torque_peak_to_peak']:.2f} N m; settles at "
                   f"{_abs(m7['settling_time'], 33)}",
                   "reproduced" if smooth7 else "not reproduced")
    d4, d2, d1 = (metrics[k] for k in FIGURES["fig8"][0])
    chat = d4["torque_peak_to_peak"] > 100.0
    s_order = d1["final_abs_s"] > d2["final_abs_s"] > d4["final_abs_s"]
    out["fig8"] = (f"torque p-p: delta=1e-4 {d4['torque_peak_to_peak']:.1f}, 1e-2 "
                   f"{d2['torque_peak_to_peak']:.2f}, 0.1 {d1['torque_peak_to_peak']:.2f} N m; "
                   f"final |s|: {d4['final_abs_s']:.2e}, {d2['final_abs_s']:.2e}, "
                   f"{d1['final_abs_s']:.2e}",
                   ("reproduced" if chat and s_order else
                    "partly: |s| shrinks with delta, but delta = 1e-4 does not chatter at this "
                    "control period" if s_order else "not reproduced"))
    m9 = metrics["fig9_smc3"]
    out["fig9"] = (f"stick events after switch-on {m9['stick_events_after_switch_on']}; settles "
                   f"at {_abs(m9['settling_time'], 33)} (paper: about 120 s)",
                   "reproduced" if m9["settling_time"] is not None
                   and m9["stick_events_after_switch_on"] <= 1 else "not reproduced")
    b10 = metrics["fig10_baseline"]
    ss = b10["stick_events_after_switch_on"] > 3 and b10["ssi_last_window"] > 0.5
    off = abs(b10["bit_speed_mean_last_window"] - 3.0) > 0.1
    out["fig10"] = (f"SMC-III settles at {_abs(metrics['fig10_smc3']['settling_time'], 33)}; "
                    f"baseline: SSI {b10['ssi_last_window']:.2f}, "
                    f"{b10['stick_events_after_switch_on']} stick events, bit mean "
                    f"{b10['bit_speed_mean_last_window']:.2f} rad/s over the last 20 s",
                    "reproduced" if ss else ("partly: the baseline fails to reach 3 rad/s but "
                                             "ends stick-slip" if off else "not reproduced"))
    w = windows["fig11_baseline"]
    before_ok = w["before"]["stick_events"] == 0 and abs(w["before"]["bit_mean"] - 3.0) < 0.5
    after_ss = w["after"]["stick_events"] > 0
    s3 = windows["fig11_smc3"]["after"]
    out["fig11"] = ("baseline before the step (130-150 s): bit mean "
                    f"{w['before']['bit_mean']:.2f} rad/s, {w['before']['stick_events']} stick "
                    f"events; after (200-250 s): {w['after']['stick_events']} stick events; "
                    f"SMC-III after the step: bit [{s3['bit_min']:.2f}, {s3['bit_max']:.2f}] "
                    f"rad/s, {s3['stick_events']} stick events",
                    "reproduced" if before_ok and after_ss and s3["stick_events"] == 0 else
                    "partly" if after_ss or before_ok else "not reproduced")
    return out


def run_all(mode: str, runner: Callable[[str], tuple[RunTrace, np.ndarray, dict]] | None = None):
    """Run every scenario of FIGURES; return traces, phases, metrics, wall times."""
    names = sorted({n for ns, _ in FIGURES.values() for n in ns})
    traces, phases, metrics, walls = {}, {}, {}, {}
    bar = Progress(f"paper ({mode})", len(names), "runs")
    for name in names:
        t0 = time.perf_counter()
        if runner is None:
            run = run_offline(load_scenario(name))
            traces[name], phases[name], metrics[name] = trace_of(
                run), run.result.phase, run.metrics()
        else:
            traces[name], phases[name], metrics[name] = runner(name)
        walls[name] = time.perf_counter() - t0
        bar.advance()
        if not bar.enabled:  # a log: one line per run instead of the bar
            print(f"[paper:{mode}] {name}: {walls[name]:.1f} s wall", file=sys.stderr)
    return traces, phases, metrics, walls


def make_figures(traces: dict[str, RunTrace], figdir: Path) -> dict[str, Path]:
    """Every paper figure from the runs' traces; their paths by figure."""
    paths = {}
    for fig, (names, layout) in FIGURES.items():
        path = figdir / f"{fig}.png"
        if layout == "run":
            # the paper's layout: speeds and torque (s appears only in Fig. 8)
            paths[fig] = plot_run(traces[names[0]], path, traces[names[0]].label,
                                  with_surface=False)
        elif layout == "torque":
            labelled = [RunTrace(f"delta = {n.split('delta')[-1] if 'delta' in n else '0.1'}",
                                 t.time, t.table_speed, t.bit_speed, t.torque, t.sliding_surface)
                        for n, t in ((n, traces[n]) for n in names)]
            paths[fig] = plot_comparison(labelled, path, "Fig. 8: SMC-II, different delta",
                                         "torque")
        else:
            paths[fig] = plot_comparison([traces[n] for n in names], path, fig)
    return paths


def baseline_sweep() -> list[dict[str, Any]]:
    """What the baseline's fixed switching gain W does in the Fig. 10 and Fig. 11 scenarios."""
    rows = []
    bar = Progress("paper (baseline W sweep)", len(BASELINE_GAINS), "gains")
    for w_gain in BASELINE_GAINS:
        row: dict[str, Any] = {"W": w_gain}
        for fig in ("fig10_baseline", "fig11_baseline"):
            sc = load_scenario(fig)
            sc.controllers["baseline"]["params"] = {**sc.controllers["baseline"]["params"],
                                                   "switching_gain": w_gain}
            run = run_offline(sc)
            tr = trace_of(run)
            if fig == "fig10_baseline":
                row["fig10"] = window_stats(tr, run.result.phase, 180, 200)
            else:
                row["fig11_before"] = window_stats(tr, run.result.phase, 130, 150)
                row["fig11_after"] = window_stats(tr, run.result.phase, 200, 250)
        rows.append(row)
        bar.advance()
    return rows


def _git_rev() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def windows_of(traces, phases) -> dict[str, dict[str, dict]]:
    """Window statistics before (130-150 s) and after (200-250 s) the switch, per run."""
    return {n: {"before": window_stats(traces[n], phases[n], 130, 150),
                "after": window_stats(traces[n], phases[n], 200, 250)}
            for n in ("fig11_smc3", "fig11_baseline")}


def write_doc(out: Path, sections: dict[str, dict], sweep: list[dict] | None) -> Path:
    """Write paper_reproduction.md from the sections (offline, ROS) and the Fig. 4 sweep
    (``templates/paper_reproduction.md``, ``templates/paper_sweep.md``)."""
    lines = []
    for mode, sec in sections.items():
        where = ("the ROS graph (lockstep, recorded bags)" if mode == "ros"
                 else "the offline engine")
        lines += [f"## Through {where}", "",
                  "| Figure | Paper's claim | Our result | Verdict |", "|---|---|---|---|"]
        for fig, (result, verdict) in sec["verdicts"].items():
            claims = " / ".join(load_scenario(n).extra.get("paper", "") for n in FIGURES[fig][0]
                                if not n.startswith("fig7") or fig == "fig7").replace("|", "\\|")
            result = result.replace("|", "\\|")
            lines.append(f"| {fig} ![]({sec['figs'][fig].relative_to(out)}) | {claims} | {result} "
                         f"| **{verdict}** |")
        lines += ["", "Metrics of every run:", "", "| run | settling [s after 33] | stick events "
                  "| SSI last 20 s | final abs(s) | torque p-p [N m] | torque TV [N m/s] | wall "
                  "[s] |",
                  "|---|---|---|---|---|---|---|---|"]
        for name, m in sec["metrics"].items():
            st = "-" if m["settling_time"] is None else f"{m['settling_time']:.1f}"
            lines.append(f"| {name} | {st} | {m['stick_events_after_switch_on']} | "
                         f"{m['ssi_last_window']:.3f} | {m.get('final_abs_s', float('nan')):.2e} "
                         f"| {m['torque_peak_to_peak']:.2f} | "
                         f"{m['torque_total_variation_per_s']:.3g} | {sec['walls'][name]:.1f} |")
        lines.append("")
    if sweep:
        rows = []
        for r in sweep:
            f10, b, a = r["fig10"], r["fig11_before"], r["fig11_after"]
            rows.append(f"| {r['W']:g} | {f10['bit_mean']:.2f} / {f10['stick_events']} | "
                        f"{b['bit_mean']:.2f} / {b['stick_events']} | {a['bit_mean']:.2f} / "
                        f"{a['stick_events']} |")
        lines += SWEEP_TEMPLATE.format(
            rows="\n".join(rows),
            f10_fail=[r["W"] for r in sweep if r["fig10"]["stick_events"] > 0],
            f11_fail=[r["W"] for r in sweep if r["fig11_before"]["stick_events"] == 0
                      and abs(r["fig11_before"]["bit_mean"] - 3.0) < 0.5
                      and r["fig11_after"]["stick_events"] > 0],
            tracks=[r["W"] for r in sweep if abs(r["fig10"]["bit_mean"] - 3.0) < 0.05
                    and abs(r["fig11_after"]["bit_mean"] - 4.0) < 0.1
                    and r["fig11_after"]["stick_events"] == 0],
            default_w=make_law("baseline").switching_gain).split("\n")
    text = TEMPLATE.format(modes="+".join(sections), git=_git_rev(),
                           host=platform.node() or "this machine",
                           cpu=platform.processor() or platform.machine(),
                           python=platform.python_version(), sections="\n".join(lines))
    path = out / "paper_reproduction.md"
    path.write_text(text)
    return path


@interruptible("paper", "its runs are stopped; the bags and figures written so far stay")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies paper --mode offline|ros|both`` (``make figures``)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--mode", choices=["offline", "ros", "both"], default="offline")
    ap.add_argument("--out", default="docs", help="folder for paper_reproduction.md and figures/")
    ap.add_argument("--no-sweep", action="store_true", help="skip the baseline W sweep")
    args = ap.parse_args(argv)
    out = Path(args.out)
    sections = {}
    modes = ["offline", "ros"] if args.mode == "both" else [args.mode]
    for mode in modes:
        runner = None
        if mode == "ros":
            from .ros_paper import ros_runner
            runner = ros_runner(Path("bags"))
        traces, phases, metrics, walls = run_all(mode, runner)
        figs = make_figures(traces, out / "figures" / mode)
        sections[mode] = {"metrics": metrics, "walls": walls, "figs": figs,
                          "verdicts": verdicts(metrics, windows_of(traces, phases))}
        (out / "figures" / mode / "metrics.json").write_text(json.dumps(metrics, indent=1))
    sweep = None if args.no_sweep else baseline_sweep()
    path = write_doc(out, sections, sweep)
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
