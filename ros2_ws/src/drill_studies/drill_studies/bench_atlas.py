"""Benchmark stages of the atlas: its throughput against one core on the same runs, its scaling
over the worker processes of a running ``dask scheduler``, the per-task overhead, and the memory
of a 1,000,000-run atlas streamed to disk, interrupted and resumed.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from drill_bringup import processes

#: the benchmark's atlas: SMC-III on Fig. 9 over Monte Carlo strings within the Table-2 bounds
ATLAS = {"name": "bench_atlas", "base": "fig9_smc3", "controllers": ["smc3"],
         "uncertainty": {"seed": 5, "bounds_scale": 1.0}}
#: worker processes of the scaling rows (4 is oversubscribed on 2 cores: said in the doc)
SCALING_WORKERS = (1, 2, 4)
#: runs a command with SIGINT at its default disposition: a shell's background job (``make bench
#: &``, nohup) ignores SIGINT, its children inherit that, and Python then installs no
#: KeyboardInterrupt, so the interruption below would not be the Ctrl-C a user gives
SIGINT_DEFAULT = [sys.executable, "-c",
                  "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
                  "os.execv(sys.argv[1], sys.argv[1:])"]


def _spec(samples: int):
    from .atlas_spec import parse_spec
    return parse_spec({**ATLAS, "uncertainty": {**ATLAS["uncertainty"], "samples": samples}})


def _noop(i: int) -> int:
    return i


def _warm() -> None:
    """A worker's imports of the atlas's modules (done before the scaling rows' clock: the
    LocalCluster row pays them)."""
    import drill_studies.atlas  # noqa: F401


def _warm_threads(client, spec, ranges) -> float:
    """Each worker's task thread runs the chunk ``ranges`` once, before a scaling row's clock, as
    the one-core baseline runs its first chunk before its own: the thread's record arrays are
    mapped and faulted in (:func:`drill_studies.atlas_runs._thread_workspace`), and the first
    touch of fresh memory on this VM costs a chunk about its own compute again. Returns the wall
    time of the warm-up [s] (all workers at once)."""
    from .atlas import run_chunk_ranges
    t0 = time.perf_counter()
    client.gather([client.submit(run_chunk_ranges, spec, ranges, workers=[w], pure=False,
                                 allow_other_workers=False)
                   for w in client.scheduler_info()["workers"]])
    return time.perf_counter() - t0


def _one_core(spec, chunks, before_clock=None) -> float:
    """Wall time [s] of ``chunks`` through the atlas's task function, one after another in this
    process: the one-core batched baseline (``before_clock()``, if given, runs between the
    warm-up and the clock)."""
    from .atlas import run_chunk_ranges
    run_chunk_ranges(spec, chunks[0])  # warm-up: imports, presets
    if before_clock is not None:
        before_clock()
    t0 = time.perf_counter()
    for c in chunks:
        run_chunk_ranges(spec, c)
    return time.perf_counter() - t0


def _ceiling_child(samples: int, n_chunks: int) -> None:
    """One process of :func:`_parallel_ceiling`: the one-core baseline, saying ``ready`` after
    its warm-up and starting its clock at a line on stdin; prints its wall time [s]."""
    from .atlas import chunk_ranges, default_chunk_size
    spec = _spec(samples)

    def ready() -> None:
        print("ready", flush=True)
        sys.stdin.readline()
    print(_one_core(spec, chunk_ranges(spec, default_chunk_size(spec))[:n_chunks], ready),
          flush=True)


def _parallel_ceiling(samples: int, n_chunks: int, runs: int, processes_n: int = 2) -> dict:
    """What the machine gives without Dask: the one-core baseline's chunks in ``processes_n``
    processes started together (warmed up first); their runs over the wall time until the last
    ends [runs/s]."""
    code = (f"from drill_studies.bench_atlas import _ceiling_child; "
            f"_ceiling_child({samples}, {n_chunks})")
    procs = [subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True) for _ in range(processes_n)]
    try:
        for p in procs:
            if p.stdout.readline().strip() != "ready":
                raise RuntimeError("a ceiling process ended before its run")
        t0 = time.perf_counter()
        for p in procs:
            p.stdin.write("\n")
            p.stdin.flush()
        each = [float(p.stdout.readline()) for p in procs]
        wall = time.perf_counter() - t0
    finally:
        for p in procs:
            processes.stop(p)
    return {"processes": processes_n, "wall_s": wall, "each_s": each,
            "runs_per_s": processes_n * runs / wall}


#: wall time over which an idle cluster's CPU is measured [s]
IDLE_WINDOW = 10.0


def _idle_cluster_cpu(out: Path, quiet: bool, window: float) -> float:
    """CPU [% of one core] that a running scheduler and 2 idle worker processes (nannies and the
    ``dask worker`` process included) use over ``window`` seconds, with the atlas's
    :data:`~drill_studies.atlas_dask.CLUSTER_SETTINGS` or Dask's defaults."""
    import psutil
    from distributed import Client

    from .atlas_dask import start_scheduler_and_workers
    with processes.Group(out) as g:
        addr = start_scheduler_and_workers(g, 2, quiet=quiet)
        with Client(addr, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            client.run(_warm)
            procs = [psutil.Process(p.pid) for p in g.procs.values()]
            procs += [k for p in procs for k in p.children(recursive=True)]

            def cpu() -> float:
                return sum(sum(p.cpu_times()[:2]) for p in procs)
            c0, t0 = cpu(), time.perf_counter()
            time.sleep(window)  # a measurement window, nothing to wait for
            return 100.0 * (cpu() - c0) / (time.perf_counter() - t0)


def bench_atlas(smoke: bool, out: Path) -> dict:
    """The atlas of 10,000 runs on a LocalCluster of 2 workers, start-up included; the same kind
    of runs on a running scheduler with 1, 2 and 4 worker processes; the per-task overhead.

    Baseline in the same run: the atlas's task function over chunks of the same runs, one core,
    in this process (the batched compiled loop with the rows made from its arrays); and what 2
    cores give without Dask: that baseline in 2 processes at once (:func:`_parallel_ceiling`).
    This machine's speed drifts over minutes, so the baseline is measured before the first row
    and again after each row, and each row's ratio is against the mean of the two measurements
    around it.
    """
    from distributed import Client

    from .atlas import chunk_ranges, default_chunk_size, run_atlas
    n = 200 if smoke else 10000
    n_scaling = 100 if smoke else 4000
    spec = _spec(n)
    chunk = default_chunk_size(spec)  # the atlas's own (the scaling rows' too)
    chunks = chunk_ranges(spec, chunk)
    base_chunks = chunks[:2 if smoke else 2000 // chunk]
    base_runs = sum(b - a for c in base_chunks for a, b in c)
    baselines = [base_runs / _one_core(spec, base_chunks)]

    def bracket() -> float:
        """The baseline again; the mean of it and the one before it [runs/s]."""
        baselines.append(base_runs / _one_core(spec, base_chunks))
        return 0.5 * (baselines[-2] + baselines[-1])
    ceiling = _parallel_ceiling(n, len(base_chunks), base_runs)
    ceiling["baseline_runs_per_s"] = bracket()
    t0 = time.perf_counter()
    summary = run_atlas(spec, out / "bench_atlas", workers=2, progress=False)
    wall = time.perf_counter() - t0
    local_base = bracket()
    res = {"runs": n, "workers": 2, "wall_s": wall, "runs_per_s": n / wall,
           "settled": summary["controllers"]["smc3"]["settled"],
           "one_core_runs": base_runs, "one_core_runs_per_s": local_base,
           "ratio_vs_one_core": (n / wall) / local_base,
           "chunk_size": chunk, "scaling_runs": n_scaling, "scaling": []}
    sub = _spec(n_scaling)
    sub_chunks = chunk_ranges(sub, default_chunk_size(sub))
    for workers in SCALING_WORKERS:
        with processes.Group(out / f"dask_{workers}") as g:
            from .atlas_dask import start_scheduler_and_workers
            addr = start_scheduler_and_workers(g, workers)
            with Client(addr, timeout=60) as client:
                client.wait_for_workers(workers, timeout=120)
                client.run(_warm)
                warm_s = _warm_threads(client, sub, sub_chunks[0])
                overhead = None
                if workers == 1:
                    # per task: submit, schedule, run nothing, return, gather (200 of them)
                    client.gather(client.map(_noop, range(20), pure=False))
                    t1 = time.perf_counter()
                    client.gather(client.map(_noop, range(200), pure=False))
                    overhead = (time.perf_counter() - t1) / 200
                t1 = time.perf_counter()
                run_atlas(sub, out / f"scaling_{workers}", scheduler=addr, progress=False)
                w = time.perf_counter() - t1
                # the idle cluster stays up through its row's second baseline (1 % of a core)
                base = bracket()
            res["scaling"].append({"workers": workers, "wall_s": w, "runs_per_s": n_scaling / w,
                                   "warm_up_s": warm_s, "baseline_runs_per_s": base,
                                   "ratio_vs_one_core": (n_scaling / w) / base,
                                   **({"per_task_overhead_ms": overhead * 1e3}
                                      if overhead is not None else {})})
    window = 2.0 if smoke else IDLE_WINDOW
    res["idle_cluster_cpu_percent"] = {
        "window_s": window,
        "dask_defaults": _idle_cluster_cpu(out / "idle_defaults", False, window),
        "quiet": _idle_cluster_cpu(out / "idle_quiet", True, window)}
    res["one_core_runs_per_s_series"] = baselines
    res["parallel_ceiling"] = {**ceiling, "ratio_vs_one_core": ceiling["runs_per_s"]
                               / ceiling["baseline_runs_per_s"]}
    one = res["scaling"][0]
    # what the atlas adds to each chunk on one worker, beyond the compute of its runs
    res["scaling_chunk_runs"] = sum(b - a for a, b in sub_chunks[0])
    res["atlas_overhead_per_chunk_ms"] = (
        (one["wall_s"] - n_scaling / one["baseline_runs_per_s"]) / len(sub_chunks) * 1e3)
    return res


# -- memory of a 1,000,000-run atlas ------------------------------------------------------------
#: a short base scenario (SMC-III from t = 0, 1 s): many runs in little time, every part of the
#: atlas's path per run and per chunk exercised
SHORT_BASE = {"name": "bench_short", "description": "SMC-III from t = 0 for 1 s (atlas memory)",
              "plant": {"preset": "liu", "step": 0.01}, "duration": 1.0, "control_period": 0.01,
              "controllers": {"smc3": {"law": "smc3", "params": {
                  "target_speed": 3.0, "surface_gain": 0.3, "delta1": 0.01, "delta2": 0.00001,
                  "kappa": 1.0}}},
              "timeline": [{"time": 0.0, "activate": "smc3"}]}


def _memory_spec(folder: Path, runs: int) -> Path:
    """A spec of ``runs`` short runs: 100 WOB cells x runs/100 Monte Carlo strings."""
    base = folder / "bench_short.yaml"
    base.write_text(yaml.safe_dump(SHORT_BASE))
    cells = 100
    spec = {"name": f"memory_{runs}", "base": str(base), "controllers": ["smc3"],
            "grid": {"weight_on_bit": [20000.0 + 500.0 * i for i in range(cells)]},
            "uncertainty": {"samples": runs // cells, "seed": 9, "bounds_scale": 1.0}}
    path = folder / f"memory_{runs}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _watched(argv: list[str], log: Path, interrupt_at=None) -> dict:
    """Run the atlas command; sample the RSS of it (the client) and of its descendants (the
    workers) every 0.2 s; send SIGINT once ``interrupt_at()`` is true. Peak RSS [MiB], wall
    time, exit code."""
    import psutil
    t0 = time.perf_counter()
    with open(log, "w") as f:
        proc = processes.start_command([*SIGINT_DEFAULT, *argv], log=f)
    peak_client = peak_workers = 0
    interrupted = False
    try:
        ps = psutil.Process(proc.pid)
        while proc.poll() is None:
            try:
                peak_client = max(peak_client, ps.memory_info().rss)
                kids = ps.children(recursive=True)
                peak_workers = max([peak_workers, *(k.memory_info().rss for k in kids)])
            except psutil.Error:
                pass
            if interrupt_at and not interrupted and interrupt_at():
                proc.send_signal(signal.SIGINT)
                interrupted = True
            try:
                proc.wait(0.2)
            except subprocess.TimeoutExpired:
                pass
    finally:
        processes.stop(proc)
    return {"exit_code": proc.returncode, "wall_s": time.perf_counter() - t0,
            "client_peak_rss_mib": peak_client / 2**20,
            "worker_peak_rss_mib": peak_workers / 2**20, "interrupted": interrupted}


def bench_atlas_memory(smoke: bool, out: Path) -> dict:
    """Peak RSS of the atlas client and its workers over an atlas of 10,000 and of 1,000,000
    short runs (2 workers); the large one interrupted (SIGINT) at half its chunks and finished by
    ``--resume``; the rows of its ``atlas.csv`` counted."""
    from .atlas import default_chunk_size
    from .atlas_spec import load_spec
    exe = str(processes.find_executable("drill_studies", "atlas"))
    folder = Path(tempfile.mkdtemp(prefix="atlas_memory_", dir=out))
    sizes = (1000, 4000) if smoke else (10_000, 1_000_000)
    res: dict = {"duration_s": SHORT_BASE["duration"], "sizes": []}
    for runs in sizes:
        spec = _memory_spec(folder, runs)
        dest = folder / f"out_{runs}"
        argv = [exe, str(spec), "--out", str(dest), "--workers", "2", "--no-figures"]
        chunk = default_chunk_size(load_spec(str(spec)))
        n_chunks = -(-runs // chunk)
        row: dict = {"runs": runs, "chunk_size": chunk}
        res["chunk_size"] = chunk
        if runs == sizes[-1]:
            def half() -> bool:
                try:
                    return sum(1 for _ in (dest / "chunks").glob("*.seal")) >= n_chunks // 2
                except OSError:
                    return False
            row["first"] = _watched(argv, folder / f"atlas_{runs}_first.log", half)
            row["resumed"] = _watched([*argv, "--resume"], folder / f"atlas_{runs}_resume.log")
            parts = (row["first"], row["resumed"])
        else:
            row["first"] = _watched(argv, folder / f"atlas_{runs}.log")
            parts = (row["first"],)
        row["client_peak_rss_mib"] = max(p["client_peak_rss_mib"] for p in parts)
        row["worker_peak_rss_mib"] = max(p["worker_peak_rss_mib"] for p in parts)
        row["wall_s"] = sum(p["wall_s"] for p in parts)
        try:
            summary = json.loads((dest / "atlas.json").read_text())
            with open(dest / "atlas.csv") as f:
                row["csv_rows"] = sum(1 for _ in f) - 1
            row["atlas_json_runs"] = summary["runs"]
        except (OSError, ValueError, KeyError) as exc:
            row["error"] = f"{type(exc).__name__}: {exc}"
        res["sizes"].append(row)
    return res
