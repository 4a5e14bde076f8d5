"""docs/sensing.md from the rows of the sensing study (:mod:`drill_studies.sensing_study`)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from drill_plant.plotting import plt, save
from drill_tools.provenance import git_revision, machine

from .sensing_study import CASES, LAWS

#: the page's prose; its tables and numbers are format fields
TEMPLATE = (Path(__file__).resolve().parent / "templates" / "sensing.md").read_text()
GRAPH_TEMPLATE = (Path(__file__).resolve().parent / "templates"
                  / "sensing_graph.md").read_text().rstrip("\n") + "\n"
GRAPH_RUNS_TEMPLATE = (Path(__file__).resolve().parent / "templates"
                       / "sensing_graph_runs.md").read_text()
NAMES = {"smc1": "SMC-I", "smc2": "SMC-II", "smc3": "SMC-III", "soft_torque": "SoftTorque",
         "stiff_pi": "stiff PI", "z_torque": "Z-Torque"}


def _nominal(rows, law, case):
    return next((r for r in rows if r["law"] == law and r["case"] == case and r["bounds"] == 0.0
                 and not r["sensors"]), None)


def _cell(r) -> str:
    if r is None:
        return "-"
    return (f"yes, {r['settling_time']:.0f} s" if r["settled"]
            else f"**no**, SSI {r['ssi_last_window']:.2f}")


def figure(out: Path, rows) -> str:
    """The figure of the bit-speed estimate per sensing mode; its path relative to the page."""
    shown = [c for c in ("surface", "mud-pulse 3 bit/s", "wired pipe")]
    fig, axes = plt.subplots(len(shown), 1, figsize=(8, 7), sharex=True)
    for ax, case in zip(axes, shown):
        r = _nominal(rows, "smc3", case)
        tr = r["trace"]
        ax.plot(tr["time"], tr["bit_speed"], color="black", lw=0.8, label="bit speed (truth)")
        ax.plot(tr["time"], tr["estimate"], color="tab:red", lw=0.8, label="estimate")
        ax.set(ylabel="[rad/s]", title=f"SMC-III on the {case} estimate")
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    save(fig, out / "sensing" / "sensing_estimates.png")
    return "sensing/sensing_estimates.png"


def write_doc(out: Path, rows: list[dict[str, Any]], speed: dict[str, Any], wall: float,
              command: str, graph: list[dict[str, Any]] | None = None) -> Path:
    """Write sensing.md from the study's rows, the atlas speed and the graph runs."""
    labels = [c[0] for c in CASES]
    fig = figure(out, rows)
    estimate = []
    for label in labels[1:]:
        r = _nominal(rows, "smc3", label)
        estimate.append(f"| {label} | {r['rms_stick_slip']:.3f} | {r['rms_steady']:.4f} | "
                        f"{r['converged_at']:.1f} | {r['frames']} |")
    settle = [f"| {NAMES[law]} | " + " | ".join(_cell(_nominal(rows, law, c)) for c in labels)
              + " |" for law in LAWS]
    noise = "".join(f"\n| {', '.join(f'{k} {v:g}' for k, v in r['sensors'].items())} | "
                    f"{_cell(r)} |" for r in rows if r["law"] == "smc3" and r["sensors"])
    monte_carlo = []
    for law in ("smc3", "soft_torque"):
        for label in ("truth", "surface", "wired pipe"):
            cells = []
            for b in (1.0, 2.0):
                rs = [r for r in rows if r["law"] == law and r["case"] == label
                      and r["bounds"] == b]
                cells.append(f"{sum(r['settled'] for r in rs)}/{len(rs)}")
            monte_carlo.append(f"| {NAMES[law]} | {label} | {cells[0]} | {cells[1]} |")
    speed_rows = [f"| {mode}, first chunk / next chunk | {speed[mode]['first_chunk']:,.0f} / "
                  f"{speed[mode]['next_chunk']:,.0f} | "
                  f"{speed[mode]['first_chunk'] / speed['full_state']:.2f} |"
                  for mode in ("surface", "mud_pulse", "wired_pipe")]
    speed_rows.append("| surface, run by run through the sampled loop (the observer node's path) "
                      f"| {speed['run_by_run_surface']:,.0f} | "
                      f"{speed['run_by_run_surface'] / speed['full_state']:.4f} |")
    m = machine()
    rest = findings(rows) + [""] + graph_section(out, graph) + [
        f"Made by `{command}` in {wall:.0f} s on {m['cpu']} ({m['cores']} cores), revision "
        f"{git_revision()[:12]}."]
    text = TEMPLATE.format(
        estimate_rows="\n".join(estimate), figure=fig,
        settle_header="| law | " + " | ".join(labels) + " |",
        settle_separator="|---|" + "---|" * len(labels), settle_rows="\n".join(settle),
        surface_default=_cell(_nominal(rows, "smc3", "surface")), noise_rows=noise,
        monte_carlo_rows="\n".join(monte_carlo), runs=speed["runs"],
        full_state=speed["full_state"], speed_rows="\n".join(speed_rows),
        against_target=_against_target(speed), rest="\n".join(rest))
    path = out / "sensing.md"
    path.write_text(text)
    return path


