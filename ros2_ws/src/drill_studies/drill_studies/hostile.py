"""Hostile input, as a careless or malicious user hands it to the tools: every case refused in one
line.

``ros2 run drill_studies hostile [--out docs/hostile_input.md] [--only AREA]``

Each case builds its input in a scratch folder (a file, a bag, a flag), runs one tool as a
user would (its installed executable, a process of its own), and checks what the user sees:
the exit code the tool documents, the reason in its message, no traceback, at most a few
lines, and within a time bound. The table it writes (counts by area, then every case) is
docs/hostile_input.md; ``tests/test_hostile.py`` runs every case as a test.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import yaml

from drill_bringup.processes import find_executable, node_env
from drill_plant.tool_main import interruptible, tool_description

#: longest a tool may take to refuse [s, wall] (ROS tools start a context; a busy machine is slow)
TIME_BOUND = 60.0
#: most lines a refusal may print (the reason, and at most a hint)
#: the page's prose; the tables and counts are format fields
TEMPLATE = (Path(__file__).resolve().parent / "templates" / "hostile_input.md").read_text()
MAX_LINES = 2


def _scenario(**change) -> dict:
    base = {"name": "hostile", "duration": 5.0, "control_period": 0.01,
            "controllers": {"smc3": {"law": "smc3"}},
            "timeline": [{"time": 0.0, "activate": "smc3"}]}
    return {**base, **change}


def _yaml(name: str, data) -> Callable[[Path], None]:
    return lambda d: (d / name).write_text(yaml.safe_dump(data) if not isinstance(data, str)
                                           else data)


def _bytes(name: str, data: bytes) -> Callable[[Path], None]:
    return lambda d: (d / name).write_bytes(data)


ALIAS_BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p,
    c in zip("abcdefgh", "bcdefghi")) + "description: *i\n"


def _bag(kind: str) -> Callable[[Path], None]:
    """A small bag of /drill/state (and RunStatus) as the recorder writes them, spoiled as ``kind``
    says."""
    def make(d: Path) -> None:
        from drill_tools.synthetic_bag import write_state_bag
        write_state_bag(d / "bag", [k * 0.01 for k in range(101)], bit_speed=lambda k: 1.0,
                        state_type="std_msgs/msg/String" if kind == "schema" else None,
                        data=b"\x00\x01\x00\x00\xff\xff\xff" if kind == "garbage" else None,
                        run_status={100: (3, "diverged at t = 1 s")} if kind == "failed" else {})
        if kind == "truncated":
            f = next((d / "bag").glob("*.mcap"))
            f.write_bytes(f.read_bytes()[:300])
    return make


@dataclass(frozen=True)
class Case:
    """One hostile input: what it is, the tool it is handed to, and what the user must see."""

    area: str
    attack: str
    package: str
    executable: str
    args: tuple[str, ...]
    says: str
    codes: tuple[int, ...] = (2,)
    setup: Callable[[Path], None] | None = field(default=None, compare=False)


CASES = [
    # -- files -------------------------------------------------------------------------------
    Case("files", "scenario file that is not UTF-8", "drill_bringup", "scenario", ("{d}/s.yaml",),
         "is not UTF-8 text", setup=_bytes("s.yaml", b"name: \xff\xfe\n")),
    Case("files", "broken YAML scenario", "drill_bringup", "scenario", ("{d}/s.yaml",),
         "s.yaml, line 2 column 1", setup=_yaml("s.yaml", "name: [unclosed\n")),
    Case("files", "YAML alias bomb in a scenario", "drill_bringup", "scenario", ("{d}/s.yaml",),
         "alias", setup=_yaml("s.yaml", ALIAS_BOMB)),
    Case("files", "controller params given as a list", "drill_bringup", "scenario",
         ("{d}/s.yaml",), "params must map parameter -> value",
         setup=_yaml("s.yaml", _scenario(controllers={"smc3": {"law": "smc3", "params": [0.3]}}))),
    Case("files", "unknown controller law", "drill_bringup", "scenario", ("{d}/s.yaml",), "smc9",
         setup=_yaml("s.yaml", _scenario(controllers={"smc3": {"law": "smc9"}}))),
    Case("files", "atlas spec that is not UTF-8", "drill_studies", "atlas",
         ("{d}/a.yaml", "--out", "{d}/out"), "is not UTF-8 text",
         setup=_bytes("a.yaml", b"controllers: [smc3]\nname: \xff\n")),
    Case("files", "YAML alias bomb in an atlas spec", "drill_studies", "atlas",
         ("{d}/a.yaml", "--out", "{d}/out"), "alias",
         setup=_yaml("a.yaml", "controllers: [smc3]\n" + ALIAS_BOMB)),
    Case("files", "string file that is not UTF-8", "drill_plant", "modes", ("{d}/w.yaml",),
         "is not UTF-8 text", setup=_bytes("w.yaml", b"name: \xff\n")),
    # -- timelines ---------------------------------------------------------------------------
    Case("timelines", "an event after the end of the run", "drill_bringup", "scenario",
         ("{d}/s.yaml",),
         "is not before the end of the run",
         setup=_yaml("s.yaml", _scenario(timeline=[{"time": 0.0, "activate": "smc3"},
                                                   {"time": 50.0, "weight_on_bit": 40000.0}]))),
    Case("timelines", "two activations at one instant", "drill_bringup", "scenario",
         ("{d}/s.yaml",),
         "two activate events at one control instant",
         setup=_yaml("s.yaml",
                     _scenario(controllers={"smc3": {"law": "smc3"}, "smc1": {"law": "smc1"}},
                                         timeline=[{"time": 0.0, "activate": "smc3"},
                                                   {"time": 1.0, "activate": "smc1"},
                                                   {"time": 1.0, "activate": "smc3"}]))),
    Case("timelines", "control period of 1 ns", "drill_bringup", "scenario", ("{d}/s.yaml",),
         "control_period 1e-09 s is below", setup=_yaml("s.yaml", _scenario(control_period=1e-9))),
    Case("timelines", "WOB step of 1e300 N", "drill_bringup", "scenario", ("{d}/s.yaml",),
         "above the limit 500000 N",
         setup=_yaml("s.yaml", _scenario(timeline=[{"time": 0.0, "activate": "smc3"},
                                                   {"time": 1.0, "weight_on_bit": 1e300}]))),
    # -- bounded work ------------------------------------------------------------------------
    Case("bounded work", "atlas grid of 10^7 cells", "drill_studies", "atlas",
         ("{d}/a.yaml", "--out", "{d}/out"),
         "an atlas has at most", setup=_yaml("a.yaml", {"controllers": ["smc3"], "grid": {
             "weight_on_bit": [float(w) for w in range(0, 400000, 40)],
             "target_speed": [round(0.01 * k, 2) for k in range(1000)]}})),
    Case("bounded work", "--samples 1000000000", "drill_studies", "atlas",
         ("uncertainty", "--samples", "1000000000", "--out", "{d}/out"),
         "uncertainty.samples must be an integer in"),
    Case("bounded work", "string lumped into 0.1 m elements", "drill_plant", "modes",
         ("vertical_3km", "--element-length", "0.1"),
         "element_length = 0.1 m is outside the plausible range"),
    Case("bounded work", "--element-length 1e-300", "drill_plant", "modes",
         ("vertical_3km", "--element-length", "1e-300"), "element_length = 1e-300 m is outside"),
    Case("bounded work", "a 3 km string in 1 m elements (3,000 bodies)", "drill_plant", "modes",
         ("vertical_3km", "--element-length", "1.0"),
         "makes 3000 elements of a 3000 m string; at most 2000"),
    # -- units and plausibility --------------------------------------------------------------
    Case("units", "atlas WOB of 1e300 N", "drill_studies", "atlas",
         ("{d}/a.yaml", "--out", "{d}/out"), "above the limit 500000 N",
         setup=_yaml("a.yaml", {"controllers": ["smc3"], "grid": {"weight_on_bit": [1e300]}})),
    Case("units", "atlas target speed of 1e300 rad/s", "drill_studies", "atlas",
         ("{d}/a.yaml", "--out", "{d}/out"), "must be within +-50 rad/s",
         setup=_yaml("a.yaml", {"controllers": ["smc3"], "grid": {"target_speed": [1e300]}})),
    Case("units", "pipe diameter in inches (5 for 0.127 m)", "drill_plant", "modes",
         ("{d}/w.yaml",),
         "outer_diameter = 5 m is outside the plausible range [0.02, 1] m",
         setup=lambda d: (d / "w.yaml").write_text(yaml.safe_dump({
             **_string(), "sections": [{**_string()["sections"][0], "outer_diameter": 5.0}]}))),
    Case("units", "mud denser than steel", "drill_plant", "modes", ("{d}/w.yaml",),
         "mud_density = 9000 kg/m^3 is outside the plausible range",
         setup=lambda d: (d / "w.yaml").write_text(yaml.safe_dump({
             **_string(),
             "side_friction": {**_string()["side_friction"], "mud_density": 9000.0}}))),
    # -- bags --------------------------------------------------------------------------------
    Case("bags", "report on a truncated bag", "drill_tools", "report", ("{d}/bag",), "bag_recover",
         (1,), setup=_bag("truncated")),
    Case("bags", "report on a bag whose state topic has another type", "drill_tools", "report",
         ("{d}/bag",), "holds std_msgs/msg/String", (1,), setup=_bag("schema")),
    Case("bags", "report on a failed run's bag", "drill_tools", "report",
         ("{d}/bag", "--out", "{d}/r",
                                                                            "--target-speed", "5"),
         "run failed: diverged at t = 1 s", (1,), setup=_bag("failed")),
    Case("bags", "replay of garbage CDR", "drill_tools", "replay", ("{d}/bag",), "does not decode",
         setup=_bag("garbage")),
    Case("bags", "replay of a bag whose state topic has another type", "drill_tools", "replay",
         ("{d}/bag",), "holds std_msgs/msg/String", setup=_bag("schema")),
    Case("bags", "replay --rate 1e-300", "drill_tools", "replay", ("{d}/bag", "--rate", "1e-300"),
         "--rate must be 0", setup=_bag("ok")),
    Case("bags", "replay --wait-subscribers 1 of topics the bag lacks", "drill_tools", "replay",
         ("{d}/bag", "--topics", "/clock", "--wait-subscribers", "1"), "no messages of ['/clock']",
         setup=_bag("ok")),
    Case("bags", "hil_regression on a bag without a scenario", "drill_bringup", "hil_regression",
         ("{d}/bag", "--controller", "smc3"), "holds no scenario", setup=_bag("ok")),
    # -- flags -------------------------------------------------------------------------------
    Case("flags", "live --port 70000", "drill_tools", "live", ("--port", "70000"),
         "--port must be in"),
    Case("flags", "live --max-rate nan", "drill_tools", "live", ("--max-rate", "nan"),
         "--max-rate must be"),
    Case("flags", "atlas --workers 0", "drill_studies", "atlas",
         ("nominal", "--out", "{d}/o", "--workers", "0"), "must be >= 1"),
    Case("flags", "atlas on an unreachable scheduler", "drill_studies", "atlas",
         ("nominal", "--out", "{d}/o", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout",
          "1"), "cannot reach the Dask scheduler"),
    Case("flags", "plant clock_mode given as a number", "drill_plant", "plant",
         ("--ros-args", "-p", "clock_mode:=3"), "parameter clock_mode must be a string"),
    Case("flags", "plant with an initial WOB of 1e300 N", "drill_plant", "plant",
         ("--ros-args", "-p", "initial_weight_on_bit:=1e300"), "above max_weight_on_bit"),
    Case("flags", "plant with a NaN publish rate", "drill_plant", "plant",
         ("--ros-args", "-p", "publish_rate:=.nan"), "publish_rate"),
    Case("flags", "plant pinned to a CPU the machine lacks", "drill_plant", "plant",
         ("--ros-args", "-p", "cpu_affinity:=64"), "parameter cpu_affinity: CPU(s) [64] not on"),
    # -- sensing -----------------------------------------------------------------------------
    Case("sensing", "SMC-III on the surface sensors alone", "drill_controller", "smc3",
         ("--ros-args", "-p", "input:=surface"),
         "law smc3 reads table_twist, pipe_speed, bit_speed"),
    Case("sensing", "a controller input that does not exist", "drill_controller", "soft_torque",
         ("--ros-args", "-p", "input:=psychic"), "parameter input must be one of"),
    Case("sensing", "negative sensor noise", "drill_plant", "plant",
         ("--ros-args", "-p", "sensors.speed_noise:=-0.1"), "sensors.speed_noise must be in"),
    Case("sensing", "an unknown telemetry link", "drill_plant", "telemetry",
         ("--ros-args", "-p", "telemetry.mode:=carrier_pigeon"), "telemetry.mode must be one of"),
    Case("sensing", "a 0-bit bit speed in the frame", "drill_plant", "telemetry",
         ("--ros-args", "-p", "telemetry.mode:=mud_pulse", "-p", "telemetry.bit_speed_bits:=0"),
         "bit_speed_bits must be 1-32"),
    Case("sensing", "an observer on a string file that does not exist", "drill_controller",
         "observer", ("--ros-args", "-p", "model_from:=/nonexistent/string.yaml"),
         "parameter model_from"),
    Case("sensing", "a scenario on a sensing mode that does not exist", "drill_bringup",
         "scenario",
         ("{d}/s.yaml",), "sensing mode must be one of", setup=_yaml("s.yaml", {
             "controllers": {"c": {"law": "constant"}},
             "timeline": [{"time": 0.0, "activate": "c"}],
             "sensing": {"mode": "psychic"}})),
]


def _string() -> dict:
    from drill_plant.strings import STRING_DIR
    return yaml.safe_load((STRING_DIR / "well_a.yaml").read_text())


@dataclass
class Outcome:
    """What one case gave: the exit code, the first lines of what it printed, whether it held."""

    case: Case
    code: int | None
    output: str
    wall: float
    problems: list[str]

    @property
    def held(self) -> bool:
        """The case was refused as it must be (no problem found)."""
        return not self.problems


def run_case(case: Case, work: Path) -> Outcome:
    """Build the case's input in ``work`` and hand it to its tool."""
    work.mkdir(parents=True, exist_ok=True)
    if case.setup is not None:
        case.setup(work)
    argv = [str(find_executable(case.package, case.executable)),
            *(a.replace("{d}", str(work)) for a in case.args)]
    t0 = time.monotonic()
    try:
        r = subprocess.run(argv, capture_output=True, text=True, env=node_env(),
                           timeout=TIME_BOUND, cwd=work)
        code, out = r.returncode, r.stderr.strip()
    except subprocess.TimeoutExpired as exc:
        code, out = None, (exc.stderr
                           or b"").decode(errors="replace") if isinstance(exc.stderr, bytes) \
            else (exc.stderr or "")
    wall = time.monotonic() - t0
    out = out.replace(str(work), "<case>")  # the scratch folder: the same text on every run
    problems = []
    if code is None:
        problems.append(f"no answer within {TIME_BOUND:g} s")
    elif code not in case.codes:
        problems.append(f"exit {code}, expected {case.codes}")
    if "Traceback" in out:
        problems.append("a traceback")
    lines = [ln for ln in out.splitlines() if ln.strip() and case.says not in ln] + \
        [ln for ln in out.splitlines() if case.says in ln][:1]
    if case.says not in out:
        problems.append(f"the reason ({case.says!r}) is not in what it printed")
    elif len(lines) > MAX_LINES:
        problems.append(f"{len(lines)} lines of output")
    return Outcome(case, code, out, wall, problems)


