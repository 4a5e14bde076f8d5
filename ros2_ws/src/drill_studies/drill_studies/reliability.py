"""Reliability study: ``ros2 run drill_studies reliability [--out docs] [--load] [--only NAME
...]``.

Runs every attack and fault of docs/reliability.md against the real nodes (as
processes, on this ROS domain, loopback only), each judged by what a user
would see: the exit codes, the bag and its integrity verdict, the plant's
counters and log. ``--load`` runs them again with one core kept busy
(``python3 -c "while True: pass"``). Writes ``reliability.md``,
``reliability.json`` and ``figures/reliability/reliability.png``.

The integration tests (tests/test_reliability.py) call the same attack
functions and assert their verdicts.
"""

import argparse
import json
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Callable

from drill_bringup import processes
from drill_tools.provenance import machine
from drill_plant.tool_main import interruptible, tool_description

from .attacks_graph import (duplicate_controller_refused, flood_from_inactive,
                            misbehaving_controller, parameter_changes, parameter_errors,
                            realtime_start_waits, second_plant_refused, tools_on_bad_input)
from .attacks_recording import (absurd_torque_saturates, divergence_fails_loudly,
                                lockstep_1khz_complete, recorder_killed, recorder_paused,
                                spoofed_commands, standalone_recorder_doctor)
from .lossy_link import LOSS_PROBABILITIES, lossy_link, lossy_link_profile, netns_unavailable  # noqa: F401
from .reliability_rig import LOCKSTEP_SHORT, Outcome  # noqa: F401 - LOCKSTEP_SHORT: the study's scenario

#: the prose of the study's design section (a template beside the generator)
INTRO = (Path(__file__).resolve().parent / "templates" / "reliability_intro.md").read_text()
LOSSY_LINK = (Path(__file__).resolve().parent / "templates"
              / "reliability_lossy_link.md").read_text().rstrip("\n")
GUARANTEES = (
    Path(__file__).resolve().parent / "templates" / "reliability_guarantees.md").read_text()


ATTACKS: dict[str, Callable[[Path], Outcome]] = {
    "lockstep_1khz_complete": lockstep_1khz_complete,
    "recorder_paused": recorder_paused,
    "recorder_killed": recorder_killed,
    "divergence_fails_loudly": divergence_fails_loudly,
    "absurd_torque_saturates": absurd_torque_saturates,
    "spoofed_commands": spoofed_commands,
    "standalone_recorder_doctor": standalone_recorder_doctor,
    "second_plant_refused": second_plant_refused,
    "duplicate_controller_refused": duplicate_controller_refused,
    "misbehaving_controller": misbehaving_controller,
    "flood_from_inactive": flood_from_inactive,
    "realtime_start_waits": realtime_start_waits,
    "parameter_errors": parameter_errors,
    "parameter_changes": parameter_changes,
    "tools_on_bad_input": tools_on_bad_input,
    "lossy_link": lossy_link,
}


def run_attack(name: str, work: Path) -> Outcome:
    """Run one attack in ``work/<name>``; an exception is an outcome too (not ok)."""
    folder = work / name
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    try:
        o = ATTACKS[name](folder)
    except Exception as exc:  # noqa: BLE001 - reported, never hidden
        o = Outcome("?", name, "", ok=False, observed=f"{type(exc).__name__}: {exc}"[:300])
    o.wall_s = time.monotonic() - t0
    return o


