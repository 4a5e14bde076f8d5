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
order, the same re-filtering from a delayed frame's sample step). A step with no frame to filter,
almost every step, is compiled (``drill_plant._hybrid_core``: ``covariance_step`` for the shared
covariance, ``sensed_step`` for the runs' readings, estimates and laws); the others run in numpy.
The arithmetic is the same, summed in another order: the estimates agree to rounding (tested).
The gains of a batch can be kept (``record``) and replayed by the next batch of the same filter and
schedule (``plan``), which then computes no covariance at all.

What a shared covariance cannot follow is a run of its own: a run whose innovations say its
filter diverged (the one-run filter restarts it) or whose reading is not finite (the one-run
filter skips that update). Such a run is marked in :attr:`BatchObserver.alone`, from the step
it happened at; its estimates from then on are not the one-run filter's, and the caller runs it
again alone (:func:`drill_controller.sensed_batch.run_sensed_batch` does).
"""
from __future__ import annotations

import math
import numpy as np

from drill_plant.closed_loop import require_core
from drill_plant.telemetry import Frame

from .observer import StringObserver, initial_covariance


class BatchObserver:
    """The filter of ``batch`` runs on one model and one measurement schedule (module docstring).

    Parameters
    ----------
    one : StringObserver
        The filter of one run whose model, noise and settings every run shares (not stepped here).
    batch : int
        Number of runs B.
    plan : dict, optional
        The gains of an earlier batch of the same filter and schedule (its ``record``), for every step
        this batch will take: the covariance is then not computed again (bit for bit the same gains).
    record : dict, optional
        Filled with this batch's gains, step by step, for a later ``plan``.
    """

    def __init__(self, one: StringObserver, batch: int, plan: dict | None = None, record: dict | None = None) -> None:
        self.n, self.period, self.batch = one.n, one.period, int(batch)
        self._plan, self._record = plan, (None if plan is not None else record)
        self.ad, self.bd, self.qd = np.ascontiguousarray(one.ad), np.ascontiguousarray(one.bd), one.qd
        self.r_surface, self.frame_variance, self.keep = one.r_surface, one.frame_variance, one.keep
        self.settings, self._window = one.settings, one._window
        self._identity = one._identity
        self._p0 = initial_covariance(self.n)
        self._speed_nis = np.zeros(self.batch)
        self._open: tuple = ()
        self._core = require_core()
        # the compiled covariance step is O(size^3) in plain loops: for the lumped strings of a study
        self._compiled = 2 * self.n + 1 <= 64
        self._surface_index = np.array([0, self.n], dtype=np.int8)
        self.qd, self.r_surface = np.ascontiguousarray(self.qd), np.ascontiguousarray(self.r_surface)
        #: runs the shared covariance cannot follow (see the module docstring), and the step it began
        self.alone = np.zeros(self.batch, dtype=bool)
        self.alone_from = np.full(self.batch, -1)
        self.counters = dict.fromkeys(("frames_used", "frames_rejected", "frames_out_of_order", "frames_too_old"), 0)
        size = 2 * self.n + 1
        self.x = np.zeros((self.batch, size))
        self.p = self._p0.copy()
        self.steps: dict[int, list] = {}  # k -> [prior x (B, S), prior P, reading (B, 3), frames]
        self._last = -1
        self._nis = np.zeros((self._window, self.batch))  # the last window's innovation ratios
        self._nis_count = 0
        self._nis_sum = np.zeros(self.batch)
        self._newest_sample = -math.inf

    def _mark_alone(self, runs: np.ndarray, k: int) -> None:
        new = runs & ~self.alone
        self.alone |= new
        self.alone_from[new] = k

    def _gain(self, p, index: list[int], r: np.ndarray):
        """Gain and posterior covariance of observing the states ``index`` with noise ``r`` (Joseph form)."""
        hp = p[index, :]
        s = hp[:, index] + r
        gain = np.ascontiguousarray(np.linalg.solve(s, hp).T)
        ikh = self._identity.copy()
        ikh[:, index] -= gain
        return gain, ikh @ p @ ikh.T + gain @ r @ gain.T

    def _covariance_pass(self, k: int, first: int):
        """The covariance from step ``first`` to ``k`` (their stored priors renewed): per step, the
        surface gain, each frame's gain and the table-speed innovation variance; and the posterior."""
        n, bit = self.n, 2 * self.n - 1
        r_frame = np.array([[self.frame_variance.get("bit_speed", 1e-4)]])
        gains = []
        p = self.steps[first][1]
        for i in range(first, k + 1):
            st = self.steps[i]
            if i > first:
                p = self.ad @ p @ self.ad.T + self.qd
                st[1] = p
            innovation = p[n, n] + self.r_surface[1, 1]
            g_surface, p = self._gain(p, [0, n], self.r_surface)
            g_frames = []
            for _f in st[3]:
                g, p = self._gain(p, [bit], r_frame)
                g_frames.append(g)
            gains.append((g_surface, g_frames, innovation))
        return gains, p

    def _state_pass(self, k: int, first: int, gains) -> np.ndarray:
        """Each run's estimate from step ``first`` to ``k`` with the covariance pass's gains."""
        n, bit = self.n, 2 * self.n - 1
        x = self.steps[first][0]
        for i, (g_surface, g_frames, innovation) in zip(range(first, k + 1), gains):
            st = self.steps[i]
            reading = st[2]
            if i > first:
                torque = reading[:, 2]
                u = np.where(np.isfinite(torque), torque, 0.0)
                x = x @ self.ad.T + u[:, None] * self.bd
                st[0] = x
            y = reading[:, :2]
            if i == k:
                v = y[:, 1] - x[:, n]
                self._speed_nis = v * v / innovation
            x = x + (y - x[:, [0, n]]) @ g_surface.T
            for (_f, values), g in zip(st[3], g_frames):
                x = x + (values[:, None] - x[:, [bit]]) @ g.T
        return x

    def _usable(self, frame: Frame) -> bool:
        if frame.lost or not frame.values or not all(isinstance(v, float) and math.isfinite(v)
                                                     for v in frame.values.values()):
            self.counters["frames_rejected"] += 1
            return False
        if frame.sample_time < self._newest_sample:
            self.counters["frames_out_of_order"] += 1
        self._newest_sample = max(self._newest_sample, frame.sample_time)
        return True

    def step(self, k: int, reading: np.ndarray, frames: list[tuple[Frame, np.ndarray]] = ()) -> np.ndarray:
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
        self.open(k, frames)
        return self.filter(k, reading)

    def open(self, k: int, frames: list[tuple[Frame, np.ndarray]] = ()):
        """The part of step ``k`` that needs no reading: frames filed at their sample steps, and the
        covariance (computed, or taken from the plan).

        Returns
        -------
        tuple or None
            ``(predict, gain, innovation)`` when the step filters no frame: the caller may then do
            the state step itself (``drill_plant._hybrid_core.sensed_step``) and hand it to
            :meth:`close`; None when frames are to be filtered (then :meth:`filter`).
        """
        usable = [(f, v) for f, v in frames if self._usable(f)]
        for _f, v in usable:  # usable by the schedule, but a run's value is not finite: its own filter
            if not np.isfinite(v).all():
                self._mark_alone(~np.isfinite(v), k)
        predict = self._last >= 0
        self.steps[k] = step = [None, None, None, []]
        self.steps.pop(k - self.keep, None)
        first = k
        for f, v in usable:
            j = int(round(f.sample_time / self.period))
            if j not in self.steps:
                self.counters["frames_too_old"] += 1
                continue
            self.steps[j][3].append((f, v))
            self.counters["frames_used"] += 1
            first = min(first, j)
        if self._plan is not None:
            if k not in self._plan:
                raise RuntimeError(f"observer plan has no step {k}")
            plan_first, gains = self._plan[k]
            if plan_first != first:
                raise RuntimeError(f"observer plan of step {k} starts at {plan_first}, the frames at {first}")
            p = None
        elif first == k and not step[3] and self._compiled:  # the common step: compiled
            size = 2 * self.n + 1
            step[1], p, gain = np.empty((size, size)), np.empty((size, size)), np.empty((size, 2))
            innovation = self._core.covariance_step(size, int(predict), self.p, self.ad, self.qd,
                                                    self._surface_index, self.r_surface, step[1], p, gain)
            gains = [(gain, [], innovation)]
        else:
            step[1] = self.ad @ self.p @ self.ad.T + self.qd if predict else self.p
            gains, p = self._covariance_pass(k, first)
        if self._record is not None:
            self._record[k] = (first, gains)
        self._open = (k, first, predict, gains, p)
        if first == k and not step[3]:
            return predict, gains[0][0], float(gains[0][2])
        return None

    def filter(self, k: int, reading: np.ndarray) -> np.ndarray:
        """Step ``k`` (after :meth:`open`) in numpy from the runs' readings: the estimates (B, 2N + 1)."""
        _k, first, predict, gains, p = self._open
        step = self.steps[k]
        step[2] = reading
        if predict:
            torque = reading[:, 2]
            step[0] = self.x @ self.ad.T + np.where(np.isfinite(torque), torque, 0.0)[:, None] * self.bd
        else:
            step[0] = self.x
        return self._close(k, reading, self._state_pass(k, first, gains), p)

    def close(self, k: int, reading: np.ndarray, prior: np.ndarray, estimate: np.ndarray, nis: np.ndarray) -> None:
        """Step ``k`` (after :meth:`open`) done by the caller: each run's reading, prior and estimate,
        and its normalised table-speed innovation."""
        step = self.steps[k]
        step[0], step[2] = prior, reading
        self._speed_nis = nis
        self._close(k, reading, estimate, self._open[4])

    def _close(self, k: int, reading: np.ndarray, x: np.ndarray, p) -> np.ndarray:
        if not math.isfinite(float(reading[:, :2].sum() + x.sum())):
            # the one-run filter skips the update of a reading that is not finite and restarts a
            # state that is not: such a run needs a covariance of its own from here
            self._mark_alone(~np.isfinite(reading[:, :2]).all(axis=1) | ~np.isfinite(x.sum(axis=1)), k)
        if p is not None and not np.isfinite(p.sum()):
            self._mark_alone(np.ones(self.batch, dtype=bool), k)
        # the mean of the last window's ratios, kept as a running sum (summed afresh every window)
        slot = self._nis_count % self._window
        if slot == 0:
            self._nis_sum = self._nis.sum(axis=0)
        self._nis_sum += self._speed_nis - self._nis[slot]
        self._nis[slot] = self._speed_nis
        self._nis_count += 1
        if self._nis_count >= self._window:
            over = self._nis_sum > self.settings.divergence_ratio * self._window
            if over.any():
                self._mark_alone(over, k)
        if p is not None:
            self.p = p
        self.x, self._last = x, k
        return x
