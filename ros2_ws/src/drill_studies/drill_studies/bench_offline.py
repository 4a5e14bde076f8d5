"""Benchmark stages of the offline engine: the closed loop against its references, Fig. 4, the
atlas with the observer in the loop."""
from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np

from drill_controller.base import Measurement, torque_source
from drill_controller.registry import make_law
from drill_plant.closed_loop import LoopSpec, run_batch
from drill_plant.integrator import HybridIntegrator, HybridState
from drill_plant.model import DrillStringModel
from drill_plant.parameters import load_parameters
from drill_plant.reference import closed_loop_reference
from drill_plant.simulate import simulate, simulate_batch

from drill_bringup import processes



def spread(samples: list[float]) -> dict:
    """Median, min and max of ``samples``."""
    a = np.asarray(samples, dtype=float)
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()),
            "n": len(a)}


def timed(fn, reps: int, warmup: int = 1) -> list[float]:
    """Wall times [s] of ``reps`` calls of ``fn`` after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


# -- offline engine -------------------------------------------------------------
def _python_sampled(law):
    """The law sampled from Python every period: the single-run path before the compiled loop."""
    inner = torque_source(law)
    return lambda t, angles, velocities: inner(t, angles, velocities)


def _numpy_run(p, law, duration: float, period: float) -> None:
    """The numpy integrator (compiled=False) under the law, a Python loop: the reference path."""
    model = DrillStringModel.from_parameters(p)
    integ = HybridIntegrator(model, min(0.01, period), compiled=False)
    state = HybridState.from_state(model.initial_state())
    nb = model.n_bodies
    for k in range(int(round(duration / period))):
        x = state.x[0]
        u = law.update(Measurement(k * period, x[:nb].copy(), x[nb:2 * nb].copy())).torque
        integ.advance(state, period, u, p.weight_on_bit)


def _uncertain_specs(p, b: int, seed: int = 1) -> list:
    """B SMC-III runs on strings drawn within the paper's bounds (Table 2), WOB and target
    varied."""
    rng = np.random.default_rng(seed)
    specs = []
    for _ in range(b):
        true = p.replace(table_inertia=float(rng.uniform(650.0, 950.0)),
                         pipe_stiffness=float(rng.uniform(600.0, 800.0)),
                         weight_on_bit=float(rng.uniform(20e3, 50e3)))
        law = make_law("smc3", {"target_speed": float(rng.uniform(2.0, 5.0))})
        specs.append(LoopSpec(true, [make_law("constant", {"torque": 3300.0}), law],
                              [(0.0, 0), (33.0, 1)]))
    return specs


def bench_offline(smoke: bool) -> dict:
    """Liu n = 1: one SMC-III run at 1 kHz and 100 Hz, and a batch, each against baselines of the
    same run.

    Baselines: the law sampled from Python each period through the same cycle (the
    single-run path as it was), the numpy integrator in a Python loop, and scipy's
    solve_ivp with events (drill_plant.reference).
    """
    p = load_parameters("liu")
    duration = 2.0 if smoke else 200.0
    reps = 1 if smoke else 3
    res: dict = {}
    for period in (0.001, 0.01):
        hz = f"{1 / period:.0f} Hz"
        ours = timed(lambda: simulate(p, torque_source(make_law("smc3")), duration, period), reps)
        python = timed(lambda: simulate(p, _python_sampled(make_law("smc3")), duration, period), 1,
                       0)[0]
        numpy_wall = timed(lambda: _numpy_run(p, make_law("smc3"), duration, period), 1, 0)[0]
        scipy_dur = duration if period == 0.01 else duration / 10
        t0 = time.perf_counter()
        closed_loop_reference(p, torque_source(make_law("smc3")), scipy_dur, period)
        scipy_wall = (time.perf_counter() - t0) * duration / scipy_dur
        med = float(np.median(ours))
        res[f"{hz} smc3"] = {"duration_s": duration, "ours_s": spread(ours),
                             "python_sampled_s": python, "numpy_path_s": numpy_wall,
                             "scipy_solve_ivp_s": scipy_wall, "scipy_measured_over_s": scipy_dur,
                             "speedup_vs_python_sampled": python / med,
                             "speedup_vs_numpy": numpy_wall / med,
                             "speedup_vs_scipy": scipy_wall / med}
    b = 20 if smoke else 1000
    dur = 10.0 if smoke else 200.0
    specs = _uncertain_specs(p, b)
    t0 = time.perf_counter()
    batch = run_batch(specs, dur, 0.01, 0.01, record_every=10)
    wall = time.perf_counter() - t0
    single = res["100 Hz smc3"]
    single_rate = single["duration_s"] / single["python_sampled_s"]
    rate = b * dur / wall
    res["batch"] = ({"batch": b, "duration_s": dur, "control_period_s": 0.01, "step_s": 0.01,
                     "wall_s": wall, "sim_s_per_wall_s": rate,
                     "completed": int(np.sum(batch.status == 0)),
                     "single_python_sampled_sim_s_per_wall_s": single_rate,
                     "scipy_sim_s_per_wall_s": single["duration_s"] / single["scipy_solve_ivp_s"],
                     "ratio_vs_single_path": rate / single_rate, "ratio_vs_scipy": rate / (
                         single["duration_s"] / single["scipy_solve_ivp_s"])})
    bo = 8 if smoke else 256
    dur_o = 5.0 if smoke else 60.0
    torques = np.linspace(2500.0, 9000.0, bo)
    wall_o = timed(lambda: simulate_batch(p, torques, dur_o, record_period=0.05), 1, 0)[0]
    res["open_loop_batch"] = {"batch": bo, "duration_s": dur_o,
                              "sim_s_per_wall_s": bo * dur_o / wall_o}
    return res


def bench_fig4(smoke: bool, out: Path) -> dict:
    """Wall time of the default Fig. 4 bifurcation sweep (``ros2 run drill_plant bifurcation``)."""
    exe = processes.find_executable("drill_plant", "bifurcation")
    args = ["--out", str(out / "fig4_bench.png")]
    if smoke:
        args += ["--wob", "30000", "--duration", "4", "--discard", "2", "--resolution", "500"]
    t0 = time.perf_counter()
    subprocess.run([str(exe), *args], check=True, capture_output=True, env=processes.node_env())
    return {"wall_s": time.perf_counter() - t0, "default": not smoke}


# -- the atlas with the observer in the loop ------------------------------------------------------
SENSING_MODES = ("surface", "mud_pulse", "wired_pipe")


#: runs of the sensing atlas's chunk: 50 Monte Carlo strings of one cell (the figure's history
#: was measured on 50)
SENSING_CHUNK = 50


def bench_sensing_atlas(smoke: bool) -> dict:
    """SMC-III on Fig. 9 through the atlas's chunk function, one core, one chunk of Monte Carlo
    strings (the atlas's default chunk size): on the full state (the compiled batch, the baseline)
    and on each sensing mode's estimate (:mod:`drill_controller.sensed_batch`), a cell's first
    chunk (its filter's covariance computed) and its next one (the gains replayed); and one run
    through the run-by-run sampled path with the observer, the path every sensing run took
    before."""
    from drill_controller.sampled import run_sampled_spec
    from drill_controller.sensed_batch import _PLANS

    from .atlas_runs import _sensing_chain, loop_spec_of, run_chunk
    from .atlas_spec import parse_spec
    from .sensing_study import UNCERTAINTY
    samples = 4 if smoke else SENSING_CHUNK

    def spec_of(mode: str | None):
        grid = {"target_speed": [3.0], **({"sensing": [mode]} if mode else {})}
        return parse_spec({"name": f"bench_{mode or 'full_state'}", "base": "fig9_smc3",
                           "controllers": {"smc3": {"law": "smc3"}}, "grid": grid,
                           "uncertainty": {"samples": samples, **UNCERTAINTY}}, "bench")

    def speed(spec, runs) -> tuple[float, list]:
        t0 = time.perf_counter()
        rows = run_chunk(spec, runs)
        return len(runs) * spec.base.duration / (time.perf_counter() - t0), rows

    full = spec_of(None)
    runs = full.runs()
    run_chunk(full, runs[:1])  # warm-up: imports, the preset, the compiled core
    # the sensors' noise draws of a seed are made once per process (a worker's first chunk pays
    # them)
    from drill_plant.sensors import SurfaceSensors
    t0 = time.perf_counter()
    noise = SurfaceSensors()
    for k in range(0, int(round(full.base.duration / full.base.control_period)) + 1, 1024):
        noise.noise(k)
    noise_s = time.perf_counter() - t0
    # repetitions interleaved, so that a slow spell of the machine falls on every loop alike
    reps = 1 if smoke else 3
    samples_of: dict[str, list[float]] = {"full_state": []}
    settled: dict[str, int] = {}
    for _ in range(reps):
        v, rows = speed(full, runs)
        samples_of["full_state"].append(v)
        settled["full_state"] = sum(r["settled"] for r in rows)
        for mode in SENSING_MODES:
            spec = spec_of(mode)
            _PLANS.clear()
            first, rows = speed(spec, spec.runs())
            then, _ = speed(spec, spec.runs())
            samples_of.setdefault(f"{mode} first", []).append(first)
            samples_of.setdefault(f"{mode} next", []).append(then)
            settled[mode] = sum(r["settled"] for r in rows)
    med = {k: spread(v) for k, v in samples_of.items()}
    full_speed = med["full_state"]["median"]
    out = ({"runs": len(runs), "duration_s": full.base.duration, "full_state": full_speed,
            "noise_draws_s": noise_s, "full_state_settled": settled["full_state"],
            "repetitions": reps, "spread": med})
    for mode in SENSING_MODES:
        first, then = med[f"{mode} first"]["median"], med[f"{mode} next"]["median"]
        out[mode] = {"first_chunk": first, "next_chunk": then, "settled": settled[mode],
                     "ratio_first_to_full_state": first / full_speed}
    spec = spec_of("surface")
    run = spec.runs()[0]
    ls = loop_spec_of(spec, run)[0]
    period = float(run["control_period"])
    t0 = time.perf_counter()
    run_sampled_spec(ls, spec.base.duration, period, spec.base.step, 1,
                     sensing=_sensing_chain(spec, run, period))
    out["run_by_run_surface"] = spec.base.duration / (time.perf_counter() - t0)
    out["surface"]["ratio_vs_run_by_run"] = (
        out["surface"]["first_chunk"] / out["run_by_run_surface"])
    return out
