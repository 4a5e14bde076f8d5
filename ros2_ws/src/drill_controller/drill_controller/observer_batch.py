"""The string observer for a batch of runs that share one covariance (no ROS).

:class:`~drill_controller.observer.StringObserver` is the filter of one run. In an atlas cell the
runs differ only in their true strings: the filter's model (the nominal string the controller may
know), its noise settings, and the instants of its surface readings and telemetry frames (the
link's schedule and its lost frames depend on the link's settings and seed, not on the values)
are the same in every run. A Kalman filter's covariance and gains depend on those alone, never
on the values measured, so the runs share one covariance sequence and each keeps only its state
estimate: one covariance step serves the batch, and each state step is a row of a matrix
product. :class:`BatchObserver` is that filter, step for step the same as
:meth:`StringObserver.step` (the same predictions, the same sequential updates in the same
order, the same re-filtering from a delayed frame's sample step), compiled
(``drill_plant._hybrid_core``: ``covariance_step`` for the shared covariance, ``state_pass`` for
the runs' estimates, and for the common step with no frame to filter ``sensed_step``, which also
reads the sensors and steps the laws). The arithmetic is the same, summed in another order: the
estimates agree to rounding (tested). The gains of a batch can be kept (``record``) and replayed
by the next batch of the same filter and schedule (``plan``), which then computes no covariance.

What a shared covariance cannot follow is a run of its own: a run whose innovations say its
filter diverged (the one-run filter restarts it) or whose reading is not finite (the one-run
filter skips that update). Such a run is marked in :attr:`BatchObserver.alone` (judged when
asked); its estimates from the step it happened at on are not the one-run filter's, and the
caller runs it again alone (:func:`drill_controller.sensed_batch.run_sensed_batch` does).
"""
from __future__ import annotations

import math
import numpy as np

from drill_plant.closed_loop import require_core
from drill_plant.telemetry import Frame

from .observer import StringObserver, initial_covariance, usable_frame


NIS_BLOCK = 1024  # rows of the innovation history allocated at once
_NO_VALUES = np.zeros((0, 1))


