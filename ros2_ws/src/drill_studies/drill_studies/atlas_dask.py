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
#: the Dask setting that turns the workers' statistical profiler off (environment of a ``dask
#: worker``: DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False)
NO_PROFILER = {"distributed.worker.profile.enabled": False}
#: tasks submitted and not yet finished, per worker thread the cluster has when the atlas starts,
#: and at least MIN_IN_FLIGHT: each worker has its next chunks queued, and the client's and the
#: scheduler's memory do not grow with the atlas (the next chunk is submitted as one finishes)
IN_FLIGHT_PER_THREAD = 4
MIN_IN_FLIGHT = 32
#: wall time between looks at the scheduler's workers [s] (each look is a round trip to it)
WORKER_CHECK_PERIOD = 1.0


def client_of(workers: int | None, scheduler: str | None, timeout: float = SCHEDULER_TIMEOUT):
    """(client, cluster): of the running ``scheduler``, or of a new LocalCluster of ``workers``
    processes (default: one per core); cluster None for a running scheduler."""
    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, timeout=timeout), None
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise AtlasUnreachable(f"cannot reach the Dask scheduler {scheduler!r} within "
                                   f"{timeout:g} s: {exc}") from None
    n = workers or os.cpu_count() or 1
    # loopback only: the cluster's scheduler and workers never listen beyond this machine
    # (the HTTP servers too: Dask starts them without a dashboard, on every interface unless told)
    try:
        # the workers' statistical profiler samples every thread's stack every 10 ms: measured, it
        # cost a worker a tenth of its throughput (docs/benchmarks.md); the atlas does not use it
        with dask.config.set(NO_PROFILER):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                   worker_dashboard_address="127.0.0.1:0", silence_logs=40)
    except KeyboardInterrupt:
        # a signal during start-up leaves a half-built cluster that Dask's exit hook cannot close
        # (its workers end with this process): the hook would only print a traceback
        import atexit

        from distributed.deploy.spec import close_clusters
        atexit.unregister(close_clusters)
        raise
    return Client(cluster), cluster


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


def start_scheduler_and_workers(group, workers: int = 1) -> str:
    """A ``dask scheduler`` and a ``dask worker`` of ``workers`` processes (one thread each, no
    profiler: :data:`NO_PROFILER`), loopback only, started in ``group`` (a
    :class:`drill_bringup.processes.Group`, which stops them by PID); the scheduler's address."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    group.start_module("scheduler", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                       "--port", str(port), "--dashboard-address", "127.0.0.1:0")
    group.start_module("worker", "distributed.cli.dask_worker", addr, "--nthreads", "1",
                       "--nworkers", str(workers), "--host", "127.0.0.1",
                       "--dashboard-address", "127.0.0.1:0",
                       env={"DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"})
    return addr
