#!/usr/bin/env python3
"""Compare the offline engine and the control laws of this checkout with those of a git revision.

    . scripts/env.sh && python scripts/compare_engine.py 61e75bf

Exports the revision's ROS-free packages to a temporary folder, builds its compiled core in
place, and runs, in two subprocesses (the revision's sources; this checkout as installed by
``make setup``), every shipped scenario offline and
every registry law on a 400-step random measurement sequence (NaN inputs, a reset mid-run,
limits). Prints the largest difference of each; exit 1 if any differs by more than --tol.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

DUMP = r'''
import json, sys
import numpy as np
root, out = sys.argv[1], sys.argv[2]
if root != "installed":
    sys.path[:0] = [f"{root}/ros2_ws/src/drill_plant", f"{root}/ros2_ws/src/drill_controller",
                    f"{root}/ros2_ws/src/drill_tools", f"{root}/ros2_ws/src/drill_bringup",
                    f"{root}/ros2_ws/src/drill_studies"]
from drill_bringup.scenario import available_scenarios, load_scenario, run_offline
from drill_controller.base import Measurement
from drill_controller.registry import LAWS, make_law
res = {}
for name in available_scenarios():
    r = run_offline(load_scenario(name)).result
    s = r.diagnostics.get("sliding_surface")
    surface = np.zeros(len(r.time)) if s is None else s
    res["scenario " + name] = np.column_stack([r.time, r.velocities, r.angles, r.torque,
                                              r.bit_torque, r.phase, r.weight_on_bit,
                                              surface]).tolist()
seq = np.random.default_rng(1).normal(size=(400, 8))
for law in sorted(LAWS):
    limits = {"max_torque": 2000.0, "min_torque": -500.0, "max_rate": 20000.0}
    for variant, params in (("default", {}), ("limits", {"limits": limits})):
        l = make_law(law, params)
        rows, t = [], 0.0
        l.reset(Measurement(0.0, np.zeros(4), np.zeros(4), 1234.0))
        for i, r in enumerate(seq):
            t += 0.01 if i % 7 else 0.0
            ang, vel = r[:4] * 2, r[4:] * 3
            if i == 100:
                vel[2] = float("nan")
            if i == 200:
                l.reset(Measurement(t, ang, vel, 555.0))
            c = l.update(Measurement(t, ang, vel))
            rows.append([c.torque, c.sliding_surface, c.equivalent, c.switching,
                         float(c.input_rejected)])
        res[f"law {law}/{variant}"] = rows
json.dump(res, open(out, "w"))
'''


def main() -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("rev", help="git revision to compare with")
    ap.add_argument("--tol", type=float, default=0.0, help="largest allowed absolute difference")
    args = ap.parse_args()
    import numpy as np
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        old.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.rev, "ros2_ws/src"],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
        subprocess.run([sys.executable, "setup.py", "build_ext", "--inplace", "-q"],
                       cwd=old / "ros2_ws/src/drill_plant", check=True, capture_output=True)
        script = Path(tmp) / "dump.py"
        script.write_text(DUMP)
        outs = {}
        for tag, root in (("old", str(old)), ("new", "installed")):
            path = Path(tmp) / f"{tag}.json"
            subprocess.run([sys.executable, str(script), root, str(path)], check=True)
            outs[tag] = json.loads(path.read_text())
    worst = 0.0
    for key in sorted(set(outs["old"]) | set(outs["new"])):
        if key not in outs["old"] or key not in outs["new"]:
            print(f"{key}: only in {'new' if key in outs['new'] else args.rev}")
            continue
        a, b = np.array(outs["old"][key], dtype=float), np.array(outs["new"][key], dtype=float)
        if a.shape != b.shape:
            print(f"{key}: shapes differ {a.shape} vs {b.shape}")
            worst = np.inf
            continue
        d = float(np.nanmax(np.abs(a - b))) if a.size else 0.0
        nan_mismatch = bool(np.any(np.isnan(a) != np.isnan(b)))
        worst = max(worst, d, np.inf if nan_mismatch else 0.0)
        print(
            f"{key}: max |difference| {d:.3g}{' (NaN positions differ)' if nan_mismatch else ''}")
    print(f"largest difference against {args.rev}: {worst:.3g}")
    return 0 if worst <= args.tol else 1


if __name__ == "__main__":
    sys.exit(main())
