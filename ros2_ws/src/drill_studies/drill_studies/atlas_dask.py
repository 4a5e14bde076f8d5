"""The atlas on Dask ``distributed``: the client of an embedded LocalCluster (one worker process
per core, loopback only) or of a running scheduler, and the wait for its tasks that notices a
cluster left without workers.
"""
from __future__ import annotations

import asyncio
import math
import os
import time


class AtlasRunError(RuntimeError):
    """An atlas could not run (no workers, a task failed on every retry); the message says why."""


class AtlasUnreachable(AtlasRunError):
    """The scheduler named by ``--scheduler`` cannot be reached (exit 2: a bad argument)."""


#: wall time to connect to a running scheduler [s]
SCHEDULER_TIMEOUT = 10.0
#: times a task is run again when the worker running it is lost
TASK_RETRIES = 3
#: wall time without any worker before an atlas gives up [s]
WORKER_TIMEOUT = 60.0
#: glibc's allocator in the worker processes: freed memory kept for the next chunk (up to 128 MiB
#: free at the top of the heap) and arrays up to 32 MiB taken from the heap. Dask's nannies set
#: MALLOC_TRIM_THRESHOLD_=65536, which returns memory to the system at once and maps every array
#: over 128 KiB afresh: measured, a worker then faulted in about 4,600 pages a chunk, and each of
#: its chunks took 7 % longer than in one process (docs/benchmarks.md)
WORKER_ALLOCATOR = {"MALLOC_TRIM_THRESHOLD_": str(128 << 20),
                    "MALLOC_MMAP_THRESHOLD_": str(32 << 20)}
#: Dask settings of the atlas's cluster (:func:`cluster_environment` gives them as the environment
#: of a ``dask scheduler`` or ``dask worker``). The workers' statistical profiler samples every
#: thread's stack every 10 ms: measured, it cost a worker a tenth of its throughput. Each
#: process's event-loop health check (every 20 ms), system monitor (500 ms) and the workers'
#: memory monitor (100 ms) cost an idle cluster of 2 workers 4.5-7.9 % of a core, 0.9-1.5 % at
#: these intervals (docs/benchmarks.md, its idle-cluster figure); the atlas reads none of them,
#: and a chunk's records are tens of MB, so a memory check a second is enough. The workers'
#: allocator: :data:`WORKER_ALLOCATOR`. Dask's developer logs (each process's transition log,
#: event topics, and the recent messages of every batched stream, which hold each task's
#: arguments: the chunk's run-id ranges) keep the last ``low-level-log-length`` entries, 1000 by
#: default: bounded, but an atlas of 1,000 chunks and more fills them, and the client's RSS grew
#: by 14 MiB over 2,000 chunks and 23 MiB over 5,000 (docs/benchmarks.md, memory); 100 are kept.
CLUSTER_SETTINGS = {"distributed.worker.profile.enabled": False,
                    "distributed.admin.low-level-log-length": 100,
                    "distributed.admin.tick.interval": "1s",
                    "distributed.admin.system-monitor.interval": "2s",
                    "distributed.worker.memory.monitor-interval": "1s",
                    **{f"distributed.nanny.pre-spawn-environ.{name}": value
                       for name, value in WORKER_ALLOCATOR.items()}}
#: tasks submitted and not yet finished, per worker thread the cluster has when the atlas starts,
#: and at least MIN_IN_FLIGHT: each worker has its next chunks queued, and the client's and the
#: scheduler's memory do not grow with the atlas (the next chunk is submitted as one finishes)
IN_FLIGHT_PER_THREAD = 4
MIN_IN_FLIGHT = 32
#: wall time between looks at the scheduler's workers [s] (each look is a round trip to it)
WORKER_CHECK_PERIOD = 1.0


def cluster_environment() -> dict[str, str]:
    """:data:`CLUSTER_SETTINGS` as the environment of a ``dask scheduler`` or ``dask worker``
    (``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``, ..., and :data:`WORKER_ALLOCATOR`
    itself: a nanny passes the variables of its own environment on to its worker)."""
    env = {"DASK_" + key.upper().replace(".", "__").replace("-", "_"): str(value)
           for key, value in CLUSTER_SETTINGS.items()
           if not key.startswith("distributed.nanny.pre-spawn-environ.")}
    return {**env, **WORKER_ALLOCATOR}