def graph_figure(out: Path, row: dict[str, Any]) -> str:
    """The figure of a graph run's estimate against the truth; its path relative to the page."""
    from drill_tools.figures import EstimateTrace, plot_estimate
    tr = row["trace"]
    plot_estimate(EstimateTrace(np.asarray(tr["time"]), np.asarray(tr["bit_speed"]),
                                np.asarray(tr["estimate"]), frames=list(
                                    zip(tr["frame_sample"], tr["frame_time"], tr["frame_value"]))),
                  out / "sensing" / "sensing_graph.png",
                  f"{row['scenario']} through the graph (from its bag)")
    return "sensing/sensing_graph.png"


def graph_section(out: Path, graph: list[dict[str, Any]] | None) -> list[str]:
    """Section 6 of sensing.md: the sensing chain through the graph
    (``templates/sensing_graph.md``, ``templates/sensing_graph_runs.md``)."""
    lines = GRAPH_TEMPLATE.split("\n")
    if not graph:
        return lines + ["(Not run by this invocation: `--no-graph`.)", ""]
    rows = []
    for r in graph:
        m = r["metrics"]
        settled = (f"yes, {m['settling_time']:.0f} s" if m.get("settling_time") is not None
                   else f"**no**, SSI {m['ssi_last_window']:.2f}")
        rows.append(f"| `{r['scenario']}` | {r['wall']:.0f} | {r['bit_speed_diff']:.1e} | "
                    f"{r['estimate_diff']:.1e} | {r['frames']} | {r['min_delay']:.3f} / "
                    f"{r['transit']:.3f} / {r['latency']:.3f} | {r['min_spacing']:.3f} / "
                    f"{r['frame_time']:.4f} | {r['faults']} | {settled} |")
    counts = ", ".join(f"{n:,} on `{t}`" for t, n in graph[0]["counts"].items())
    return lines + GRAPH_RUNS_TEMPLATE.format(
        rows="\n".join(rows), scenario=graph[0]["scenario"], counts=counts,
        figure=graph_figure(out, graph[0])).split("\n")


def _against_target(speed: dict[str, Any], target: float = 5000.0) -> str:
    """Each sensing mode's first and next chunk against the atlas speed target, in words."""
    def verdict(v: float) -> str:
        return "meets it" if v >= target else "is below it"
    out = []
    for mode in ("surface", "mud_pulse", "wired_pipe"):
        first, then = speed[mode]["first_chunk"], speed[mode]["next_chunk"]
        text = f"{mode} {verdict(first)} on a cell's first chunk"
        if (first >= target) != (then >= target):
            text += f" and {verdict(then)} on the next"
        out.append(text)
    return "; ".join(out)