def _load_hog() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def write_figure(results: dict[str, list[Outcome]], path: Path) -> None:
    """The attacks' outcome figure (one bar per attack, by area)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [o.details.get("name", o.attack) for o in next(iter(results.values()))]
    fig, axes = plt.subplots(1, 2, figsize=(12, 6), sharey=True)
    for j, (label, outs) in enumerate(results.items()):
        ys = [i + 0.4 * (j - 0.5 * (len(results) - 1)) for i in range(len(outs))]
        frac = [o.states_recorded / o.states_expected if o.states_recorded is not None
                and o.states_expected else float("nan") for o in outs]
        colors = ["tab:green" if o.ok else "tab:red" for o in outs]
        kw = dict(height=0.38, color=colors, alpha=0.45 + 0.45 * j, edgecolor="black", label=label)
        axes[0].barh(ys, frac, **kw)
        axes[1].barh(ys, [o.exit_code or 0 for o in outs], **kw)
        for y, o in zip(ys, outs):
            if o.fallback_steps is not None:
                axes[1].text((o.exit_code or 0) + 0.05, y, f"fallback steps: {o.fallback_steps}",
                             va="center", fontsize=7)
    axes[0].set_yticks(range(len(names)), names)
    axes[0].invert_yaxis()
    axes[0].set_xlabel("states recorded / expected (attacks that record)")
    axes[0].set_xlim(0, 1.05)
    axes[1].set_xlabel(
        "exit code of the process that must say so (0: success); green: as required, red: not")
    axes[1].set_xlim(0, 4)
    axes[0].legend(loc="lower left", fontsize=8)
    fig.suptitle("Reliability study: every attack (lighter: quiet machine, darker: one core busy)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_loss_figure(o: Outcome, path: Path) -> None:
    """The lossy-link figure: what the recorder kept against the loss."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = o.details["rows"]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    markers = {"lockstep": "o", "realtime": "s", "realtime 1 kHz": "^"}
    for mode in dict.fromkeys(r["mode"] for r in rows):
        rs = [r for r in rows if r["mode"] == mode]
        base = mode.removesuffix(", Fast DDS defaults")
        # the Fast DDS defaults (3 s heartbeats) dashed, beside the profile's solid lines
        kw = dict(marker=markers.get(base, "x"), label=mode, linestyle="--" if base != mode
                  else "-")
        x = [100 * r["loss"] for r in rs]
        axes[0].plot(x, [(r.get("states") or 0) / r["states_expected"] for r in rs], **kw)
        axes[1].plot(x, [r.get("fallback_steps") or 0 for r in rs], **kw)
        axes[2].plot(x, [r.get("latency_p99_ms") for r in rs], **kw)
    axes[2].set_yscale("log")
    for ax, title in zip(axes, ("states recorded / expected", "steps in fallback",
                                "state -> answer p99 [ms]")):
        ax.set_xlabel("UDP packets dropped [%]")
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _hostile_section(hostile: list[dict] | None) -> list[str]:
    """Counts by area of the hostile-input study (drill_studies.hostile), as last run."""
    if not hostile:
        return []
    total, held = sum(r["cases"] for r in hostile), sum(r["held"] for r in hostile)
    lines = [f"## Hostile input: {held} of {total} refused as required", "",
             "Files, flags, requests and bags a careless or malicious user hands the tools (`ros2 "
             "run drill_studies hostile`, every case in docs/hostile_input.md and in "
             "`tests/test_hostile.py`): each must give the documented exit code and a one-line "
             "reason, no traceback, within 60 s.", "",
             "| area | cases | refused as required | not |", "|---|---:|---:|---|"]
    lines += [f"| {r['area']} | {r['cases']} | {r['held']} | {', '.join(r['failed']) or '-'} |"
              for r in hostile]
    return lines + [""]