def run_all(cases: list[Case], work: Path, progress: bool = False,
            workers: int = 1) -> list[Outcome]:
    """Every case, each in its own folder of ``work``, in the order given.

    ``workers`` > 1 runs that many cases at once (each is one short process that refuses its input;
    none starts a long-lived node), for a quicker check; the study's walls are taken one at a time.
    """
    def one(i: int) -> Outcome:
        outcome = run_case(cases[i], work / f"case_{i:02d}")
        if progress:
            print(f"[hostile] {outcome.case.area}: {outcome.case.attack}: "
                  f"{'held' if outcome.held else outcome.problems}", file=sys.stderr, flush=True)
        return outcome
    if workers <= 1:
        return [one(i) for i in range(len(cases))]
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(one, range(len(cases))))


def area_counts(outcomes: list[Outcome]) -> list[dict]:
    """Cases and cases held, by area, in the order of :data:`CASES` (the reliability study's
    section)."""
    areas = Counter(o.case.area for o in outcomes)
    held = Counter(o.case.area for o in outcomes if o.held)
    return [{"area": a, "cases": n, "held": held[a],
             "failed": [o.case.attack for o in outcomes if o.case.area == a and not o.held]} for a,
             n in areas.items()]


def document(outcomes: list[Outcome], command: str) -> str:
    """The hostile-input page (markdown) from the outcomes."""
    from drill_tools.provenance import machine
    areas = Counter(o.case.area for o in outcomes)
    held = Counter(o.case.area for o in outcomes if o.held)
    rows = []
    for o in outcomes:
        said = next((ln for ln in o.output.splitlines() if o.case.says in ln),
                    o.output.splitlines()[0] if o.output else "")
        said = said.replace("|", "\\|")
        if len(said) > 160:
            said = said[:157] + "..."
        rows.append(f"| {o.case.area} | {o.case.attack} | `{o.case.executable}` | {o.code} | "
                    f"{'' if o.held else '**FAILED** ' + '; '.join(o.problems) + ': '}{said} | "
                    f"{o.wall:.1f} |")
    return TEMPLATE.format(
        command=command, cpu=json.dumps(machine().get("cpu", ""))[1:-1] or "this machine",
        held=sum(held.values()), cases=len(outcomes), max_lines=MAX_LINES, time_bound=TIME_BOUND,
        area_rows="\n".join(f"| {a} | {n} | {held[a]} |" for a, n in areas.items()),
        case_rows="\n".join(rows))


@interruptible("hostile", "its processes are stopped")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies hostile [--out FILE]``: every case; exit 1 if one was not refused.
    """
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--out", default=None, help="write the table here (markdown)")
    ap.add_argument("--only", default=None, help="run the cases of one area")
    args = ap.parse_args(argv)
    cases = [c for c in CASES if args.only in (None, c.area)]
    with tempfile.TemporaryDirectory(prefix="hostile_") as tmp:
        outcomes = run_all(cases, Path(tmp), progress=True)
        text = document(outcomes, "ros2 run drill_studies hostile --out docs/hostile_input.md")
    if args.out:
        Path(args.out).write_text(text)
        print(f"hostile: {args.out}")
    else:
        print(text)
    failed = [o for o in outcomes if not o.held]
    for o in failed:
        print(f"hostile: did not hold: {o.case.area}: {o.case.attack}: {'; '.join(o.problems)}",
              file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
