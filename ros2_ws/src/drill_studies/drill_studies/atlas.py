"""Robustness atlas: ``ros2 run drill_studies atlas SPEC.yaml --out DIR [--workers N] [--scheduler
ADDR] [--resume]``.

Every controller of the spec across its grid (and Monte Carlo over the true plant), through
the batched closed loop (:mod:`drill_plant.closed_loop`), on Dask ``distributed``: an
embedded LocalCluster (one worker process per core) or a running scheduler. A task is a
chunk of runs of one string size; its rows are written to ``DIR/chunks/`` as it finishes, so
an interrupted atlas loses at most the chunks in flight and ``--resume`` completes it.

Outputs: ``atlas.csv`` (one row per run, sorted by run id), ``atlas.json`` (spec, versions,
git revision, wall time, success rates with 95 % Wilson intervals per controller and per
cell) and figures (``--figures``, default on): success-rate maps, settling-time
distributions, example failures.

``settled``: bit and table speed inside the settling bands of drill_controller.metrics
(|w_t - W_d| < 0.05, |w_b - W_d| < 0.01 rad/s) over the whole last 20 s. ``utr``:
(W_d - min bit speed over the last 20 s) / W_d (Aarsnes & van de Wouw 2019).
"""
from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from drill_plant.progress import Progress

from .atlas_runs import run_chunk
from .atlas_spec import AtlasSpec, AtlasSpecError, load_spec
from .atlas_dask import (SCHEDULER_TIMEOUT, TASK_RETRIES, AtlasRunError,
                         AtlasUnreachable, client_of, completed, in_flight_limit)
from .atlas_table import SuccessCounter, chunk_is_sound, merged_rows, write_rows
from drill_tools.provenance import git_revision, machine
from drill_plant.tool_main import interruptible, tool_description

METRICS = ["settled", "settling_time", "stick_events_after_switch_on", "ssi_last_window", "utr",
           "bit_speed_mean_last_window", "torque_peak_to_peak", "torque_total_variation_per_s",
           "diverged"]
#: most runs per task: a chunk of 100 of the benchmark's runs (200 s at 10 ms) is a third of a
#: second of work, a hundred times what Dask's scheduler, client and worker spend on a task
#: (measured: chunks of 100 gave 2 workers 1.90x one core where chunks of 50 gave 1.82x)
DEFAULT_CHUNK = 100
#: an atlas of few runs is cut into at least this many chunks (smaller ones), so that its runs
#: spread over the workers: 4 chunks for each core of a 2-core machine
MIN_CHUNKS = 8