def write_doc(results: dict[str, list[Outcome]], out: Path, command: str, mach: dict,
              hostile: list[dict] | None = None) -> Path:
    """Write reliability.md from the outcomes (and the hostile-input table)."""
    lines = INTRO.format(command=command, cpu=mach["cpu"], cores=mach["cores"],
                         date=mach["date"], rclpy=mach["versions"].get("ros-rclpy")).split("\n")
    lines += _hostile_section(hostile)
    for label, outs in results.items():
        n_ok = sum(o.ok for o in outs)
        lines += [f"## {label}: {n_ok} of {len(outs)} as required", "",
                  "| item | attack | required | as required | states recorded / expected | "
                  "fallback steps | exit code | observed | wall [s] | run at |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for o in outs:
            rec = f"{'-' if o.states_recorded is None else o.states_recorded}" + \
                (f" / {o.states_expected}" if o.states_expected else "")
            lines.append(f"| {o.item} | {o.attack} | {o.expected} | {'yes' if o.ok else '**NO**'} "
                         f"| {rec} | {'-' if o.fallback_steps is None else o.fallback_steps} | "
                         f"{'-' if o.exit_code is None else o.exit_code} | "
                         f"{o.observed.replace('|', '/')} | {o.wall_s:.1f} | "
                         f"{o.details.get('ran', '')} |")
        lines.append("")
        for o in outs:
            if o.details.get("rows"):
                lines += LOSSY_LINK.format(
                    label=label, figure="loaded" if "busy" in label else "quiet").split("\n")
                for r in o.details["rows"]:
                    mode = r["mode"] if r.get("judged", True) else f"*{r['mode']}*"
                    lines.append(f"| {mode} | {r['loss']:.1%} | {r.get('udp_datagrams', '-')} / "
                                 f"{r['dropped_packets']} | {r.get('states')} / "
                                 f"{r.get('states_expected')} | {r.get('complete')} | "
                                 f"{r.get('identical_to_clean', '-')} | {r.get('timeouts')} | "
                                 f"{r.get('fallback_steps')} | "
                                 f"{r.get('latency_p99_ms', float('nan')):.1f} / "
                                 f"{r.get('latency_max_ms', float('nan')):.1f} | {r['exit_code']} "
                                 f"| {r['wall_s']:.0f} |")
                lines.append("")
    lines += [GUARANTEES, ""]
    path = out / "reliability.md"
    path.write_text("\n".join(lines))
    return path




@interruptible("reliability", "its nodes are stopped")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies reliability [--render]``: run the attacks, write the page."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--out", default="docs", help="folder for reliability.md/.json and figures/")
    ap.add_argument("--work", default=None,
                    help="folder for the runs' bags and logs (default: a temp folder)")
    ap.add_argument("--load", action="store_true",
                    help="run every attack again with one core kept busy")
    ap.add_argument("--only", nargs="*", default=None, choices=sorted(ATTACKS),
                    help="run only these attacks")
    ap.add_argument("--render", action="store_true",
                    help="only write the doc and figures again from OUT/reliability.json "
                         "(no runs)")
    ap.add_argument("--hostile-only", action="store_true",
                    help="run only the hostile-input study; the attacks keep their results in "
                         "OUT/reliability.json")
    args = ap.parse_args(argv)
    import tempfile
    if args.render or args.hostile_only:
        data = json.loads((Path(args.out) / "reliability.json").read_text())
        if args.hostile_only:
            data["hostile"] = _run_hostile()
            (Path(args.out) / "reliability.json").write_text(json.dumps(data, indent=1))
        results = {k: [Outcome(**d) for d in v] for k, v in data["results"].items()}
        command = data.get("command", "ros2 run drill_studies reliability")
        _write_outputs(results, Path(args.out), data["machine"], command,
                       data.get("hostile"))
        return 0 if all(o.ok for outs in results.values() for o in outs) else 1
    out = Path(args.out)
    work = Path(args.work or tempfile.mkdtemp(prefix="drill_reliability_"))
    names = args.only or list(ATTACKS)
    results: dict[str, list[Outcome]] = {}
    for label, loaded in [("quiet machine", False)] + ([("one core busy", True)] if args.load
                                                       else []):
        hog = _load_hog() if loaded else None
        outs = []
        try:
            for name in names:
                o = run_attack(name, work / ("loaded" if loaded else "quiet"))
                o.details["name"] = name
                o.details["ran"] = time.strftime("%Y-%m-%d %H:%M")
                outs.append(o)
                print(f"[{label}] {name}: {'ok' if o.ok else 'NOT AS REQUIRED'} ({o.wall_s:.1f} "
                      f"s) {o.observed}", flush=True)
        finally:
            if hog is not None:
                processes.stop(hog)
        results[label] = outs
    mach = machine()
    out.mkdir(parents=True, exist_ok=True)
    previous = out / "reliability.json"
    if args.only and previous.exists():
        # rerun of some attacks: the others keep their last results (their rows say when they ran)
        old = json.loads(previous.read_text())["results"]
        for label, outs in old.items():
            fresh = {o.details["name"]: o for o in results.get(label, [])}
            results[label] = [fresh.get(d["details"].get("name"), Outcome(**d)) for d in outs] + \
                [o for n, o in fresh.items() if n not in {d["details"].get("name") for d in outs}]
    command = "ros2 run drill_studies reliability" + (" --load" if args.load else "")
    hostile = _run_hostile()
    (out / "reliability.json").write_text(json.dumps(
        {"machine": mach, "command": command, "results": {
            k: [asdict(o) for o in v] for k, v in results.items()}, "hostile": hostile}, indent=1))
    _write_outputs(results, out, mach, command, hostile)
    return 0 if all(o.ok for outs in results.values() for o in outs) else 1


def _run_hostile() -> list[dict]:
    import tempfile
    from . import hostile
    with tempfile.TemporaryDirectory(prefix="drill_hostile_") as tmp:
        outcomes = hostile.run_all(hostile.CASES, Path(tmp), progress=True)
    return hostile.area_counts(outcomes)


def _write_outputs(results: dict[str, list[Outcome]], out: Path, mach: dict, command: str,
                   hostile: list[dict] | None = None) -> None:
    write_figure(results, out / "figures" / "reliability" / "reliability.png")
    for label, outs in results.items():
        for o in outs:
            if o.details.get("rows"):
                write_loss_figure(o, out / "figures" / "reliability" /
                                  f"lossy_link_{'loaded' if 'busy' in label else 'quiet'}.png")
    print(write_doc(results, out, command, mach, hostile))


if __name__ == "__main__":
    sys.exit(main())
