"""The scorecard's page: ``scorecard.md``, ``scorecard.json`` and two figures, from the scores."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from drill_plant.plotting import plt, save
from drill_tools.provenance import git_revision, machine

#: the page's prose; the tables and numbers are format fields
TEMPLATE = (Path(__file__).resolve().parent / "templates" / "scorecard.md").read_text()
LABELS = {"smc3": "SMC-III", "soft_torque": "SoftTorque", "z_torque": "Z-Torque",
          "stiff_pi": "stiff PI"}


def _label(name: str, under_test: str) -> str:
    return f"**{name} (under test)**" if name == under_test else LABELS.get(name, name)


def _value(v: Any, scale: float, fmt: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v * scale, fmt)


def _settled(s: dict[str, Any]) -> str:
    if s["runs"] == 1:
        return "yes" if s["settled"] else "**no**"
    lo, hi = s["settled_interval"]
    return (f"{s['settled']}/{s['runs']} ({100 * s['settled'] / s['runs']:.0f} % "
            f"[{100 * lo:.0f}-{100 * hi:.0f}])")


def figures(out: Path, page: dict[str, Any], records: dict[str, dict[str, Any]]) -> list[str]:
    """Bit speed on the first item, settled share per item: the files written."""
    written = []
    first = next(iter(records), None)
    if first:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for name, rec in records[first].items():
            ax.plot(rec.time, rec.bit_speed, lw=1.6 if name == page["controller_under_test"]
                    else 0.8, label=LABELS.get(name, name))
        ax.set(xlabel="time [s]", ylabel="bit speed [rad/s]", title=f"{first}: bit speed")
        ax.legend(fontsize=8, ncol=3)
        save(fig, out / "scorecard_bit_speed.png")
        written.append("scorecard_bit_speed.png")
    items = list(page["items"])
    if items:
        names = list(page["items"][items[0]])
        fig, ax = plt.subplots(figsize=(8, 3.5))
        width = 0.8 / max(1, len(names))
        for j, name in enumerate(names):
            shares = [100 * s["settled"] / s["runs"] if (s := page["items"][i].get(name))
                      and s["runs"] else 0.0 for i in items]
            ax.bar([k + j * width for k in range(len(items))], shares, width,
                   label=LABELS.get(name, name))
        ax.set_xticks([k + 0.4 - width / 2 for k in range(len(items))], items)
        ax.set(ylabel="settled [%]", ylim=(0, 105), title="settled share per item")
        ax.legend(fontsize=8, ncol=3)
        save(fig, out / "scorecard_settled.png")
        written.append("scorecard_settled.png")
    return written


def write_page(out: Path, page: dict[str, Any], records: dict[str, dict[str, Any]],
               score_set) -> Path:
    """Write the page of one scorecard; return the markdown file."""
    from .scorecard import SCORES
    cut = page["controller_under_test"]
    files = figures(out, page, records)
    mode = ("a running node, through the graph (lockstep runs, recorded to "
            f"`bags/scorecard_{cut}_<time>/`), at its target {page['target_speed']:g} rad/s: only "
            f"the cells at that speed are run, the Monte Carlo with {page['external_samples']} "
            "samples per cell; the references offline on the same strings"
            if page["mode"] == "external" else "a control law, offline (the atlas's batches)")
    lines = []
    for item, scores in page["items"].items():
        lines += [f"## {item}", "", score_set.items[item]["what"], "",
                  "| controller | settled | " + " | ".join(h for _, h, _, _ in SCORES) + " |",
                  "|---|---|" + "---|" * len(SCORES)]
        for name, s in scores.items():
            lines.append(f"| {_label(name, cut)} | {_settled(s)} | "
                         + " | ".join(_value(s[k], scale, fmt) for k, _, scale,
                                      fmt in SCORES) + " |")
        lines.append("")
    for item, why in page.get("skipped", {}).items():
        lines += [f"## {item}", "", score_set.items[item]["what"], "", f"{why}.", ""]
    m = machine()
    text = TEMPLATE.format(
        cut=cut, set_version=page["set_version"], description=score_set.description, mode=mode,
        items="\n".join(lines), figures="".join(f"![{f}]({f})\n" for f in files),
        external=" --external" if page["mode"] == "external" else "", wall=page["wall_time_s"],
        cpu=m.get("cpu", "?"), cores=m.get("cores", "?"), revision=git_revision()[:12])
    md = out / "scorecard.md"
    md.write_text(text)
    (out / "scorecard.json").write_text(json.dumps(page, indent=1, sort_keys=False,
                                                   default=float) + "\n")
    return md
