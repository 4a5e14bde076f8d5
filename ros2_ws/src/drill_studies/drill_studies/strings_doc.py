"""Writes docs/strings.md: field strings from geometry, checked against wave theory, with
controllers on them.

``ros2 run drill_studies strings_doc [--out docs]`` (part of ``make figures``; about a minute).
Every number in the page is computed here from the shipped strings, the analytic formulas of
:mod:`drill_plant.strings` and the studies of :mod:`drill_studies.field_strings`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from drill_plant.strings import STRING_DIR, lump, load_string, spec_from_dict
from drill_plant.torsional_modes import natural_frequencies, two_section_frequencies
from drill_plant.tool_main import interruptible, tool_description

PIPE = {"kind": "drill_pipe", "outer_diameter": 0.127, "inner_diameter": 0.1086}
COLLAR = {"kind": "collar", "length": 200.0, "outer_diameter": 0.1715, "inner_diameter": 0.0714}
ELEMENTS = (40.0, 20.0, 10.0, 5.0)
#: the prose of the model and validation sections, with this run's numbers as placeholders
MODEL_TEMPLATE = (Path(__file__).resolve().parent / "templates" / "strings_model.md").read_text()
#: the prose of the studies on field strings (wave arrival to the controllers on well_a)
FIELD_ATLAS_TEMPLATE = (Path(__file__).resolve().parent / "templates"
                        / "strings_field_atlas.md").read_text()
STUDIES_TEMPLATE = (Path(__file__).resolve().parent / "templates"
                    / "strings_studies.md").read_text()


def _spec(sections, element_length=10.0):
    return spec_from_dict({"name": "check", "top_drive": {"inertia": 2900.0}, "sections": sections,
                           "bit": {"radius": 0.108}, "element_length": element_length})


def convergence_rows(length: float = 3000.0,
                     elements=ELEMENTS) -> list[tuple[float, float, float]]:
    """(element length, relative error of f1, of f2) for a uniform pipe, fixed top, free bit."""
    spec = _spec([{**PIPE, "length": length}])
    c = spec.sections[0].wave_speed
    exact = np.array([1.0, 3.0]) * c / (4 * length)
    rows = []
    for el in elements:
        f = natural_frequencies(lump(spec.with_element_length(el)), "fixed", 2)
        rows.append((el, *(f / exact - 1)))
    return rows


def two_section_rows() -> list[dict]:
    """Two-section strings (pipe over collars): published, exact and lumped f1, f2."""
    published = {2: 0.265, 3: 0.195, 4: 0.155, 5: 0.130}
    rows = []
    for km, pub in published.items():
        spec = _spec([{**PIPE, "length": km * 1000.0 - 200.0}, COLLAR])
        exact = two_section_frequencies(*spec.sections, count=2)
        lumped = natural_frequencies(lump(spec), "fixed", 2)
        rows.append({"km": km, "published": pub, "exact": exact, "lumped": lumped})
    return rows


def _well_a_limit() -> float:
    from drill_plant.model import DrillStringModel
    from drill_plant.parameters import load_parameters
    return DrillStringModel.from_parameters(load_parameters("well_a")).max_stable_step()


def model_section(conv, describe) -> list[str]:
    """The model, the shipped strings and the validation against wave theory
    (``templates/strings_model.md`` with this run's numbers)."""
    strings = []
    for name in ("vertical_3km", "well_a", "drillpyze_well_a"):
        fixed = describe(load_string(name), "fixed", 3)
        free = describe(load_string(name), "free", 2)
        strings.append(f"| `{name}` | {fixed['length_m']:.0f} | {fixed['elements']} | "
                       f"{fixed['wave_speed_m_s']:.0f} | {fixed['travel_time_s']:.3f} | "
                       f"{' / '.join(f'{f:.4f}' for f in fixed['frequencies_hz'])} | "
                       f"{' / '.join(f'{f:.4f}' for f in free['frequencies_hz'])} |")
    two = [f"| {r['km']} | {r['published']:.3f} | {r['exact'][0]:.5f} | "
           f"{r['lumped'][0]:.5f} | {r['exact'][1]:.5f} | {r['lumped'][1]:.5f} |"
           for r in two_section_rows()]
    text = MODEL_TEMPLATE.format(
        step_limit_ms=_well_a_limit() * 1e3, string_rows="\n".join(strings),
        convergence_rows="\n".join(f"| {el:g} | {e1:+.2e} | {e2:+.2e} |" for el, e1, e2 in conv),
        two_section_rows="\n".join(two))
    return text.rstrip("\n").split("\n")


def soft_bullet(runs, periods, modes) -> str:
    """The SoftTorque reading of the well_a runs, with the same run at the wall's old 0.1 rad/s
    transition."""
    import math
    import tempfile

    from . import field_strings as fs
    ssi = runs["soft_torque"][1]["ssi_last_window"]
    tuned = ("its PI, tuned to f1 with Kp = 4 Z, gives the top drive about the pipe's impedance "
             "near the first mode, so the top absorbs that torsional wave instead of reflecting "
             "it")
    if ssi < 0.5:
        return f"- **SoftTorque** removes the stick-slip (index {ssi:.2f}): {tuned}."
    text = (STRING_DIR / "well_a.yaml").read_text()
    if "stribeck_speed: 1.0" not in text:
        raise ValueError(
            "well_a.yaml no longer states stribeck_speed: 1.0; the sharp-wall twin needs it")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "well_a_sharp_wall.yaml"
        path.write_text(text.replace("stribeck_speed: 1.0", "stribeck_speed: 0.1"))
        sharp = fs.controller_runs(str(path), 8.0, 120.0, laws=("soft_torque",))["soft_torque"][1]
    period = periods["soft_torque"]
    mode = "" if math.isnan(period) else (
        f" at period {period:.2f} s (1/f2 = {1 / modes[1]:.2f} s)")
    return (f"- **SoftTorque** keeps a stick-slip here (index {ssi:.2f}{mode}): {tuned}, and the "
            "oscillation left is another one. The wall's friction is what changes it: the same "
            "run with the wall's static excess decaying over 0.1 rad/s instead of the peers' 1 "
            f"rad/s ends at index {sharp['ssi_last_window']:.2f}. Friction that stays static up "
            "to 1 rad/s along 1 km of deviated hole is a second stick-slip source, away from the "
            "top drive.")


def study_sections(figdir: Path, plt, save) -> list[str]:
    """The studies on field strings: wave arrival, regularisation, stick-slip period, controllers.
    """
    import math
    import tempfile

    import yaml

    from drill_controller.model_inputs import string_quantities
    from drill_plant.parameters import load_parameters
    from drill_plant.plotting import speeds_axes
    from drill_plant.regularisation import regularisation_error

    from . import field_strings as fs
    # a speed step travelling down a uniform string
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "uniform.yaml"
        path.write_text(yaml.safe_dump({"name": "uniform_3km", "top_drive": {"inertia": 1e9},
                                        "bit": {"radius": 0.108},
                                        "sections": [{**PIPE, "length": 3000.0,
                                                      "shear_modulus": 79.3e9, "density": 7850.0}],
                                                      "element_length": 10.0}))
        arrival, t, bit = fs.speed_step_arrival(load_parameters(path), limit=2.5)
    l_over_c = 3000.0 / math.sqrt(79.3e9 / 7850.0)
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(t, bit, "r-", label="bit speed")
    ax.axvline(l_over_c, color="k", linestyle=":", label=f"L/c = {l_over_c:.3f} s")
    ax.axhline(1.0, color="grey", linewidth=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bit speed / top speed")
    ax.set_title("a 1 rad/s top-drive step on 3,000 m of pipe (10 m elements)", fontsize=9)
    ax.legend(fontsize=8)
    save(fig, figdir / "speed_step.png")
    from .peers_doc import peers_section
    peers = peers_section(figdir, plt, save, convergence_rows(2000.0, (5.0,))[0][1],
                          arrival / l_over_c - 1)
    residual, terms = fs.energy_residual("well_a")
    regularisation = []
    for eps in (0.2, 0.1, 0.05, 0.02, 0.01):
        rms, mx, creep = regularisation_error(eps)
        regularisation.append(f"| {eps:g} | {rms:.3f} / {mx:.3f} | {creep:.3f} |")
    # stick-slip period vs top-drive speed (Aarsnes & Shor)
    speeds = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0)
    rows = fs.stick_slip_period_rows("vertical_3km", speeds, duration=160.0)
    q = string_quantities(load_parameters("vertical_3km"))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot([r.top_speed for r in rows], [r.measured for r in rows], "o-",
            label="measured (bit speed spectrum)")
    ax.plot([r.top_speed for r in rows], [r.predicted for r in rows], "s--",
            label="(tau_s - tau_k) / (K Omega) + T1")
    ax.axhline(rows[0].fundamental, color="k", linestyle=":",
               label=f"T1 = {rows[0].fundamental:.2f} s")
    ax.set_xlabel("top-drive speed [rad/s]")
    ax.set_ylabel("stick-slip period [s]")
    ax.set_title("vertical_3km under a stiff speed PI", fontsize=9)
    ax.legend(fontsize=8)
    save(fig, figdir / "stick_slip_period.png")
    period_rows = []
    for r in rows:
        m = "none" if math.isnan(r.measured) else f"{r.measured:.2f}"
        ratio = "" if math.isnan(r.measured) else f"{r.measured / r.predicted:.2f}"
        period_rows.append(
            f"| {r.top_speed:g} | {m} | {r.predicted:.2f} | {ratio} | {r.stuck_fraction:.2f} |")
    # every controller on well_a
    runs = fs.controller_runs("well_a", target_speed=8.0, duration=120.0)
    from drill_plant.torsional_modes import natural_frequencies as nf
    modes = nf(lump(load_string("well_a")), "fixed", 4)
    periods = {}
    controller_rows = []
    k1_ratio = string_quantities(load_parameters("well_a"))["pipe_stiffness"] / load_parameters(
        "liu").pipe_stiffness
    for law, (run, m) in runs.items():
        last = run.time >= run.time[-1] - 20.0
        stuck = float((run.phase[last] == 0).mean())
        late = run.time >= run.time[-1] - 60.0
        period, _ = fs.stick_slip_period(run.time[late], run.bit_speed[late], run.phase[late])
        periods[law] = period
        if math.isnan(period):
            near = "-"
        else:
            k = int(np.argmin(np.abs(1.0 / modes - period)))
            near = f"f{k + 1} (1/f{k + 1} = {1.0 / modes[k]:.2f} s)"
        controller_rows.append(f"| {law} | {m['ssi_last_window']:.2f} | {stuck:.2f} | "
                               f"{m['bit_speed_mean_last_window']:.2f} / "
                               f"{m['table_speed_mean_last_window']:.2f} | "
                               f"{m['torque_mean_last_window'] / 1e3:.2f} | "
                               f"{'none' if math.isnan(period) else f'{period:.2f}'} | {near} |")
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 4.2), sharex=True)
        speeds_axes(a1, run.time, run.table_speed, run.bit_speed,
                    f"{law} on well_a, target 8 rad/s")
        a2.plot(run.time, run.applied_torque / 1e3, "b-", linewidth=0.8)
        a2.set_ylabel("torque [kN m]")
        a2.set_xlabel("time [s]")
        a2.grid(True, alpha=0.3)
        save(fig, figdir / f"well_a_{law}.png")
    calm = [law for law, (_r, m) in runs.items() if m["ssi_last_window"] < 0.5]
    z = runs["z_torque"][1]["ssi_last_window"]
    z_reading = (f"{z:.2f}" + (f", bit-speed period {periods['z_torque']:.2f} s."
                               if not math.isnan(periods["z_torque"])
                               else ", no sustained stick-slip.")
                 + (" On bottom at 100 kN the stick-slip is driven at the bit by the bit-rock "
                    "law's velocity weakening (Eq. (2)), not by the wall; the off-bottom case of "
                    "\"Against the peers\", where only the wall sticks, is the one it is "
                    "published for." if z >= 0.5 else ""))
    text = STUDIES_TEMPLATE.format(
        arrival=arrival, l_over_c=l_over_c, arrival_error=arrival / l_over_c - 1,
        work_in_kj=terms["work_in"] / 1e3, stored_kj=terms["stored"] / 1e3,
        viscous_kj=terms["viscous"] / 1e3, friction_kj=terms["friction"] / 1e3,
        residual=residual, regularisation_rows="\n".join(regularisation),
        stiffness=fs.string_stiffness(load_parameters("vertical_3km")),
        fundamental=1 / q["first_frequency"], period_rows="\n".join(period_rows),
        controller_rows="\n".join(controller_rows), calm=", ".join(calm) if calm else "none",
        soft_torque=soft_bullet(runs, periods, modes), stiff_period=periods["stiff_pi"],
        t1=1 / modes[0], smc3_period=periods["smc3"], t2=1 / modes[1], k1_ratio=k1_ratio,
        z_torque=z_reading,
        controller_figures="\n\n".join(f"![{law} on well_a](figures/strings/well_a_{law}.png)"
                                        for law in runs))
    L = text.split("\n")
    L += peers
    L += field_atlas_section(figdir, plt, save)
    return L


