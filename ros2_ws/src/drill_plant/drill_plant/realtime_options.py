"""Process options a rig's realtime simulator uses to keep its period: CPU affinity, a real-time
scheduling class, garbage-collector control.

Each is off by default. Affinity and the collector need no privilege; ``SCHED_FIFO`` needs root
or ``CAP_SYS_NICE`` (or an ``rtprio`` limit), and where it is refused the run goes on under the
normal scheduler with a warning. :func:`apply_realtime_options` returns what it did as log lines,
so the node says what it runs with.

* ``cpu_affinity``: the CPUs the process may run on (``sched_setaffinity``); keeping the plant on
  one core keeps its cache and avoids migrations.
* ``realtime_priority``: 1-99 puts the process in ``SCHED_FIFO`` at that priority: it runs as
  soon as it is runnable, ahead of every normal process (the kernel's RT throttling still leaves
  the others 5 % of each second).
* ``gc``: ``default``; ``freeze`` moves every object alive after start-up to a permanent
  generation (``gc.freeze``), so a collection during the run scans only what the run made;
  ``off`` disables the automatic collector for the run (one ``gc.collect`` runs just before;
  the plant's steady state makes no reference cycles, and the process ends with the run).
"""
from __future__ import annotations

import gc
import os
from typing import Sequence

GC_MODES = ("default", "freeze", "off")


class RealtimeOptionError(ValueError):
    """An option's value is invalid (the message names it)."""


def check_realtime_options(cpu_affinity: Sequence[int], realtime_priority: int,
                           gc_mode: str) -> None:
    """Raise :class:`RealtimeOptionError` for a value no process could take."""
    cpus = os.cpu_count() or 1
    bad = [c for c in cpu_affinity if not 0 <= int(c) < cpus]
    if bad:
        raise RealtimeOptionError(f"cpu_affinity: CPU(s) {bad} not on this machine "
                                  f"(CPUs 0-{cpus - 1})")
    if not 0 <= int(realtime_priority) <= 99:
        raise RealtimeOptionError(f"realtime_priority must be 0 (off) or 1-99 (SCHED_FIFO), got "
                                  f"{realtime_priority}")
    if gc_mode not in GC_MODES:
        raise RealtimeOptionError(f"gc must be one of {', '.join(GC_MODES)}, got {gc_mode!r}")


def apply_realtime_options(cpu_affinity: Sequence[int], realtime_priority: int,
                           gc_mode: str) -> tuple[list[str], list[str]]:
    """Apply the options to this process (validated first).

    Returns
    -------
    (applied, refused) : lists of str
        One line for each option set, and one for each the system refused (the run goes on
        without it).
    """
    check_realtime_options(cpu_affinity, realtime_priority, gc_mode)
    applied, refused = [], []
    if cpu_affinity:
        try:
            os.sched_setaffinity(0, {int(c) for c in cpu_affinity})
            applied.append(f"CPU affinity {sorted(os.sched_getaffinity(0))}")
        except OSError as exc:
            refused.append(f"cpu_affinity {list(cpu_affinity)} refused: {exc.strerror}")
    if realtime_priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(realtime_priority)))
            applied.append(f"SCHED_FIFO priority {realtime_priority}")
        except OSError as exc:
            refused.append(f"realtime_priority {realtime_priority} refused ({exc.strerror}: "
                           "SCHED_FIFO needs root, CAP_SYS_NICE or an rtprio limit); normal "
                           "scheduling")
    if gc_mode == "freeze":
        gc.collect()
        gc.freeze()
        applied.append(f"gc frozen ({gc.get_freeze_count()} start-up objects not scanned again)")
    elif gc_mode == "off":
        gc.collect()
        gc.disable()
        applied.append("automatic gc off for the run")
    return applied, refused
