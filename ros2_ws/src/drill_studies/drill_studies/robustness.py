"""The robustness study: ``ros2 run drill_studies robustness [--out docs] [--samples N]`` (``make
robustness``).

Runs the shipped atlases (``atlases/``: nominal, uncertainty at 1x / 2x / 3x the Table-2
bounds, strings, drive) and writes ``robustness.md`` with every number computed from their
results, beside the atlas outputs in ``robustness/<atlas>/`` (atlas.json, figures; the
per-run atlas.csv too, not committed).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from drill_plant.linear_stability import critical_speed, first_mode_hz, series_stiffness
from drill_plant.parameters import load_parameters
from drill_plant.yaml_files import read_yaml

from .atlas import run_atlas
from .atlas_table import read_rows, settled_count, wilson
from .atlas_figures import make_figures
from .atlas_spec import ATLAS_DIR, parse_spec
from drill_controller.registry import run_period
from drill_tools.provenance import git_revision, machine
from drill_plant.tool_main import interruptible, tool_description

_TEMPLATES = Path(__file__).resolve().parent / "templates"
#: the page's prose, section by section; tables and numbers are format fields
INTRO = (_TEMPLATES / "robustness_intro.md").read_text().rstrip("\n")
UNCERTAINTY = (_TEMPLATES / "robustness_uncertainty.md").read_text()
STRINGS = (_TEMPLATES / "robustness_strings.md").read_text()
DRIVE = (_TEMPLATES / "robustness_drive.md").read_text()


def _lines(template: str, **fields) -> list[str]:
    """The lines of a section: its template with the fields filled."""
    return template.format(**fields).split("\n")


LAW_LABELS = {"smc1": "SMC-I", "smc2": "SMC-II", "smc3": "SMC-III",
              "baseline": "baseline (ref. [5], reconstr.)",
              "stiff_pi": "stiff PI", "soft_torque": "SoftTorque", "z_torque": "Z-Torque",
              "z_torque_sub": "Z-Torque (torque sub)"}


def nominal_z_torque(params: dict, duration: float | None = None) -> Any:
    """The nominal Z-Torque scenario (ind_z_torque, at its design period) with ``params`` over its
    own."""
    from drill_bringup.scenario import load_scenario, run_offline
    sc = load_scenario("ind_z_torque")
    law = sc.controller_under_test
    sc.controllers[law]["params"] = {**(sc.controllers[law].get("params") or {}), **params}
    sc.control_period = run_period(sc.controllers[law]["law"], sc.control_period)
    if duration is not None:
        sc.duration = duration
    return run_offline(sc)


def z_torque_forms(speed_window: float = 20.0) -> dict[str, tuple[float, float, float]]:
    """The nominal Z-Torque run in three forms.

    Returns form -> (mean table speed, mean bit speed [rad/s], torque peak-to-peak [N m]) over
    the last ``speed_window`` s: the drive estimate on the Table-2 inertia estimate (the atlas's
    form), the drive estimate on the true table inertia, and the torque sub.
    """
    liu = load_parameters("liu")
    out = {}
    for form, params in (("estimate, J_TD = 800 (Table 2)", {}),
                         (f"estimate, J_TD = {liu.table_inertia:.0f} (true)",
                          {"top_drive_inertia": liu.table_inertia}),
                          ("torque sub", {"pipe_torque": "torque_sub"})):
        r = nominal_z_torque(params).result
        late = r.time >= r.time[-1] - speed_window
        out[form] = (float(np.mean(r.table_speed[late])), float(np.mean(r.bit_speed[late])),
                     float(np.ptp(r.applied_torque[late])))
    return out


def z_torque_settling(duration: float = 600.0) -> float:
    """When the nominal torque-sub Z-Torque run's bit speed enters the settling band for good [s]
    (the metrics' bit settling time, from t = 0; nan if it never does)."""
    run = nominal_z_torque({"pipe_torque": "torque_sub"}, duration)
    settled = run.metrics()["settling_time_bit"]
    return math.nan if settled is None else settled + run.scenario.switch_on


def z_torque_reading(u1: list[dict], share: str, share_sub: str, liu) -> str:
    """The Z-Torque bullet: its shares (drive estimate, torque sub), and why, from the nominal
    run's forms."""
    forms = z_torque_forms()
    sub = [r for r in u1 if r["controller"] == "z_torque_sub"]
    calm = 100.0 * sum(float(r["ssi_last_window"]) < 0.05 for r in sub) / max(1, len(sub))
    smc3 = [r for r in u1 if r["controller"] == "smc3"]
    calm3 = 100.0 * sum(float(r["ssi_last_window"]) < 0.05 for r in smc3) / max(1, len(smc3))
    settle = z_torque_settling()
    listed = "; ".join(f"{k}: table / bit {v[0]:.3f} / {v[1]:.3f} rad/s, torque peak-to-peak "
                       f"{v[2]:.0f} N m" for k, v in forms.items())
    gain = 100.0 * abs(liu.table_inertia - 800.0) / liu.table_inertia
    return (f"- **Z-Torque** ({share} of the 1x runs, at its 1 ms design period with the "
            "published tuning and the drive estimate). The estimate is drive torque minus J_TD "
            "times the acceleration; with J_TD off the true table inertia by dJ it feeds back dJ "
            f"/ J of the law's own command, through Kp / Z = 100: a loop gain of {gain:.0f} with "
            f"the Table-2 estimate on the nominal string (800 against {liu.table_inertia:.0f} kg "
            "m^2; the Monte Carlo draws the true inertia within 800 +/- 150), and the drive "
            "chatters between its limits. The same nominal run (last 20 s): " + listed
            + ". The torque sub needs no inertia. **Z-Torque on a torque sub** removes the "
            f"stick-slip (stick-slip index below 0.05 over the last 20 s in {calm:.0f} % of the "
            f"1x runs; SMC-III: {calm3:.0f} %) but is settled in only {share_sub}: it returns to "
            "the set point slowly, and the nominal run's bit enters the 0.01 rad/s band for good "
            f"only at {settle:.0f} s, too late for the criterion (inside the band over the whole "
            "last 20 s of the 200 s run). The drive-estimate form fails here by its estimate's "
            "inertia, not by its principle; on a rig that means a torque sub, or J_TD identified "
            "to about 1 %.")


def why(rows: dict[str, list[dict]], crit: dict[float, float]) -> list[str]:
    """The physics behind the failures, with the numbers computed here (model facts, not fits)."""
    presets = ["liu", "liu_n4", "liu_n4_split", "navarro_lopez_4dof"]
    L = ["## Why they fail", "",
         "| string | first mode (table held) [Hz] | table-to-bit stiffness [N m/rad] | critical "
         "speed at 30 kN [rad/s] |", "|---|---|---|---|"]
    for name in presets:
        p = load_parameters(name)
        L.append(f"| {name} | {first_mode_hz(p):.3f} | {series_stiffness(p):.0f} | "
                 f"{critical_speed(p, 30e3):.2f} |")
    liu, n4 = load_parameters("liu"), load_parameters("liu_n4")
    u1, sr, dr, nom = rows["uncertainty_1x"], rows["strings"], rows["drive"], rows.get(
        "nominal", [])

    def pct(rs, **w):
        k, n = _rate(rs, **w)
        return f"{100 * k / n:.0f} %" if n else "-"
    hi_speed = [pct(u1, controller=c, target_speed=repr(v)) for c in ("smc1", "smc2", "smc3")
                for v in (4.0, 6.0, 8.0)]
    base_nom = next((r for r in nom if r["controller"] == "baseline"), None)
    delays = [0.05, 0.1, 0.2, 0.5]

    def by_delay(c):
        return ", ".join(f"{d * 1e3:g} ms {pct(dr, controller=c, actuator_delay=repr(d))}"
                         for d in delays)
    L += ["",
          "Readings of the results above; the numbers are computed, the mechanisms are the "
          "physics reading of them.", "",
          "- **Low target speeds (2-3 rad/s).** The SMCs settle in "
          f"{min(hi_speed)}-{max(hi_speed)} of the 1x runs at 4, 6 and 8 rad/s, and in "
          f"{pct(u1, controller='smc3', target_speed=repr(2.0))} (SMC-III) at 2 rad/s, where the "
          "rate falls with WOB as the critical speed of steady drilling rises towards the target "
          f"({crit[20e3]:.2f} rad/s at 20 kN, {crit[50e3]:.2f} at 50 kN). Reaching the sliding "
          "surface does not make the bit stable: on s = 0 the string's own dynamics, with the "
          "velocity-weakening friction at the bit, remain, and near the critical speed they fall "
          "back into the coexisting stick-slip cycle. The paper's robustness argument (reaching "
          "s = 0 within the Table-2 bounds) says nothing about that.",
          "- **Outside the bounds (2x, 3x).** The SMCs' reaching gain sigma is built from the "
          "Table-2 bounds; with the true J_t, k_p, c_p, c_rt beyond them the reaching condition "
          f"is no longer guaranteed: SMC-III {pct(rows['uncertainty_1x'], controller='smc3')} -> "
          f"{pct(rows.get('uncertainty_2x', []), controller='smc3')} -> "
          f"{pct(rows.get('uncertainty_3x', []), controller='smc3')} at 1x / 2x / 3x, while "
          "SoftTorque, which uses no plant model, goes "
          f"{pct(rows['uncertainty_1x'], controller='soft_torque')} -> "
          f"{pct(rows.get('uncertainty_2x', []), controller='soft_torque')} -> "
          f"{pct(rows.get('uncertainty_3x', []), controller='soft_torque')}.",
          "- **liu_n4 (four Liu pipes in series).** The SMCs' model (table and first link: J_t, "
          "k_p, c_p, c_rt) is the same as liu's, but three more pipes hang below it: "
          f"{4 * n4.pipe_inertia:.0f} kg m^2 of pipe, a table-to-bit stiffness of "
          f"{series_stiffness(n4):.0f} N m/rad (liu: {series_stiffness(liu):.0f}) and a first "
          f"mode of {first_mode_hz(n4):.3f} Hz (liu: {first_mode_hz(liu):.3f}). Those dynamics "
          "are outside the surface, and SoftTorque's 0.2 Hz tuning is not this string's mode: "
          "settled "
          + ", ".join(f"{LAW_LABELS[c]} {pct(sr, controller=c, preset='liu_n4')}"
                      for c in ("smc3", "soft_torque", "stiff_pi"))
          + ".",
          "- **liu_n4_split (the Liu pipe cut in four).** The same total pipe as liu: SoftTorque "
          f"{pct(sr, controller='soft_torque', preset='liu_n4_split')} (liu: "
          f"{pct(sr, controller='soft_torque', preset='liu')}), SMC-III "
          f"{pct(sr, controller='smc3', preset='liu_n4_split')} (liu: "
          f"{pct(sr, controller='smc3', preset='liu')}). A likely reason, not tested here: the "
          "SMCs' equivalent control uses x3, the first-pipe speed, which on the split string is "
          "the speed a quarter of the way down, and k_p-hat is the whole pipe's stiffness while "
          f"the first segment's is {4 * liu.pipe_stiffness:.0f} N m/rad.",
          z_torque_reading(u1, pct(u1, controller='z_torque'), pct(u1, controller='z_torque_sub'),
                           liu),
          f"- **Stiff PI** ({pct(u1, controller='stiff_pi')}). A stiff speed loop holds the table "
          "speed, which makes the table a fixed end: the string's first mode gets no damping "
          "from the drive and the bit keeps oscillating about the target (nominal figure). "
          "SoftTorque is the same PI tuned to absorb that mode.",
          "- **Baseline** (" + pct(u1, controller="baseline") + "). A fixed switching gain, not "
                                                                "derived from the "
          "bounds" + (": at the nominal point it ends at "
                      f"{float(base_nom['bit_speed_mean_last_window']):.2f} rad/s instead of "
                      "3" if base_nom else "") + ".",
          "- **Dead time** (share settled by delay): " + "; ".join(f"{LAW_LABELS[c]}: "
                                                                   f"{by_delay(c)}"
                                                                  for c in (
                                                                      "smc1", "smc2", "smc3",
                                                                      "soft_torque"))
          + ". SMC-I's discontinuous sgn(s) suffers first, the smooth laws later, as Vaziri et "
          "al. (2020) found for an SMC (robust without delay, not with it).",
          ""]
    return L


def _spec(file: str, samples: int | None, **changes) -> Any:
    data, path = read_yaml(ATLAS_DIR / f"{file}.yaml", "atlas spec", ValueError)
    data = dict(data)
    if "uncertainty" in data:
        unc = dict(data["uncertainty"])
        if samples is not None:
            unc["samples"] = samples
        unc.update(changes.pop("uncertainty", {}))
        data["uncertainty"] = unc
    data.update(changes)
    return parse_spec(data, str(path))


def _rate(rows, **where) -> tuple[int, int]:
    return settled_count(rows, **{k: float(v) if isinstance(v, str) and k != "controller"
                                  and k != "preset" else v for k, v in where.items()})


def _cell(k: int, n: int) -> str:
    if n == 0:
        return "-"
    lo, hi = wilson(k, n)
    return f"{100 * k / n:.0f} [{100 * lo:.0f}-{100 * hi:.0f}]"


def _f(v: str, fmt: str = ".3g") -> str:
    return "-" if v in ("", None) else format(float(v), fmt)


def _table(first: str, columns: list[str]) -> tuple[str, str]:
    """A table's header and separator rows: ``first`` then ``columns``."""
    return ("| " + " | ".join([first, *columns]) + " |", "|---" * (len(columns) + 1) + "|")


def _rate_row(name: str, cells: list[tuple[int, int]]) -> str:
    return f"| {LAW_LABELS.get(name, name)} | " + " | ".join(_cell(*c) for c in cells) + " |"


def write_doc(out: Path, results: dict[str, dict], rows: dict[str, list[dict]], wall: float,
              command: str) -> Path:
    """Write robustness.md from the atlases' results and rows (``templates/robustness_*.md``)."""
    m = machine()
    liu = load_parameters("liu")
    # physics first: where steady drilling is unstable without control
    wobs = [20e3, 30e3, 40e3, 50e3]
    crit = {w: critical_speed(liu, w) for w in wobs}
    wob_header, wob_separator = _table("WOB [kN]", [f"{w / 1e3:g}" for w in wobs])
    nominal = [f"| {LAW_LABELS.get(r['controller'], r['controller'])} | {r['settled']} | "
               f"{_f(r['settling_time'], '.1f')} | {_f(r['bit_speed_mean_last_window'], '.3f')} "
               f"| {_f(r['utr'], '.3f')} | {_f(r['torque_peak_to_peak'], '.0f')} |"
               for r in rows["nominal"]]
    L = _lines(INTRO, command=command, date=m["date"], cpu=m["cpu"], cores=m["cores"],
               git=git_revision(), wall_min=wall / 60,
               runs=sum(r["runs"] for r in results.values()), wob_header=wob_header,
               wob_separator=wob_separator,
               critical_row="| critical bit speed [rad/s] | "
                            + " | ".join(f"{crit[w]:.2f}" for w in wobs) + " |",
               nominal_rows="\n".join(nominal))
    scales = [k for k in ("uncertainty_1x", "uncertainty_2x", "uncertainty_3x") if k in rows]
    spec_u = parse_spec(results[scales[0]]["spec"]) if scales else None
    if spec_u:
        n_cell = spec_u.samples
        speeds = spec_u.grid["target_speed"]
        low, high = wilson(n_cell // 2, n_cell)
        L += _lines(
            UNCERTAINTY, samples=n_cell,
            **dict(zip(("scale_header", "scale_separator"),
                       _table("controller", [s.split("_")[1] + " bounds" for s in scales]))),
            scale_rows="\n".join(_rate_row(name, [_rate(rows[s], controller=name)
                                                  for s in scales])
                                 for name in spec_u.controllers),
            runs_per_entry=4 * n_cell,
            **dict(zip(("speed_header", "speed_separator"),
                       _table("controller", [f"{v:g} rad/s" for v in speeds]))),
            speed_rows="\n".join(_rate_row(name, [_rate(rows[scales[0]], controller=name,
                                                         target_speed=repr(float(v)))
                                                   for v in speeds])
                                 for name in spec_u.controllers),
            first=scales[0], half_width=50 * (high - low))
    if "strings" in rows:
        sr, spec_s = rows["strings"], parse_spec(results["strings"]["spec"])
        presets = spec_s.grid["preset"]
        header, separator = _table("controller", list(presets))
        L += _lines(STRINGS, header=header, separator=separator,
                    rows="\n".join(_rate_row(name, [_rate(sr, controller=name, preset=p)
                                                    for p in presets])
                                   for name in spec_s.controllers))
    if "drive" in rows:
        dr, spec_d = rows["drive"], parse_spec(results["drive"]["spec"])
        delays, ratings = spec_d.grid["actuator_delay"], spec_d.grid["max_torque"]
        delay_header, delay_separator = _table("controller", [f"{d * 1e3:g} ms" for d in delays])
        rating_header, rating_separator = _table("controller",
                                                 [f"{u / 1e3:g} kN m" for u in ratings])
        L += _lines(
            DRIVE, samples=spec_d.samples, delay_header=delay_header,
            delay_separator=delay_separator,
            delay_rows="\n".join(_rate_row(name, [_rate(dr, controller=name,
                                                         actuator_delay=repr(float(d)))
                                                   for d in delays])
                                 for name in spec_d.controllers),
            rating_header=rating_header, rating_separator=rating_separator,
            rating_rows="\n".join(_rate_row(name, [_rate(dr, controller=name,
                                                          max_torque=repr(float(u)))
                                                    for u in ratings])
                                  for name in spec_d.controllers))
    L += ["## Findings", ""] + findings(results, rows, crit) + [""]
    if {"uncertainty_1x", "strings", "drive"} <= set(rows):
        L += why(rows, crit)
    path = out / "robustness.md"
    path.write_text("\n".join(L) + "\n")
    return path


def findings(results: dict, rows: dict[str, list[dict]], crit: dict[float, float]) -> list[str]:
    """Statements computed from the results (each with the numbers behind it)."""
    out = []
    nom = {r["controller"]: r for r in rows.get("nominal", [])}
    ok = [LAW_LABELS.get(k, k) for k, r in nom.items() if r["settled"] == "true"]
    bad = [LAW_LABELS.get(k, k) for k, r in nom.items() if r["settled"] != "true"]
    if nom:
        out.append(f"- **Nominal point:** {', '.join(ok) or 'none'} settle; "
                   f"{', '.join(bad) or 'none'} do not (figure above: what each failing one "
                   "does).")
    u1 = rows.get("uncertainty_1x")
    if u1:
        spec = parse_spec(results["uncertainty_1x"]["spec"])
        for name in spec.controllers:
            per_speed = {v: _rate(u1, controller=name, target_speed=repr(float(v)))
                         for v in spec.grid["target_speed"]}
            low = [v for v, (k, n) in per_speed.items() if n and k / n < 0.5]
            total = _rate(u1, controller=name)
            label = LAW_LABELS.get(name, name)
            scales = {s: _rate(rows[s], controller=name)
                      for s in ("uncertainty_1x", "uncertainty_2x", "uncertainty_3x") if s in rows}
            trend = ", ".join(f"{s.split('_')[1]}: {100 * k / n:.0f} %" for s,
                              (k, n) in scales.items() if n)
            out.append(f"- **{label}:** settled in {_cell(*total)} % of the 1x Monte Carlo "
                       f"({trend}); "
                       + (f"fails (below 50 %) at W_d = {', '.join(f'{v:g}' for v in low)} rad/s"
                          if low else "no target speed below 50 %") + ".")
        # the lowest target against each WOB's critical speed (the cells where the friction wins
        # most)
        lowest = min(spec.grid["target_speed"])
        for name in spec.controllers:
            per_wob = {w: _rate(u1, controller=name, target_speed=repr(float(lowest)),
                                weight_on_bit=repr(float(w))) for w in spec.grid["weight_on_bit"]}
            text = ", ".join(f"{w / 1e3:g} kN (critical {crit.get(w, math.nan):.2f} rad/s): "
                             f"{100 * k / n:.0f} %" for w, (k, n) in per_wob.items() if n)
            out.append(
                f"  - {LAW_LABELS.get(name, name)} at W_d = {lowest:g} rad/s by WOB: {text}.")
    if "strings" in rows:
        sr = rows["strings"]
        spec = parse_spec(results["strings"]["spec"])
        for p in spec.grid["preset"]:
            rates = {LAW_LABELS.get(n, n): _rate(sr, controller=n, preset=p)
                     for n in spec.controllers}
            best = max(rates.items(), key=lambda kv: kv[1][0])
            out.append(f"- **{p}:** best {best[0]} ({_cell(*best[1])} %); "
                       + ", ".join(f"{k} {100 * a / b:.0f} %" for k, (a, b) in rates.items()
                                   if b) + ".")
    if "drive" in rows:
        dr = rows["drive"]
        spec = parse_spec(results["drive"]["spec"])
        for name in spec.controllers:
            by_d = [(d, _rate(dr, controller=name, actuator_delay=repr(float(d))))
                    for d in spec.grid["actuator_delay"]]
            first_bad = next((d for d, (k, n) in by_d if n and k / n < 0.5), None)
            if first_bad is not None:
                out.append(f"- **{LAW_LABELS.get(name, name)}** with dead time: below 50 % from "
                           f"{first_bad * 1e3:g} ms on.")
    return out


@interruptible("robustness")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies robustness [--out docs]`` (``make robustness``)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--out", default="docs")
    ap.add_argument("--samples", type=int, default=None,
                    help="true strings per cell of the Monte Carlo atlases")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--only", nargs="*", default=None,
                    help="atlases to run (default: all); the others' figures and the doc are made "
                         "from their stored results (--only alone: no runs)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    base = out / "robustness"
    specs = {"nominal": _spec("nominal", None)}
    for s in (1, 2, 3):
        specs[f"uncertainty_{s}x"] = _spec("uncertainty", args.samples, name=f"uncertainty_{s}x",
                                           uncertainty={"bounds_scale": float(s)})
    specs["strings"] = _spec("strings", None)
    specs["drive"] = _spec("drive", args.samples)
    results, rows = {}, {}
    for name, spec in specs.items():
        folder = base / name
        if args.only is None or name in args.only:
            print(f"[robustness] {name}: {len(spec.runs())} runs", file=sys.stderr)
            run_atlas(spec, folder, args.workers)
        if (folder / "atlas.csv").exists():
            make_figures(spec, folder)  # from the stored rows when the atlas was not run now
        if (folder / "atlas.json").exists():
            results[name] = json.loads((folder / "atlas.json").read_text())
            rows[name] = read_rows(folder / "atlas.csv")
    cmd = "ros2 run drill_studies robustness" + (f" --samples {args.samples}" if args.samples
                                                 else "")
    # the wall time of the atlases themselves (a doc rewritten from stored results keeps theirs)
    wall = sum(float(r.get("wall_s", 0.0)) for r in results.values())
    print(write_doc(out, results, rows, wall, cmd))
    return 0


if __name__ == "__main__":
    sys.exit(main())
