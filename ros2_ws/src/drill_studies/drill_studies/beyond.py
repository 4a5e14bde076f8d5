"""Beyond the paper: rig controllers against SMC-III, and the realism a HIL rig adds.

``ros2 run drill_studies beyond [--out docs]`` writes docs/beyond_paper.md and its figures.
All runs use the Fig. 9 sequence (constant 3,300 N m, controller on at 33 s, Omega_d = 3 rad/s,
200 s); realism runs go through the plant node's cycle (PlantRuntime) without ROS.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from drill_plant.parameters import load_parameters
from drill_plant.runtime import Realism
from drill_plant.simulate import simulate

from drill_tools.figures import RunTrace, plot_comparison
from drill_bringup.scenario import load_scenario, run_device, run_offline
from drill_plant.tool_main import interruptible, tool_description

#: the page's prose; its numbers and tables are format fields
TEMPLATE = (Path(__file__).resolve().parent / "templates" / "beyond_paper.md").read_text()
KEYS = ("settling_time", "stick_events_after_switch_on", "ssi_last_window",
        "bit_speed_mean_last_window", "torque_peak_to_peak", "torque_total_variation_per_s")


def stick_slip_frequency(torque: float = 3300.0) -> float:
    """Open-loop stick-slip frequency of the Liu string [Hz], from the slip-onset instants."""
    r = simulate(load_parameters("liu"), torque, 150.0)
    onsets = r.time[1:][(r.phase[1:] != 0) & (r.phase[:-1] == 0)]
    return float(1.0 / np.mean(np.diff(onsets[-6:])))


def _row(name: str, m: dict, extra: str = "") -> str:
    st = "not settled" if m["settling_time"] is None else f"{m['settling_time']:.1f}"
    return (f"| {name} | {extra} | {st} | {m['stick_events_after_switch_on']} | "
            f"{m['ssi_last_window']:.3f} | {m['bit_speed_mean_last_window']:.3f} | "
            f"{m['torque_peak_to_peak']:.1f} | {m['torque_total_variation_per_s']:.3g} |")


HEADER = ["| run | setting | settling [s after 33] | stick events | SSI last 20 s | bit mean "
          "[rad/s] | torque p-p [N m] | torque TV [N m/s] |", "|---|---|---|---|---|---|---|---|"]


def industrial(figdir: Path) -> tuple[list[str], dict]:
    """The industrial controllers on the paper's string: rows and figure of the beyond-the-paper
    page."""
    f_ss = stick_slip_frequency()
    runs = [("SMC-III", "fig9_smc3", {}, "paper Table 2"),
            ("stiff PI", "ind_stiff_pi", {}, "Kp = 50 Z, Ki = 5 J_TD"),
            ("SoftTorque, f = 0.2 Hz", "ind_soft_torque", {}, "NOTES default"),
            (f"SoftTorque, f = {f_ss:.3f} Hz", "ind_soft_torque", {"tuning_frequency": f_ss},
             "tuned to the open-loop stick-slip frequency"),
            ("Z-Torque, 1 ms", "ind_z_torque", {},
             "published tuning, control period 1 ms (its design period)"),
            ("Z-Torque, 10 ms", "ind_z_torque", {"__period": 0.01},
             "published tuning, control period 10 ms"),
            ("Z-Torque, torque sub, 1 ms", "ind_z_torque", {"pipe_torque": "torque_sub"},
             "published tuning, the top-pipe torque measured (no J_TD in the loop)")]
    lines, metrics, traces = list(HEADER), {}, []
    for label, name, params, setting in runs:
        sc = copy.deepcopy(load_scenario(name))
        law = sc.controller_under_test
        if "__period" in params:
            sc.control_period = params.pop("__period")
        sc.controllers[law]["params"] = {**(sc.controllers[law].get("params") or {}), **params}
        run = run_offline(sc)
        m = run.metrics()
        metrics[label] = m
        lines.append(_row(label, m, setting))
        r = run.result
        traces.append(RunTrace(label, r.time, r.table_speed, r.bit_speed, r.torque))
    plot_comparison(traces, figdir / "industrial.png",
                    "Fig. 9 sequence: SMC-III vs rig controllers")
    return lines, {"stick_slip_frequency_hz": f_ss, "runs": metrics}


def realism(figdir: Path) -> tuple[list[str], dict]:
    """SMC-III under rig realism (delay, noise, quantisation, rate limit): rows and figure."""
    cases = [("none", {})]
    cases += [(f"actuator delay {d * 1e3:g} ms", {"actuator_delay": d})
              for d in (0.02, 0.05, 0.1, 0.2, 0.5, 1.0)]
    cases += [(f"saturation {u:g} N m", {"max_torque": u, "min_torque": 0.0})
              for u in (5000.0, 4000.0)]
    cases += [("rate limit 2,000 N m/s", {"torque_rate_limit": 2000.0})]
    cases += [(f"speed noise {s:g} rad/s (seed 1)", {"speed_noise": s, "noise_seed": 1})
              for s in (0.01, 0.05)]
    lines, out = list(HEADER), {}
    for law_scenario in ("fig9_smc3", "fig6_smc1", "ind_soft_torque"):
        sc = load_scenario(law_scenario)
        traces = []
        for label, kwargs in cases:
            run, m = run_device(sc, Realism(**kwargs))
            out[f"{law_scenario}: {label}"] = m
            lines.append(_row(sc.controller_under_test, m, label))
            if label == "none" or "delay" in label:
                traces.append(RunTrace(f"{sc.controller_under_test}, {label}", run.time,
                                       run.table_speed, run.bit_speed, run.applied_torque))
        plot_comparison(traces, figdir / f"delay_{sc.controller_under_test}.png",
                        f"{sc.controller_under_test}: actuator delay")
    return lines, out


def findings(real: dict) -> list[str]:
    """One computed line per law: what the realism cases did to it."""
    out = []
    for prefix in sorted({k.split(": ")[0] for k in real}):
        cases = {k.split(": ", 1)[1]: m for k, m in real.items() if k.startswith(prefix + ": ")}
        base = cases["none"]
        settled = {c: m["settling_time"] for c, m in cases.items()}
        worst = max(settled, key=lambda c: math.inf if settled[c] is None else settled[c])
        chat = max(cases, key=lambda c: cases[c]["torque_peak_to_peak"])
        sticks = sum(m["stick_events_after_switch_on"] for m in cases.values())
        ws = "never settles" if settled[worst] is None else f"settles at {settled[worst]:.1f} s"
        out.append(f"- **{prefix}**: {sticks} stick events after switch-on over all {len(cases)} "
                   f"cases; slowest case {worst!r} ({ws} after switch-on, vs "
                   f"{base['settling_time']:.1f} s without realism); largest torque peak-to-peak "
                   f"{cases[chat]['torque_peak_to_peak']:.0f} N m with {chat!r} (vs "
                   f"{base['torque_peak_to_peak']:.1f} N m).")
    return out


@interruptible("beyond")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies beyond [--out docs]``: writes beyond_paper.md."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--out", default="docs")
    args = ap.parse_args(argv)
    out = Path(args.out)
    figdir = out / "figures" / "beyond"
    figdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ind_lines, ind = industrial(figdir)
    real_lines, real = realism(figdir)
    wall = time.perf_counter() - t0
    (figdir / "metrics.json").write_text(json.dumps({"industrial": ind, "realism": real}, indent=1,
                                                    default=str))
    doc = TEMPLATE.format(wall=wall, stick_slip_frequency=ind["stick_slip_frequency_hz"],
                          industrial_rows="\n".join(ind_lines),
                          realism_rows="\n".join(real_lines), findings="\n".join(findings(real)))
    path = out / "beyond_paper.md"
    path.write_text(doc)
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
