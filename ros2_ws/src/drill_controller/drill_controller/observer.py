"""A Kalman filter on the lumped string, the bit torque an unknown input (no ROS).

The paper's controllers need the bit speed and the pipe and collar states (Section 3: "an
observer-based controller is always preferable"). A rig measures the top drive at the surface
(:mod:`drill_plant.sensors`) and gets the bit speed late and rarely by telemetry
(:mod:`drill_plant.telemetry`). :class:`StringObserver` estimates every body's angle and speed
and the bit torque from both, on the model the controller is allowed to know (the nominal
string with the Table-2 estimates of J_t, k_p, c_p, c_rt), never the true plant.

Method. Eq. (1) is linear but for the bit-rock torque T_b; taking T_b as a state driven by white
noise (a random walk, the classical unknown-input augmentation; e.g. Simon, *Optimal State
Estimation*, 2006, section 7.1) leaves a linear system, discretised exactly at the control
period (zero-order hold on the drive torque, Van Loan's method for the process noise). Stick and
slip are then abrupt changes of T_b that the random walk must follow: its intensity
``bit_torque_rate`` trades lag against noise. The chain of inertias and springs is observable
from its table end, so the surface readings alone give an estimate; telemetry frames sharpen
it. A frame arrives long after its sample (mud-pulse: the frame time plus 2-3 s): the filter
keeps its priors, readings and frames of the last ``history`` seconds and, when a frame comes,
filters again from the step the frame was sampled at (frames out of order are handled the same
way; one older than the history is counted and ignored). Runs are deterministic.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from drill_plant.model import DrillStringModel
from drill_plant.sensors import SurfaceReading, SurfaceSensors
from drill_plant.telemetry import Frame

#: fault bits of an estimate (drill_msgs/DrillState FAULT_*)
FAULT_ESTIMATE_DIVERGED = 256
FAULT_TELEMETRY_REJECTED = 512
FAULT_TELEMETRY_LATE = 1024


@dataclass(frozen=True)
class ObserverSettings:
    """Tuning of :class:`StringObserver` (SI units).

    Parameters
    ----------
    bit_torque_rate : float
        Random-walk intensity of the bit torque [N m / sqrt(s)].
    speed_process : float
        Model error on each body's speed [rad/s / sqrt(s)].
    history : float
        Stored past [s] for delayed frames (at least the link's latency).
    divergence_ratio : float
        The filter counts as diverged, and restarts, when the mean normalised innovation squared
        of the table-speed reading over ``divergence_window`` exceeds this (a consistent filter
        keeps it near 1).
    divergence_window : float
        [s].
    """

    bit_torque_rate: float = 1000.0
    speed_process: float = 0.05
    history: float = 60.0
    divergence_ratio: float = 1000.0
    divergence_window: float = 1.0


@dataclass
class Estimate:
    """The observer's estimate at one control instant.

    Attributes
    ----------
    angles, velocities : ndarray (N,)
        [rad], [rad/s], table first, bit last.
    bit_torque : float
        [N m].
    bit_speed_std : float
        Standard deviation of the bit-speed estimate [rad/s].
    std : ndarray (2N+1,)
        Standard deviation of every estimated quantity: angles, speeds, bit torque.
    innovation_ratio : float
        Mean normalised innovation squared of the table speed over the divergence window.
    faults : int
        ``FAULT_*`` bits of this instant.
    """

    angles: np.ndarray
    velocities: np.ndarray
    bit_torque: float
    bit_speed_std: float
    std: np.ndarray | None = None
    innovation_ratio: float = 0.0
    faults: int = 0


def discretise(model: DrillStringModel, period: float, settings: ObserverSettings):
    """(A_d, B_d, Q_d) of the augmented state [angles, speeds, T_b] over one period."""
    n = model.n_bodies
    jinv = 1.0 / model.inertia
    size = 2 * n + 1
    a = np.zeros((size, size))
    a[:n, n:2 * n] = np.eye(n)
    a[n:2 * n, :n] = -jinv[:, None] * model.stiffness
    a[n:2 * n, n:2 * n] = -jinv[:, None] * model.damping
    a[2 * n - 1, 2 * n] = -jinv[-1]
    b = np.zeros(size)
    b[n] = jinv[0]
    qc = np.zeros((size, size))
    qc[n:2 * n, n:2 * n] = np.eye(n) * settings.speed_process ** 2
    qc[2 * n, 2 * n] = settings.bit_torque_rate ** 2
    # exact ZOH input and Van Loan's process noise
    m = np.zeros((size + 1, size + 1))
    m[:size, :size], m[:size, size] = a, b
    e = expm(m * period)
    ad, bd = e[:size, :size], e[:size, size]
    van = np.zeros((2 * size, 2 * size))
    van[:size, :size], van[:size, size:], van[size:, size:] = -a, qc, a.T
    v = expm(van * period)
    qd = v[size:, size:].T @ v[:size, size:]
    return ad, bd, 0.5 * (qd + qd.T)


def usable_frame(frame: Frame, counters: dict[str, int],
                 newest_sample: float) -> tuple[bool, float]:
    """Whether a frame can be filtered (not lost, every value finite), counted in ``counters``
    (``frames_rejected``, ``frames_out_of_order``: sampled before ``newest_sample``); and the
    newest sample time [s] after it."""
    if frame.lost or not frame.values or not all(isinstance(v, float) and math.isfinite(v)
                                                 for v in frame.values.values()):
        counters["frames_rejected"] += 1
        return False, newest_sample
    if frame.sample_time < newest_sample:
        counters["frames_out_of_order"] += 1
    return True, max(newest_sample, frame.sample_time)


def initial_covariance(n_bodies: int) -> np.ndarray:
    """The covariance a filter starts from: angles to 0.01 rad, speeds to 0.1 rad/s, the bit
    torque unknown (1,000 N m)."""
    return np.diag([1e-4] * n_bodies + [1e-2] * n_bodies + [1e6])


@dataclass
class _Step:
    prior_x: np.ndarray
    prior_p: np.ndarray
    reading: SurfaceReading
    frames: list = field(default_factory=list)


class StringObserver:
    """The filter of one run (see the module docstring).

    Parameters
    ----------
    model : DrillStringModel
        The string the controller may know (not the true plant).
    period : float
        Control period [s].
    sensors : SurfaceSensors
        Their error variances are the filter's surface R.
    frame_variance : dict of str -> float
        Error variance of each telemetry quantity (its quantum^2 / 12).
    settings : ObserverSettings
    """

    def __init__(self, model: DrillStringModel, period: float, sensors: SurfaceSensors,
                 frame_variance: dict[str, float] | None = None,
                 settings: ObserverSettings = ObserverSettings()):
        self.n = model.n_bodies
        self.period = period
        self.ad, self.bd, self.qd = discretise(model, period, settings)
        var_angle, var_speed, _ = sensors.variances()
        self.r_surface = np.diag([max(var_angle, 1e-10), max(var_speed, 1e-8)])
        self.frame_variance = {k: max(v, 1e-8) for k, v in (frame_variance or {}).items()}
        self.keep = max(1, int(round(settings.history / period)))
        self.settings = settings
        self.counters = dict.fromkeys(("frames_used", "frames_rejected", "frames_out_of_order",
                                       "frames_too_old", "restarts"), 0)
        self._window = max(1, int(round(settings.divergence_window / period)))
        size = 2 * self.n + 1
        self._identity = np.eye(size)
        self._h_surface = np.zeros((2, size))
        self._h_surface[0, 0], self._h_surface[1, self.n] = 1.0, 1.0
        self._h_bit = np.zeros((1, size))
        self._h_bit[0, 2 * self.n - 1] = 1.0
        self.restart()

    @property
    def frames_too_old(self) -> int:
        """Frames dropped: their sample instant is older than the history the filter keeps."""
        return self.counters["frames_too_old"]

    def restart(self) -> None:
        """Forget every estimate (the start of a run, or after a divergence); counters are kept."""
        size = 2 * self.n + 1
        self.steps: dict[int, _Step] = {}
        self.x = np.zeros(size)
        self.p = initial_covariance(self.n)
        self._last = -1
        self._nis: deque = deque(maxlen=self._window)
        self._newest_sample = -math.inf

    def _surface(self, x, p, reading: SurfaceReading):
        y = np.array([reading.table_angle, reading.table_speed])
        if not np.all(np.isfinite(y)):
            return x, p  # a sensor fault: no update this step
        h = self._h_surface
        v = y[1] - x[self.n]
        self._speed_nis = v * v / (p[self.n, self.n] + self.r_surface[1, 1])
        return self._update(x, p, h, y, self.r_surface)

    def _frame(self, x, p, frame: Frame):
        for name, value in frame.values.items():
            if name != "bit_speed" or frame.lost or not math.isfinite(value):
                continue
            h = self._h_bit
            x, p = self._update(x, p, h, np.array([value]),
                                np.array([[self.frame_variance.get(name, 1e-4)]]))
        return x, p

    def _update(self, x, p, h, y, r):
        s = h @ p @ h.T + r
        gain = np.linalg.solve(s, h @ p).T
        x = x + gain @ (y - h @ x)
        ikh = self._identity - gain @ h
        return x, ikh @ p @ ikh.T + gain @ r @ gain.T  # Joseph form: stays symmetric and positive

    def _correct(self, k: int):
        st = self.steps[k]
        x, p = self._surface(st.prior_x, st.prior_p, st.reading)
        for f in st.frames:
            x, p = self._frame(x, p, f)
        return x, p

    def _predict(self, x, p, drive_torque: float):
        u = drive_torque if math.isfinite(drive_torque) else 0.0
        return self.ad @ x + self.bd * u, self.ad @ p @ self.ad.T + self.qd

    def _usable(self, frame: Frame) -> bool:
        usable, self._newest_sample = usable_frame(frame, self.counters, self._newest_sample)
        return usable

    def step(self, k: int, reading: SurfaceReading, frames: list[Frame] = ()) -> Estimate:
        """Control instant ``k``: its surface reading (its drive torque acted over the last period)
        and the frames that arrived since the last instant.

        A lost, malformed or non-finite frame is counted and not filtered
        (``FAULT_TELEMETRY_REJECTED``); when the innovations say the filter diverged (or its state
        is not finite) it restarts from this reading (``FAULT_ESTIMATE_DIVERGED``). The estimate is
        always finite."""
        faults, self._speed_nis = 0, 0.0
        usable = [f for f in frames if self._usable(f)]
        if len(usable) < len(frames):
            faults |= FAULT_TELEMETRY_REJECTED
        frames = usable
        if self._last < 0:
            prior = (self.x, self.p)
        else:
            prior = self._predict(self.x, self.p, reading.drive_torque)
        self.steps[k] = _Step(prior[0], prior[1], reading)
        self.steps.pop(k - self.keep, None)
        first = k
        for f in frames:
            j = int(round(f.sample_time / self.period))
            if j not in self.steps:
                self.counters["frames_too_old"] += 1
                continue
            self.steps[j].frames.append(f)
            self.counters["frames_used"] += 1
            first = min(first, j)
        x, p = self._correct(first)
        for i in range(first + 1, k + 1):  # filter again from the oldest step a frame changed
            st = self.steps[i]
            st.prior_x, st.prior_p = self._predict(x, p, st.reading.drive_torque)
            self._speed_nis = 0.0
            x, p = self._correct(i)
        self._nis.append(self._speed_nis)
        ratio = sum(self._nis) / len(self._nis)
        if not math.isfinite(float(x.sum() + p.sum())) or (
                len(self._nis) == self._window and ratio > self.settings.divergence_ratio):
            self.counters["restarts"] += 1
            self.restart()
            x, p = self._surface(self.x, self.p, reading)
            self.steps[k] = _Step(self.x, self.p, reading)
            faults |= FAULT_ESTIMATE_DIVERGED
        self.x, self.p, self._last = x, p, k
        n = self.n
        std = np.sqrt(np.maximum(np.diag(p), 0.0))
        return Estimate(x[:n].copy(), x[n:2 * n].copy(), float(x[2 * n]), float(std[2 * n - 1]),
                        std, ratio, faults)