def client_of(workers: int | None, scheduler: str | None, timeout: float = SCHEDULER_TIMEOUT):
    """(client, cluster): of the running ``scheduler``, or of a new LocalCluster of ``workers``
    processes (default: one per core); cluster None for a running scheduler."""
    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            with dask.config.set(CLUSTER_SETTINGS):  # the client's own logs
                return Client(scheduler, timeout=timeout), None
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise AtlasUnreachable(f"cannot reach the Dask scheduler {scheduler!r} within "
                                   f"{timeout:g} s: {exc}") from None
    n = workers or os.cpu_count() or 1
    # loopback only: the cluster's scheduler and workers never listen beyond this machine
    # (the HTTP servers too: Dask starts them without a dashboard, on every interface unless told)
    try:
        with dask.config.set(CLUSTER_SETTINGS):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                   worker_dashboard_address="127.0.0.1:0", silence_logs=40)
            client = Client(cluster)
    except KeyboardInterrupt:
        # a signal during start-up leaves a half-built cluster that Dask's exit hook cannot close
        # (its workers end with this process): the hook would only print a traceback
        import atexit

        from distributed.deploy.spec import close_clusters
        atexit.unregister(close_clusters)
        raise
    return client, cluster


def in_flight_limit(client) -> int:
    """Most chunks in flight at once on the client's cluster as it is now
    (:data:`IN_FLIGHT_PER_THREAD` per worker thread, at least :data:`MIN_IN_FLIGHT`)."""
    try:
        threads = sum(client.nthreads().values())
    except (OSError, TimeoutError):  # a lost scheduler: the wait on the tasks reports it
        threads = 0
    return max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * threads)


def completed(client, futures: dict, scheduler: str | None):
    """Futures of ``futures`` as they finish (the caller removes each one it is given and may add
    new ones: the wait is on what the dict holds); AtlasRunError once no worker has been
    connected for WORKER_TIMEOUT (a lost worker's task is retried on another, but with none left
    nothing would ever finish)."""
    import distributed
    alone_since = None
    checked = -math.inf
    while futures:
        try:
            # distributed.wait waits through the current client: inside a caller's own `with
            # Client(...)` that is the caller's, which these futures never wake (each result
            # would then wait for the timeout)
            with client.as_current():
                done, _ = distributed.wait(list(futures), timeout=1.0,
                                           return_when="FIRST_COMPLETED")
        except TimeoutError:  # nothing finished within the second: look at the workers, wait again
            done = set()
        # any error here means the client gave up on its scheduler
        except (Exception, asyncio.CancelledError) as exc:  # noqa: BLE001
            raise AtlasRunError(f"lost the Dask scheduler {scheduler or '(local)'} "
                                f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]}); "
                                "--resume finishes the atlas") from None
        yield from done
        if time.monotonic() - checked < WORKER_CHECK_PERIOD:
            continue
        checked = time.monotonic()
        try:
            workers = len(client.scheduler_info().get("workers", {}))
        except (OSError, TimeoutError) as exc:
            raise AtlasRunError(f"lost the Dask scheduler {scheduler or '(local)'}: {exc}; "
                                f"--resume finishes the atlas") from None
        if workers:
            alone_since = None
        elif alone_since is None:
            alone_since = time.monotonic()
        elif time.monotonic() - alone_since > WORKER_TIMEOUT:
            raise AtlasRunError(f"no Dask worker connected to {scheduler or 'the local cluster'} "
                                f"for {WORKER_TIMEOUT:g} s, {len(futures)} chunk(s) in flight; "
                                "--resume finishes the atlas")


def start_scheduler_and_workers(group, workers: int = 1, quiet: bool = True) -> str:
    """A ``dask scheduler`` and a ``dask worker`` of ``workers`` processes (one thread each, with
    :data:`CLUSTER_SETTINGS` unless not ``quiet``), loopback only, started in ``group`` (a
    :class:`drill_bringup.processes.Group`, which stops them by PID); the scheduler's address."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    env = cluster_environment() if quiet else None
    group.start_module("scheduler", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                       "--port", str(port), "--dashboard-address", "127.0.0.1:0", env=env)
    group.start_module("worker", "distributed.cli.dask_worker", addr, "--nthreads", "1",
                       "--nworkers", str(workers), "--host", "127.0.0.1",
                       "--dashboard-address", "127.0.0.1:0", env=env)
    return addr
