"""``ros2 run drill_studies sensing --out docs``: the controllers on what a rig can measure.

Every run is Fig. 9's timeline (constant 3,300 N m, the law switched on at 33 s, 3 rad/s,
30 kN) offline, through the Python-sampled closed loop with a
:class:`drill_controller.sensing.SensingChain` between the plant and the law: the truth, the
surface sensors with the observer, the same with mud-pulse telemetry at 1, 3 and 12 bit/s, or
with wired drill pipe, and the fastest links at longer latencies. It writes docs/sensing.md,
docs/sensing/*.png and sensing.json: the observer's bit-speed error against the truth, how often
each law settles, and the Monte Carlo.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from drill_plant.tool_main import interruptible, tool_description

#: (label, mode, telemetry changes) of every sensing case
CASES = [("truth", "truth", {}), ("surface", "surface", {}),
         ("mud-pulse 1 bit/s", "mud_pulse", {"bit_rate": 1.0}),
         ("mud-pulse 3 bit/s", "mud_pulse", {"bit_rate": 3.0}),
         ("mud-pulse 12 bit/s", "mud_pulse", {"bit_rate": 12.0}),
         ("wired pipe", "wired_pipe", {}),
         # latency: the same links slower to arrive (a deeper tool, a slower wire)
         ("mud-pulse 12 bit/s, 6,000 m", "mud_pulse", {"bit_rate": 12.0, "depth": 6000.0}),
         ("wired pipe, 0.1 s latency", "wired_pipe", {"signal_speed": 3000.0 / 0.1}),
         ("wired pipe, 1 s latency", "wired_pipe", {"signal_speed": 3000.0})]
LAWS = ["smc1", "smc2", "smc3", "soft_torque", "stiff_pi", "z_torque"]
#: laws that read the table and the drive torque only: their inputs are the same in every observer
#: case
SURFACE_LAWS = {"soft_torque", "stiff_pi", "z_torque"}
UNCERTAINTY = {"seed": 1, "relative": {"static_friction_coefficient": 0.1,
                                       "coulomb_friction_coefficient": 0.1}}
ERROR_BAND = 0.1  # [rad/s] the RMS bit-speed error (2 s windows) a converged estimate stays within


def _spec(law: str, bounds: float = 0.0, samples: int = 0):
    from .atlas_spec import parse_spec
    unc = {"samples": samples, "bounds_scale": bounds, **UNCERTAINTY} if samples else {}
    return parse_spec({"name": f"sensing_{law}", "base": "fig9_smc3",
                       "controllers": {law: {"law": law}}, "grid": {"target_speed": [3.0]},
                       **({"uncertainty": unc} if unc else {})}, "sensing study")


def run_case(law: str, case: int, sensors: dict | None = None, bounds: float = 0.0,
             samples: int = 0, sample: int = -1, keep: bool = False) -> dict[str, Any]:
    """One run: the row of metrics (and with ``keep`` the traces for the figures)."""
    from drill_controller.sampled import run_sampled_spec
    from drill_controller.sensing import Sensing, SensingChain
    from drill_plant.sensors import SurfaceSensors

    from .atlas_runs import loop_spec_of, run_row
    label, mode, tel = CASES[case]
    spec = _spec(law, bounds, samples)
    run = next(r for r in spec.runs() if r["sample"] == sample)
    ls, target, switch_on = loop_spec_of(spec, run)
    period = float(run["control_period"])
    sensing = Sensing.of(mode, **tel)
    if sensors:
        sensing = Sensing(sensing.mode, SurfaceSensors(**sensors), sensing.telemetry,
                          sensing.observer)
    nominal = spec.plant_parameters({k: run[k] for k in spec.grid_keys})
    chain = SensingChain(sensing, nominal, period)
    start = time.monotonic()
    result = run_sampled_spec(ls, spec.base.duration, period, spec.base.step, 1, sensing=chain)
    row = run_row(spec, run, result, target, switch_on)
    a = chain.arrays()
    err, t = a["bit_speed_estimate"] - a["bit_speed"], a["time"]
    # converged: the end of the last 2 s window whose RMS error exceeds the band
    per = max(1, int(round(2.0 / (t[1] - t[0]))))
    windows = np.sqrt(np.mean(err[:len(err) // per * per].reshape(-1, per) ** 2, axis=1))
    bad = np.flatnonzero(windows > ERROR_BAND)
    out = {"law": law, "case": label, "mode": mode, "bounds": bounds, "sample": sample,
           "sensors": sensors or {}, "settled": bool(row["settled"]),
           "settling_time": row["settling_time"], "ssi_last_window": row["ssi_last_window"],
           "rms_stick_slip": float(np.sqrt(np.mean(err[(t > 10) & (t < switch_on)] ** 2))),
           "rms_steady": float(np.sqrt(np.mean(err[t > t[-1] - 20.0] ** 2))),
           "converged_at": float(t[min((bad[-1] + 1) * per, len(t) - 1)]) if len(bad) else 0.0,
           "frames": int(np.sum(a["frames"])), "wall_s": round(time.monotonic() - start, 2)}
    if keep:
        every = max(1, int(round(0.05 / period)))
        out["trace"] = {"time": t[::every].tolist(), "bit_speed": a["bit_speed"][::every].tolist(),
                        "estimate": a["bit_speed_estimate"][::every].tolist()}
    return out


def jobs(samples: int) -> list[dict[str, Any]]:
    """Every run of the study, as keyword arguments of :func:`run_case`."""
    out = []
    for law in LAWS:
        for case, (_label, mode, _tel) in enumerate(CASES):
            if law == "z_torque" and mode not in ("truth", "surface"):
                # 1 ms, and it reads the surface only: the observer cases change nothing for it
                continue
            out.append({"law": law, "case": case, "keep": law == "smc3"})
    out += [{"law": "smc3", "case": 1, "sensors": {"speed_noise": 0.05}},
            {"law": "smc3", "case": 1, "sensors": {"torque_noise": 500.0}}]
    for law in ("smc3", "soft_torque"):
        for case in (0, 1, 5):
            for bounds in (1.0, 2.0):
                out += [{"law": law, "case": case, "bounds": bounds, "samples": samples,
                         "sample": s} for s in range(samples)]
    return out


def _run(kwargs: dict) -> dict:
    return run_case(**kwargs)


def run_study(samples: int, workers: int) -> list[dict[str, Any]]:
    """Every case of the sensing study (``samples`` strings each) on ``workers`` processes."""
    todo = jobs(samples)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_run, todo))


def atlas_speed() -> dict[str, Any]:
    """Simulated seconds per wall second on one core through the atlas's chunk function, on the
    full state and with the observer in the loop: the benchmark's stage
    (``bench_offline.bench_sensing_atlas``)."""
    from .bench_offline import bench_sensing_atlas
    return bench_sensing_atlas(smoke=False)


@interruptible("sensing", "nothing is written")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies sensing [--out docs]``: the study and sensing.md."""
    ap = argparse.ArgumentParser(prog="sensing", description=tool_description(__doc__))
    ap.add_argument("--out", type=Path, default=Path("docs"),
                    help="folder of sensing.md (figures in sensing/)")
    ap.add_argument("--samples", type=int, default=6,
                    help="Monte Carlo strings per bound and case")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-graph", action="store_true",
                    help="leave out the shipped scenarios through the ROS graph")
    args = ap.parse_args(argv)
    if not 1 <= args.samples <= 100 or not 1 <= args.workers <= 64:
        print("sensing: --samples must be in [1, 100] and --workers in [1, 64]", file=sys.stderr)
        return 2
    start = time.monotonic()
    rows = run_study(args.samples, args.workers)
    speed = atlas_speed()
    graph = None
    if not args.no_graph:
        from .sensing_graph import graph_rows
        graph = graph_rows()
    from .sensing_doc import write_doc
    print(write_doc(args.out, rows, speed, time.monotonic() - start,
                    f"ros2 run drill_studies sensing --out {args.out} --samples {args.samples}"
                    + (" --no-graph" if args.no_graph else ""), graph))
    (args.out / "sensing").mkdir(parents=True, exist_ok=True)
    (args.out / "sensing" / "sensing.json").write_text(json.dumps(
        [{k: v for k, v in r.items() if k != "trace"} for r in rows], indent=0,
        default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