class BatchObserver:
    """The filter of ``batch`` runs on one model and one measurement schedule (module docstring).

    Parameters
    ----------
    one : StringObserver
        The filter of one run whose model, noise and settings every run shares (not stepped here).
    batch : int
        Number of runs B.
    plan : dict, optional
        The gains of an earlier batch of the same filter and schedule (its ``record``), for every
        step this batch will take: the covariance is then not computed again (bit for bit the same
        gains).
    record : dict, optional
        Filled with this batch's gains, step by step, for a later ``plan``.
    """

    def __init__(self, one: StringObserver, batch: int, plan: dict | None = None,
                 record: dict | None = None) -> None:
        self.n, self.period, self.batch = one.n, one.period, int(batch)
        self.size = size = 2 * self.n + 1
        self._plan, self._record = plan, (None if plan is not None else record)
        self.ad, self.bd = np.ascontiguousarray(one.ad), np.ascontiguousarray(one.bd)
        self.qd, self.r_surface = np.ascontiguousarray(one.qd), np.ascontiguousarray(one.r_surface)
        self.r_frame = np.array([[one.frame_variance.get("bit_speed", 1e-4)]])
        self.keep, self.settings, self._window = one.keep, one.settings, one._window
        self._identity = one._identity
        self._core = require_core()
        # the compiled covariance step is O(size^3) in plain loops: for the lumped strings of a
        # study
        self._compiled = size <= 64
        self._surface_index = np.array([0, self.n], dtype=np.int8)
        self._bit_index = np.array([2 * self.n - 1], dtype=np.int8)
        self._no_offsets, self._no_frame_gains = np.zeros(0), np.zeros((0, size))
        # runs with a frame value that was not finite
        self._flagged = np.zeros(self.batch, dtype=bool)
        self.counters = dict.fromkeys(("frames_used", "frames_rejected", "frames_out_of_order",
                                       "frames_too_old"), 0)
        self.x = np.zeros((self.batch, size))
        self.p = initial_covariance(self.n)
        # the last ``keep`` steps: each run's prior and reading in rings (slot k % keep), and by
        # step the prior covariance and the frames filed there (frame, each run's value)
        self.priors = np.zeros((self.keep, self.batch, size))
        self.readings = np.zeros((self.keep, self.batch, 3))
        self.steps: dict[int, list] = {}
        self._last = -1
        self._nis_blocks: list[np.ndarray] = []  # every step's normalised table-speed innovations
        self._nis_count = 0
        self._newest_sample = -math.inf
        self._open: tuple = ()

    def _update(self, p, index: np.ndarray, r: np.ndarray, prior_out=None, predict: bool = False):
        """(gain, posterior, innovation variance) of observing the states ``index`` with noise
        ``r``, after predicting ``p`` one period when ``predict`` (the prior then goes to
        ``prior_out``): the numpy step, for filters too large for the compiled one."""
        m = len(index)
        if predict:
            p = self.ad @ p @ self.ad.T + self.qd
            if prior_out is not None:
                prior_out[:] = p
        idx = list(index)
        hp = p[idx, :]
        s = hp[:, idx] + r
        gain = np.ascontiguousarray(np.linalg.solve(s, hp).T)
        ikh = self._identity.copy()
        ikh[:, idx] -= gain
        return gain, ikh @ p @ ikh.T + gain @ r @ gain.T, float(s[m - 1, m - 1])

    def _covariance_pass(self, k: int, first: int, predict_first: bool):
        """The covariance from step ``first`` to ``k``, each step's prior stored: the plan entry
        (first, surface gains (T, size, 2), frame offsets (F,), frame gains (F, size), the
        table-speed innovation variance at k) and the posterior."""
        size = self.size
        # the common step, without a frame
        if first == k and not self.steps[k][1] and self._compiled:
            st = self.steps[k]
            st[0], post, gains = np.empty((size, size)), np.empty((size,
                                                                   size)), np.empty((1, size, 2))
            innovation = self._core.covariance_step(size, int(predict_first), self.p, self.ad,
                                                    self.qd, self._surface_index, self.r_surface,
                                                    st[0], post, gains[0])
            return (first, gains, self._no_offsets, self._no_frame_gains, innovation), post
        if self._compiled:  # a pass over delayed frames: one compiled call
            counts = np.array([len(self.steps[i][1]) for i in range(first, k + 1)], dtype=float)
            steps, n_frames = len(counts), int(counts.sum())
            priors, gains = np.empty((steps, size, size)), np.empty((steps, size, 2))
            frame_gains, post = np.empty((n_frames, size)), np.empty((size, size))
            start = self.p if first == k else self.steps[first][0]
            innovation = self._core.covariance_pass(size, steps, int(predict_first), n_frames,
                                                    start, self.ad, self.qd, self._surface_index,
                                                    self.r_surface, counts, self._bit_index,
                                                    self.r_frame, priors, gains, frame_gains, post)
            for j, i in enumerate(range(first, k + 1)):
                if j > 0 or first == k:
                    self.steps[i][0] = priors[j]
            offsets = np.repeat(np.arange(steps, dtype=float), counts.astype(int))
            return (first, gains, offsets, frame_gains, innovation), post
        gains = np.empty((k - first + 1, size, 2))
        offsets, frame_gains = [], []
        p = self.p if first == k else self.steps[first][0]
        innovation = math.nan
        for j, i in enumerate(range(first, k + 1)):
            st = self.steps[i]
            predict = i > first or predict_first
            if predict or st[0] is None:
                st[0] = np.empty((size, size))
                if not predict:
                    st[0][:] = p
            gain, p, innovation = self._update(p, self._surface_index, self.r_surface, st[0]
                                               if predict else None, predict)
            gains[j] = gain
            for _frame in st[1]:
                g, p, _ = self._update(p, self._bit_index, self.r_frame)
                offsets.append(float(j))
                frame_gains.append(g[:, 0])
        entry = (first, gains, np.array(offsets), np.array(frame_gains).reshape(-1, size),
                 innovation)
        return entry, p

    def _usable(self, frame: Frame) -> bool:
        usable, self._newest_sample = usable_frame(frame, self.counters, self._newest_sample)
        return usable

    def step(self, k: int, reading: np.ndarray,
             frames: list[tuple[Frame, np.ndarray]] = ()) -> np.ndarray:
        """Control instant ``k`` of every run, as :meth:`StringObserver.step` (:meth:`open` then
        :meth:`filter`).

        Parameters
        ----------
        k : int
            Period index.
        reading : ndarray (B, 3)
            Each run's surface reading: table angle [rad], table speed [rad/s], drive torque [N m].
        frames : list of (Frame, ndarray (B,))
            The frames that arrived since the last instant (the link's schedule, the same in every
            run) with each run's decoded bit speed [rad/s].

        Returns
        -------
        ndarray (B, 2N + 1)
            Each run's estimate: angles, speeds, bit torque.
        """
        return self.filter(k, reading, self.open(k, frames))

    def open(self, k: int, frames: list[tuple[Frame, np.ndarray]] = ()) -> tuple:
        """The part of step ``k`` that needs no reading: frames filed at their sample steps, and
        the covariance (computed, or taken from the plan).

        Returns
        -------
        tuple
            The pass's arguments of ``drill_plant._hybrid_core.state_pass`` and ``sensed_step``
            (keep ... innovation, then the estimate and innovation buffers): a caller doing the
            step itself writes the reading into the rings' slot ``k % keep`` (``sensed_step`` does)
            and hands the estimate to :meth:`close`; or :meth:`filter` does it from the readings.
        """
        usable = [(f, v) for f, v in frames if self._usable(f)]
        # usable by the schedule, but a run's value is not finite: its own filter
        for _f, v in usable:
            if not np.isfinite(v).all():
                self._flagged |= ~np.isfinite(v)
        predict = self._last >= 0
        self.steps[k] = [None, []]
        self.steps.pop(k - self.keep, None)
        first = k
        for f, v in usable:
            j = int(round(f.sample_time / self.period))
            if j not in self.steps:
                self.counters["frames_too_old"] += 1
                continue
            self.steps[j][1].append((f, v))
            self.counters["frames_used"] += 1
            first = min(first, j)
        if self._plan is not None:
            if k not in self._plan:
                raise RuntimeError(f"observer plan has no step {k}")
            entry, p = self._plan[k], None
            if entry[0] != first:
                raise RuntimeError(
                    f"observer plan of step {k} starts at {entry[0]}, the frames at {first}")
        else:
            entry, p = self._covariance_pass(k, first, predict and first == k)
            if self._record is not None:
                self._record[k] = entry
        n_frames = len(entry[2])
        values = _NO_VALUES if not n_frames else np.ascontiguousarray(
            [v for i in range(first, k + 1) for _f, v in self.steps[i][1]])
        self._open = (k, p)
        return (self.keep, first, k, int(predict and first == k), n_frames, self.x, self.priors,
                self.readings, self.ad, self.bd, entry[1], entry[2], entry[3], values, entry[4],
                np.empty_like(self.x), self.nis_row())

    def filter(self, k: int, reading: np.ndarray, arguments: tuple) -> np.ndarray:
        """Step ``k`` from the runs' readings (B, 3) and :meth:`open`'s ``arguments``: the
        estimates (B, 2N + 1)."""
        self.readings[k % self.keep] = reading
        self._core.state_pass(self.batch, self.size, *arguments)
        return self._close(k, arguments[-2], self._open[1])

    def close(self, k: int, estimate: np.ndarray) -> None:
        """Step ``k`` (after :meth:`open`) done by the caller, the rings' slot and :meth:`nis_row`
        written: each run's estimate."""
        self._close(k, estimate, self._open[1])

    def _close(self, k: int, x: np.ndarray, p) -> np.ndarray:
        if p is not None:
            self.p = p
        self.x, self._last = x, k
        self._nis_count += 1
        return x

    def nis_row(self) -> np.ndarray:
        """Where this step's normalised table-speed innovations (B,) go (a view into the
        history)."""
        block, row = divmod(self._nis_count, NIS_BLOCK)
        if block == len(self._nis_blocks):
            self._nis_blocks.append(np.zeros((NIS_BLOCK, self.batch)))
        return self._nis_blocks[block][row]

    @property
    def alone(self) -> np.ndarray:
        """Runs the shared covariance could not follow (module docstring): a frame value that was
        not finite; an estimate that is not finite now (a reading that was not, which the one-run
        filter skips, or a state that was not, which it restarts: either stays in the estimate); or
        a window of ``divergence_window`` whose mean normalised innovation exceeded
        ``divergence_ratio`` (the one-run filter restarts there)."""
        flags = self._flagged | ~np.isfinite(self.x).all(axis=1)
        if self.p is not None and not np.isfinite(self.p).all():
            flags[:] = True
        w = self._window
        if self._nis_count >= w:
            nis = np.concatenate(self._nis_blocks)[:self._nis_count]
            c = np.cumsum(nis, axis=0)
            sums = c[w - 1:] - np.vstack((np.zeros((1, self.batch)), c[:-w]))
            flags = flags | (sums > self.settings.divergence_ratio * w).any(axis=0)
        return flags