def findings(rows) -> list[str]:
    """The study's findings, one bullet each, from its rows."""
    out = []
    s = {c[0]: _nominal(rows, "smc3", c[0]) for c in CASES}
    surf, mud, wired = s["surface"], s["mud-pulse 3 bit/s"], s["wired pipe"]
    if surf["rms_steady"] < 0.1 and surf["rms_stick_slip"] > 0.3:
        out.append("- **From the surface alone the bit is found in steady drilling, not in "
                   f"stick-slip.** The observer's bit-speed error is {surf['rms_steady']:.3f} "
                   f"rad/s RMS once drilling is steady, {surf['rms_stick_slip']:.2f} rad/s in the "
                   "stick-slip before switch-on: the bit's torque jumps at every stick and slip, "
                   "and what reaches the table of them has passed the string's low-pass chain; a "
                   "random-walk bit torque cannot follow them.")
    else:
        out.append(f"- From the surface alone: bit-speed RMS error {surf['rms_steady']:.3f} rad/s "
                   f"in steady drilling, {surf['rms_stick_slip']:.2f} rad/s in stick-slip.")
    if abs(mud["rms_stick_slip"] - surf["rms_stick_slip"]) < 0.05 * surf["rms_stick_slip"]:
        out.append("- **Mud pulse adds next to nothing to control.** A bit-speed value arrives "
                   f"{2.5 + 100 / 3:.0f} s after its sample at 3 bit/s, longer than a stick-slip "
                   "period (about 4-5 s) and than the switch-on transient; the estimate with mud "
                   f"pulse is the surface estimate (RMS in stick-slip {mud['rms_stick_slip']:.2f} "
                   f"against {surf['rms_stick_slip']:.2f} rad/s).")
    else:
        out.append(f"- Mud pulse at 3 bit/s: RMS in stick-slip {mud['rms_stick_slip']:.2f} rad/s "
                   f"against {surf['rms_stick_slip']:.2f} from the surface alone.")
    out.append("- Wired pipe, a frame every control period 10 ms late: RMS error "
               f"{wired['rms_stick_slip']:.3f} rad/s in stick-slip, {wired['rms_steady']:.4f} "
               "steady.")
    lat = [(label, s[label])
           for label in ("wired pipe", "wired pipe, 0.1 s latency", "wired pipe, 1 s latency",
                                           "mud-pulse 12 bit/s", "mud-pulse 12 bit/s, 6,000 m")]
    out.append("- **Latency** (SMC-III): " + "; ".join(
        f"{label}: bit-speed RMS error {r['rms_stick_slip']:.3f} rad/s in stick-slip, {_cell(r)}"
        for label, r in lat)
        + ". A frame older than the stick-slip's own time scale (a period of about 4-5 s, the "
          "slip phase about 1 s) tells the filter where the bit was, not where it is: the "
          "estimate is as good as the surface's.")
    from .atlas_table import wilson
    for b in (1.0, 2.0):
        parts = []
        for label in ("truth", "surface"):
            rs = [r for r in rows if r["law"] == "smc3" and r["case"] == label
                  and r["bounds"] == b]
            k = sum(r["settled"] for r in rs)
            lo, hi = wilson(k, len(rs))
            parts.append(f"{k}/{len(rs)} on the {label} ({100 * lo:.0f}-{100 * hi:.0f} %)")
        out.append(f"- Monte Carlo {b:g}x, SMC-III: settled " + ", ".join(parts) + "; with this "
                   "few strings the intervals say how much a difference means.")
    for law in ("smc1", "smc2", "smc3"):
        t, f = _nominal(rows, law, "truth"), _nominal(rows, law, "surface")
        out.append(
            f"- **{NAMES[law]}**: on the truth {_cell(t)}; on the surface estimate {_cell(f)}.")
    return out
