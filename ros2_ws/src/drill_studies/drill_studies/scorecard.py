"""``ros2 run drill_studies scorecard NAME [--external]``: a controller under test against the
references.

The set (``scorecard_set/set.yaml``, versioned) is a list of items, each an atlas spec without
its controllers: the paper's Figs. 9 and 11, a WOB step series, actuator dead time, torque
saturation, and the 1x and 2x Monte Carlo at the paper's operating points. Every item is run
for the controller under test and the references (SMC-III, SoftTorque, Z-Torque at its design
period, stiff PI) on the same strings, and scored with the atlas's row metrics
(:func:`drill_studies.atlas_runs.run_row`): settled, settling time, stick-slip index, torque
effort.

* ``NAME`` a law (built-in or a plugin of the entry-point group ``drill_controller.laws``): every
  run offline, through the atlas's batches (a plugin law through the Python-sampled path).
* ``NAME --external``: a running node of that name (any language, any host of the domain), through
  the graph: each run a lockstep scenario with the node as its controller under test, recorded to
  a bag (``bags/scorecard_NAME_<time>/``); the references run offline on the same strings (their
  graph runs equal their offline runs: docs/paper_reproduction.md). The contract has no set-point
  channel: only the cells at the node's ``--target-speed`` are run, and the Monte Carlo takes
  ``external_samples`` per cell.

One page is written: ``scorecard.md``, ``scorecard.json`` and the figures, with the set's version.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drill_plant.tool_main import interruptible, tool_description
from drill_plant.yaml_files import read_yaml

SET_FILE = Path(__file__).resolve().parent / "scorecard_set" / "set.yaml"
#: the scores of a run, from the atlas's row: (key, heading, scale, format)
SCORES = [("settling_time", "settling time [s]", 1.0, ".1f"),
          ("ssi_last_window", "stick-slip index", 1.0, ".2f"),
          ("torque_total_variation_per_s", "torque variation [kN m/s]", 1e-3, ".2f"),
          ("torque_peak_to_peak", "torque p-p [kN m]", 1e-3, ".2f")]


class ScorecardError(ValueError):
    """The controller or the set cannot be scored (exit 2, one line)."""


@dataclass
class ScoreSet:
    """The benchmark set as read (see ``scorecard_set/set.yaml``)."""

    version: int
    description: str
    references: dict[str, dict[str, Any]]
    items: dict[str, dict[str, Any]]
    external_samples: int


def load_set(path: Path = SET_FILE) -> ScoreSet:
    """The versioned scorecard set (``scorecard_set/set.yaml``), validated."""
    data, _ = read_yaml(path, "scorecard set", ScorecardError)
    try:
        return ScoreSet(int(data["version"]), str(data["description"]), dict(data["references"]),
                        dict(data["items"]), int(data["external_samples"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise ScorecardError(f"{path}: {exc}") from None


def item_spec(name: str, item: dict[str, Any], controllers: dict[str, dict[str, Any]],
              samples: int | None = None):
    """The atlas spec of one item for these controllers (``samples`` overrides the Monte
    Carlo's)."""
    from .atlas_spec import AtlasSpecError, parse_spec
    base = item["base"]
    if str(base).endswith(".yaml"):
        base = str(SET_FILE.parent / base)
    unc = dict(item.get("uncertainty") or {})
    if unc and samples is not None:
        unc["samples"] = samples
    data = {"name": f"scorecard_{name}", "base": base, "controllers": controllers,
            "grid": dict(item["grid"]), **({"uncertainty": unc} if unc else {})}
    try:
        return parse_spec(data, f"scorecard item {name}")
    except AtlasSpecError as exc:
        raise ScorecardError(str(exc)) from None


def run_offline(spec) -> list[tuple[dict[str, Any], Any]]:
    """(row, record) of every run of an item, through the atlas's chunks (a ``sensing`` cell and a
    plugin law run by run through the sampled loop), in run order."""
    from .atlas import chunks_of
    from .atlas_runs import rows_and_records
    out = []
    for chunk in chunks_of(spec, spec.runs(), 64):
        out += rows_and_records(spec, chunk)
    return sorted(out, key=lambda rr: rr[0]["run_id"])


def external_runs(spec, node: str, target: float) -> list[dict[str, Any]]:
    """The runs of the node ``node`` in an item: the cells at its target, the spec's samples."""
    samples = range(spec.samples) if spec.samples else [-1]
    return [{"run_id": k, "controller": node, "control_period": float(spec.base.control_period),
             **cell, "sample": s, **spec.draw(ci, s, cell)}
            for k,
            (ci, cell, s) in enumerate((ci, c, s) for ci, c in enumerate(spec.cells())
                                       for s in samples)
                                       if cell.get("target_speed", target) == target]


def scenario_of(spec, run: dict[str, Any], node: str):
    """The lockstep scenario of one external run: the item's base, its cell and draw, the node
    under test."""
    from .atlas_spec import PLANT_FIELDS
    base = spec.base
    overrides = {**base.plant_overrides,
                 **{k: run[k] for k in spec.grid_keys if k in PLANT_FIELDS},
                 **{k: run[k] for k in spec.sampled_parameters() if run["sample"] >= 0}}
    node_params = dict(base.plant_node)
    if "actuator_delay" in run:
        node_params["actuator_delay"] = float(run["actuator_delay"])
    if "max_torque" in run:
        node_params.update(max_torque=float(run["max_torque"]),
                           min_torque=-float(run["max_torque"]))
    sc = dataclasses.replace(base, name=f"{spec.name}_{run['run_id']}", plant_overrides=overrides,
                             plant_node=node_params)
    return sc.with_controller_under_test(node)


def run_external(spec, node: str, target: float, bags: Path,
                 wait: float) -> list[tuple[dict[str, Any], Any]]:
    """(row, record) of the node's runs of an item, each a recorded lockstep run through the
    graph."""
    from drill_bringup.scenario_runner import run_scenario
    from drill_tools.report import read_run

    from .atlas_runs import run_row
    rows = []
    for run in external_runs(spec, node, target):
        sc = scenario_of(spec, run, node)
        bag = run_scenario(sc, "lockstep", bags / sc.name, external_wait=wait)
        result, _meta = read_run(bag)
        rows.append((run_row(spec, run, result, target, sc.switch_on), result))
    return rows


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The scores of one controller on one item: runs, settled, and the median of each score."""
    from .atlas_table import wilson
    n, k = len(rows), sum(bool(r["settled"]) for r in rows)
    out: dict[str, Any] = {"runs": n, "settled": k, "settled_interval": list(wilson(k, n))}
    for key, *_ in SCORES:
        values = [float(r[key]) for r in rows if r.get(key) is not None
                  and math.isfinite(float(r[key])) and (key != "settling_time" or r["settled"])]
        out[key] = float(np.median(values)) if values else None
    return out


def score(name: str, external: bool = False, out: Path | None = None,
          items: list[str] | None = None, target: float = 3.0, wait: float = 60.0,
          score_set: ScoreSet | None = None, bags: Path | None = None) -> dict[str, Any]:
    """Run the set for the controller under test ``name`` and the references; write the page."""
    from drill_controller.registry import LAWS, PLUGIN_ERRORS
    from drill_plant.names import check_name
    ss = score_set or load_set()
    unknown = sorted(set(items or []) - set(ss.items))
    if unknown:
        raise ScorecardError(f"unknown item(s) {unknown}; the set has {list(ss.items)}")
    if external:
        reason = check_name("the node name", name)
        if reason:
            raise ScorecardError(reason)
    elif name not in LAWS:
        why = PLUGIN_ERRORS.get(name, f"known: {sorted(LAWS)}")
        raise ScorecardError(f"unknown control law {name!r} ({why}); a node of yours: --external")
    out = out or Path("scorecards") / name
    if external:
        if bags is None:  # a fresh folder per scorecard, as the scenario runner makes one per run
            bags = Path("bags") / f"scorecard_{name}_{time.strftime('%Y%m%d_%H%M%S')}"
        elif bags.exists() and any(bags.iterdir()):
            raise ScorecardError(
                f"--bags {bags} exists and is not empty: the runs' bags would collide")
    out.mkdir(parents=True, exist_ok=True)
    refs = {k: v for k, v in ss.references.items() if k != name}
    controllers = refs if external else {name: {"law": name}, **refs}
    start = time.monotonic()
    results: dict[str, dict[str, Any]] = {}
    records: dict[str, dict[str, Any]] = {}
    skipped: dict[str, str] = {}
    for item_name in items or list(ss.items):
        item = ss.items[item_name]
        spec = item_spec(item_name, item, controllers, ss.external_samples if external else None)
        if external and "sensing" in item["grid"]:
            skipped[item_name] = ("not run: a node of its own senses for itself (the sensing "
                                  "chain is offline only so far)")
            continue
        done = run_offline(spec)
        if external:
            cells = [c for c in spec.cells() if c.get("target_speed", target) == target]
            if not cells:
                skipped[item_name] = (f"not run: its target is {spec.grid['target_speed']} rad/s, "
                                      f"the node's {target:g} rad/s (the contract has no "
                                      "set-point channel)")
                continue
            done = [(r, res) for r, res in done if {k: r[k] for k in spec.grid_keys} in cells]
            done += run_external(spec, name, target, bags, wait)
        by: dict[str, list] = {}
        for row, res in done:
            by.setdefault(row["controller"], []).append((row, res))
        order = [name, *refs]
        results[item_name] = {c: summarize([r for r, _ in by.get(c, [])]) for c in order
                              if c in by}
        records[item_name] = {c: by[c][0][1] for c in order if c in by}
        print(f"scorecard: {item_name} done ({time.monotonic() - start:.0f} s)", file=sys.stderr,
              flush=True)
    page = {"set_version": ss.version, "controller_under_test": name, "mode": "external"
            if external else "law", "target_speed": target if external else None, "items": results,
            "skipped": skipped, "external_samples": ss.external_samples if external else None,
            "wall_time_s": round(time.monotonic() - start, 1)}
    from .scorecard_doc import write_page
    write_page(out, page, records, ss)
    return page


@interruptible("scorecard", "what was written so far is kept")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies scorecard NAME [--external]``: score a law or a node."""
    ap = argparse.ArgumentParser(prog="scorecard", description=tool_description(__doc__))
    ap.add_argument("name", help="a control law's name (built-in or plugin), or with --external a "
                                 "running node's")
    ap.add_argument("--external", action="store_true",
                    help="NAME is a running node: run it through the graph")
    ap.add_argument("--out", type=Path, default=None,
                    help="folder of the page (default scorecards/NAME)")
    ap.add_argument("--items", default=None,
                    help="comma-separated items of the set (default: all)")
    ap.add_argument("--target-speed", type=float, default=3.0,
                    help="--external: the node's target speed [rad/s]; only the set's cells at it "
                         "are run")
    ap.add_argument("--external-wait", type=float, default=60.0,
                    help="--external: wait for the node [s]")
    ap.add_argument("--bags", type=Path, default=None, help="--external: folder of the bags, new "
                                                             "or empty (default "
                                                             "bags/scorecard_NAME_<time>)")
    args = ap.parse_args(argv)
    from drill_bringup.scenario_runner import RunFailed
    try:
        page = score(args.name, args.external, args.out, args.items.split(",") if args.items
                     else None, args.target_speed, args.external_wait, bags=args.bags)
    except ScorecardError as exc:
        print(f"scorecard: {exc}", file=sys.stderr)
        return 2
    except RunFailed as exc:
        print(f"scorecard: a run of {args.name!r} failed: {exc}", file=sys.stderr)
        return 1
    print(json.dumps({k: page[k]
                      for k in ("set_version", "controller_under_test", "mode", "wall_time_s")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