def field_atlas_section(figdir: Path, plt, save, workers: int | None = None) -> list[str]:
    """The ``field`` atlas (estimate error x target speed on well_a) through Dask; its table and
    figure."""
    from .atlas import run_atlas
    from .atlas_table import read_rows, settled_count
    from .atlas_spec import load_spec
    spec = load_spec("field")
    folder = figdir.parent.parent / "strings" / "atlas_field"
    result = run_atlas(spec, folder, workers, progress=False)
    rows = read_rows(folder / "atlas.csv")
    errors, speeds = spec.grid["estimate_error"], spec.grid["target_speed"]
    fig, axes = plt.subplots(1, len(speeds), figsize=(3.2 * len(speeds), 3.2), sharey=True)
    calm, table = {}, []
    for name in spec.controllers:
        cells = []
        for e in errors:
            ok, n = settled_count(rows, controller=name, estimate_error=e)
            mine = [r for r in rows if r["controller"] == name and float(r["estimate_error"]) == e]
            quiet = sum(float(r["ssi_last_window"]) < 0.5 for r in mine)
            calm[(name, e)] = quiet
            cells.append(f"{quiet}/{n} calm, {ok} settled")
        table.append(f"| {name} | " + " | ".join(cells) + " |")
    for ax, w in zip(np.atleast_1d(axes), speeds):
        for name in spec.controllers:
            ssi = [float(next(r["ssi_last_window"] for r in rows if r["controller"] == name
                              and float(r["estimate_error"]) == e
                              and float(r["target_speed"]) == w)) for e in errors]
            ax.plot([100 * e for e in errors], ssi, "o-", label=name)
        ax.set_yscale("log")
        ax.set_title(f"target {w:g} rad/s", fontsize=9)
        ax.set_xlabel("estimate error [%]")
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("stick-slip index, last 20 s")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    save(fig, figdir / "atlas_field_ssi.png")
    def calm_at(w, exact_only):
        return [name for name in spec.controllers
                if any(float(r["ssi_last_window"]) < 0.5 for r in rows if r["controller"] == name
                       and float(r["target_speed"]) == w
                       and (not exact_only or float(r["estimate_error"]) == 0.0))]
    text = FIELD_ATLAS_TEMPLATE.format(
        wall=result["wall_s"],
        header="| controller | " + " | ".join(f"error {e:+.0%}" for e in errors) + " |",
        separator="|---|" + "---|" * len(errors), rows="\n".join(table),
        calm_exact="; ".join(f"{w:g} rad/s: {', '.join(calm_at(w, True)) or 'none'}"
                             for w in speeds),
        calm_some="; ".join(f"{w:g} rad/s: {', '.join(calm_at(w, False)) or 'none'}"
                            for w in speeds),
        settled=settled_count(rows)[0], runs=len(rows))
    return text.split("\n")