def default_chunk_size(spec: AtlasSpec) -> int:
    """Runs per task when none is given: :data:`DEFAULT_CHUNK`, or fewer so that the atlas has
    :data:`MIN_CHUNKS` chunks (a function of the spec alone: a resume finds the same chunks)."""
    return max(1, min(DEFAULT_CHUNK, -(-spec.n_runs // MIN_CHUNKS)))


# -- chunks and files ------------------------------------------------------------
Ranges = list[tuple[int, int]]


def chunks_of(spec: AtlasSpec, runs: list[dict[str, Any]],
              size: int) -> list[list[dict[str, Any]]]:
    """Runs grouped by string size and control period (a batch needs one of each), then cut into
    chunks of ``size``: fixed by the spec."""
    by_size: dict[tuple[int, float], list[dict[str, Any]]] = {}
    for r in runs:
        n = spec.plant_parameters({k: r[k] for k in spec.grid_keys}).n_bodies
        by_size.setdefault((n, float(r["control_period"])), []).append(r)
    out = []
    for n in sorted(by_size):
        group = by_size[n]
        out += [group[i:i + size] for i in range(0, len(group), size)]
    return out


def chunk_ranges(spec: AtlasSpec, size: int) -> list[Ranges]:
    """The chunks of :func:`chunks_of` of every run of the spec, each as run-id ranges
    [start, stop), made without the runs: an atlas of any size is planned in the memory of its
    chunk count."""
    cells, per = spec.cells(), max(spec.samples, 1)
    groups: dict[tuple[int, float], Ranges] = {}
    for i, name in enumerate(spec.controllers):
        period = float(spec.control_period(name))
        for ci, cell in enumerate(cells):
            start = (i * len(cells) + ci) * per
            groups.setdefault((spec.plant_parameters(cell).n_bodies, period), []).append(
                (start, start + per))
    out: list[Ranges] = []
    for key in sorted(groups):
        chunk: Ranges = []
        room = size
        for start, stop in groups[key]:
            while start < stop:
                take = min(room, stop - start)
                if chunk and chunk[-1][1] == start:
                    chunk[-1] = (chunk[-1][0], start + take)
                else:
                    chunk.append((start, start + take))
                start, room = start + take, room - take
                if not room:
                    out.append(chunk)
                    chunk, room = [], size
        if chunk:
            out.append(chunk)
    return out


def run_ids(ranges: Ranges) -> list[int]:
    """The run ids of a chunk's ranges, in order."""
    return [i for start, stop in ranges for i in range(start, stop)]


def run_chunk_ranges(spec: AtlasSpec, ranges: Ranges) -> list[dict[str, Any]]:
    """A Dask task: the rows of the runs of a chunk given by its run-id ranges (the worker makes
    the runs: a task carries two integers a range)."""
    return run_chunk(spec, spec.runs_in(ranges))


def columns_of(spec: AtlasSpec) -> list[str]:
    """The CSV columns of a spec's rows: identity, grid keys, sample, drawn parameters, metrics."""
    return ["run_id", "controller", "control_period", *spec.grid_keys, "sample",
            *spec.sampled_parameters(), *METRICS]


def write_chunk(cdir: Path, index: int, columns: list[str], ids: list[int],
                rows: list[dict[str, Any]]) -> None:
    """A chunk's rows, then its seal (row count, run ids, SHA-256): a resume trusts a chunk only
    when the file matches its seal and the seal the runs the spec gives the chunk."""
    if [int(r["run_id"]) for r in rows] != ids:
        raise AtlasRunError(f"chunk {index}: a task returned runs "
                            f"{[r['run_id'] for r in rows][:5]}..., expected {ids[:5]}...")
    digest, _ = write_rows(cdir / f"chunk_{index:05d}.csv", columns, rows)
    seal = {"rows": len(rows), "run_ids": ids, "sha256": digest}
    tmp = cdir / f"chunk_{index:05d}.seal.tmp"
    tmp.write_text(json.dumps(seal))
    os.replace(tmp, cdir / f"chunk_{index:05d}.seal")


def _sorted_streams(chunks: list[Ranges]) -> list[list[int]]:
    """The chunks cut into streams whose run ids increase (a string size's chunks, in order), for
    a merge that holds one row of each."""
    streams: list[list[int]] = []
    last = None
    for i, ranges in enumerate(chunks):
        if last is None or ranges[0][0] < last:
            streams.append([])
        streams[-1].append(i)
        last = ranges[-1][1]
    return streams


# -- running -----------------------------------------------------------------------
def run_atlas(spec: AtlasSpec, out: Path, workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, chunk_size: int | None = None, progress: bool = True,
              stop_after: int | None = None,
              scheduler_timeout: float = SCHEDULER_TIMEOUT) -> dict[str, Any]:
    """Run (or finish) an atlas into ``out``; return the summary written to atlas.json.

    The client holds the chunks' run-id ranges and one chunk's rows at a time: rows go to sealed
    chunk files as tasks finish, and ``atlas.csv`` and the success rates are made by a streamed
    merge of those files. ``chunk_size`` (runs per task) defaults to the resumed atlas's, else to
    :func:`default_chunk_size`. ``stop_after`` ends after that many chunks have been written (an
    interrupted atlas, for tests).
    """
    t0 = time.perf_counter()
    columns = columns_of(spec)
    cdir = out / "chunks"
    marker = out / "atlas_spec.json"
    if resume:
        if not marker.exists():
            raise AtlasSpecError(f"--resume: {out} holds no atlas to resume")
        try:
            prev = json.loads(marker.read_text())
        except (OSError, ValueError) as exc:
            raise AtlasSpecError(f"--resume: {marker} is not an atlas marker ({exc}); start "
                                 "afresh without --resume")
        if chunk_size is None and isinstance(prev, dict):
            chunk_size = prev.get("chunk_size")
        if (not isinstance(prev, dict) or prev.get("digest") != spec.digest()
            or not isinstance(chunk_size, int) or prev.get("chunk_size") != chunk_size):
            raise AtlasSpecError(f"--resume: {out} holds an atlas of another spec, base scenario, "
                                 "preset, code version or chunk size (digest "
                                 f"{prev.get('digest') if isinstance(prev, dict) else None}, now "
                                 f"{spec.digest()}); start afresh without --resume")
    if chunk_size is None:
        chunk_size = default_chunk_size(spec)
    chunks = chunk_ranges(spec, chunk_size)
    # a chunk is trusted only when it matches its seal; anything else is computed again
    todo = [i for i in range(len(chunks))
            if not (resume and chunk_is_sound(cdir, i, run_ids(chunks[i]), columns))]
    # the scheduler is reached before anything is written: an unreachable one leaves no folder
    # behind
    client, cluster = client_of(workers, scheduler, scheduler_timeout) if todo else (None, None)
    if not resume and cdir.exists():
        shutil.rmtree(cdir)
    cdir.mkdir(parents=True, exist_ok=True)
    marker.write_text(json.dumps({"digest": spec.digest(), "chunk_size": chunk_size,
                                  "spec": spec.source}, indent=1, default=str))
    for i in todo:
        for suffix in (".csv", ".seal"):
            (cdir / f"chunk_{i:05d}{suffix}").unlink(missing_ok=True)
    sizes = [sum(stop - start for start, stop in c) for c in chunks]
    pending = set(todo)
    bar = Progress("atlas", sum(sizes), "runs",
                   sum(n for i, n in enumerate(sizes) if i not in pending)) if progress else None
    written = 0
    if todo:
        try:
            try:
                client.wait_for_workers(1, timeout=120)
            except (TimeoutError, OSError) as exc:
                raise AtlasRunError(f"no Dask worker joined {scheduler or 'the local cluster'} "
                                    "within 120 s") from exc
            # the spec is sent once (scattered), each task names its chunk's run-id ranges; a lost
            # worker's task runs again; at most in_flight_limit() tasks are out at a time
            spec_future = client.scatter(spec, broadcast=True)
            queue, futures = iter(todo), {}

            def submit_next() -> None:
                i = next(queue, None)
                if i is not None:
                    futures[client.submit(run_chunk_ranges, spec_future, chunks[i], pure=False,
                                          retries=TASK_RETRIES)] = i
            for _ in range(in_flight_limit(client)):
                submit_next()
            for fut in completed(client, futures, scheduler):
                i = futures.pop(fut)
                submit_next()
                try:
                    rows = fut.result()
                # any error of a task is reported in one line
                except (Exception, asyncio.CancelledError) as exc:  # noqa: BLE001
                    why = f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}"
                    if isinstance(exc, (OSError, asyncio.CancelledError)) or "Cancelled" in type(
                        exc).__name__:
                        # the connection, not the task: the scheduler went away while the chunk ran
                        raise AtlasRunError(f"lost the Dask scheduler {scheduler or '(local)'} "
                                            f"({why}); --resume finishes the atlas") from None
                    raise AtlasRunError(f"chunk {i} failed after {TASK_RETRIES} retries ({why}); "
                                        "the chunks written so far stay, --resume finishes the "
                                        "atlas") from None
                write_chunk(cdir, i, columns, run_ids(chunks[i]), rows)
                del rows, fut  # a finished chunk is on disk: the client keeps nothing of it
                written += 1
                if bar:
                    bar.advance(sizes[i])
                if stop_after is not None and written >= stop_after:
                    for f in futures:
                        f.cancel()
                    return {}
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    counter = SuccessCounter(spec)
    rows = merged_rows([[cdir / f"chunk_{i:05d}.csv" for i in stream]
                        for stream in _sorted_streams(chunks)])
    n_rows = write_rows(out / "atlas.csv", columns, counter.counted(rows))[1]
    result = {"name": spec.name, "spec": spec.source, "runs": n_rows, "chunks": len(chunks),
              "chunk_size": chunk_size, "wall_s": time.perf_counter() - t0,
              "workers": workers or (None if scheduler else os.cpu_count()),
              "scheduler": scheduler, "git_revision": git_revision(), "machine": machine(),
              "controllers": counter.summary()}
    (out / "atlas.json").write_text(json.dumps(result, indent=1, default=str))
    return result


@interruptible("atlas", "the chunks written so far stay; --resume finishes the atlas")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies atlas SPEC --out DIR``: exit 0 done, 1 a run error, 2 a bad spec or
    option."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("spec", help="atlas spec (YAML file, or the name of a shipped one: nominal, "
                                 "uncertainty, strings, drive)")
    ap.add_argument("--samples", type=int, default=None, help="override uncertainty.samples")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--workers", type=int, default=None,
                    help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--scheduler", default=None,
                    help="address of a running Dask scheduler (tcp://host:8786)")
    ap.add_argument("--scheduler-timeout", type=float, default=SCHEDULER_TIMEOUT, metavar="S",
                    help=f"longest wait to reach --scheduler [s] (default {SCHEDULER_TIMEOUT:g})")
    ap.add_argument("--resume", action="store_true", help="finish an interrupted atlas in --out")
    ap.add_argument("--chunk-size", type=int, default=None,
                    help=f"runs per task (default: {DEFAULT_CHUNK}, or fewer to make "
                    f"{MIN_CHUNKS} chunks; with --resume, the atlas's own)")
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    # Dask logs a lost connection with its traceback (and its event loop, through asyncio and
    # tornado, a task cut short by an interrupt); the atlas says what happened in one line
    import logging

    import distributed  # noqa: F401 - configures its loggers on import: quietened after it
    for name in ("distributed", "distributed.client", "distributed.comm", "distributed.core",
                 "asyncio", "tornado.application"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    if (args.workers is not None and args.workers < 1
            or args.chunk_size is not None and args.chunk_size < 1):
        print("atlas: --workers and --chunk-size must be >= 1", file=sys.stderr)
        return 2
    if args.workers is not None and args.scheduler:
        print("atlas: --workers sizes the local cluster; with --scheduler the scheduler's workers "
              "run the tasks", file=sys.stderr)
        return 2
    if not 0 < args.scheduler_timeout <= 3600:
        print(f"atlas: --scheduler-timeout must be in (0, 3600] s, got {args.scheduler_timeout}",
              file=sys.stderr)
        return 2
    if args.samples is not None and args.samples < 0:
        print(f"atlas: --samples must be >= 0, got {args.samples}", file=sys.stderr)
        return 2
    try:
        spec = load_spec(args.spec, args.samples)
        out = Path(args.out)
        summary_ = run_atlas(spec, out, args.workers, args.scheduler, args.resume, args.chunk_size,
                             scheduler_timeout=args.scheduler_timeout)
    except AtlasSpecError as exc:
        print(f"atlas: {exc}", file=sys.stderr)
        return 2
    except AtlasUnreachable as exc:
        print(f"atlas: {exc}", file=sys.stderr)
        return 2
    except AtlasRunError as exc:
        print(f"atlas: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # a full disk, a folder that cannot be written
        print(f"atlas: cannot write {exc.filename or args.out}: {exc.strerror or exc}; the chunks "
              "written so far stay, --resume finishes the atlas", file=sys.stderr)
        return 1
    if not args.no_figures:
        from .atlas_figures import make_figures
        for p in make_figures(spec, out):
            print(f"figure: {p}")
    for name, s in summary_["controllers"].items():
        lo, hi = s["wilson95"]
        print(f"{name}: settled {s['settled']}/{s['runs']} = {100 * s['rate']:.1f} % "
              f"[{100 * lo:.1f}, {100 * hi:.1f}] (95 % Wilson), diverged {s['diverged']}")
    print(f"atlas: {summary_['runs']} runs in {summary_['wall_s']:.1f} s -> {out / 'atlas.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