def write(out: Path) -> Path:
    """Write strings.md and its figures; return its path."""
    from drill_plant.modes import describe, plot_shapes
    from drill_plant.plotting import plt, save
    figdir = out / "figures" / "strings"
    figdir.mkdir(parents=True, exist_ok=True)
    conv = convergence_rows()
    fig, ax = plt.subplots(figsize=(5, 3.5))
    els = [r[0] for r in conv]
    ax.loglog(els, [abs(r[1]) for r in conv], "o-", label="f1")
    ax.loglog(els, [abs(r[2]) for r in conv], "s-", label="f2")
    ax.loglog(els, [abs(conv[0][2]) * (e / els[0]) ** 2 for e in els], "k:", label="slope 2")
    ax.set_xlabel("element length [m]")
    ax.set_ylabel("|relative error| vs (2k-1)c/4L")
    ax.set_title("3,000 m of 5 in pipe, fixed top, free bit")
    ax.legend()
    save(fig, figdir / "convergence.png")
    for name in ("vertical_3km", "well_a"):
        plot_shapes(load_string(name), "fixed", 4, str(figdir / f"{name}_modes.png"))
    L = model_section(conv, describe)
    L += study_sections(figdir, plt, save)
    path = out / "strings.md"
    path.write_text("\n".join(L) + "\n")
    return path


@interruptible("strings_doc")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies strings_doc [--out docs]``."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--out", default="docs")
    args = ap.parse_args(argv)
    print(write(Path(args.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
