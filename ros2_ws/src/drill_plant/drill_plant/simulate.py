"""Offline runner: the plant under a sampled torque source (zero-order hold).

The torque source is sampled every ``control_period`` at the state of that
instant and held until the next sample, exactly as the plant node applies the
commands of a controller node. Weight-on-bit steps take effect at the first
control instant at or after their time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence, Union

import numpy as np

from .friction import PHASE_SLIP, PHASE_STICK
from .integrator import DEFAULT_STEP, HybridIntegrator, HybridState
from .model import DrillStringModel
from .parameters import DrillStringParameters

#: A torque source: ``source(t, angles, velocities)`` returns the torque [N m],
#: or ``(torque, diagnostics)`` with a mapping of named floats.
TorqueSource = Callable[[float, np.ndarray, np.ndarray], Union[float, tuple]]


@dataclass
class SimulationResult:
    """Time series of one simulation, one row per control instant.

    Row k holds the state at ``time[k]`` and the torque applied from
    ``time[k]`` to ``time[k+1]``; ``phase[k]`` is the friction phase reached
    at ``time[k]``.

    Attributes
    ----------
    time : ndarray (K,) [s]
    angles, velocities : ndarray (K, N) [rad], [rad/s]
    torque : ndarray (K,) [N m]
    bit_torque : ndarray (K,) [N m]
    phase : ndarray (K,) of int
    weight_on_bit : ndarray (K,) [N]
    energy : ndarray (K, 3) [J]: table-torque work, viscous dissipation, friction work
    diagnostics : dict of name -> ndarray (K,)
    control_period : float [s]
    params : DrillStringParameters
    """

    time: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray
    torque: np.ndarray
    bit_torque: np.ndarray
    phase: np.ndarray
    weight_on_bit: np.ndarray
    energy: np.ndarray
    control_period: float
    params: DrillStringParameters
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def table_speed(self) -> np.ndarray:
        return self.velocities[:, 0]

    @property
    def bit_speed(self) -> np.ndarray:
        return self.velocities[:, -1]


def _n_ticks(duration: float, control_period: float) -> int:
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be > 0, got {duration!r}")
    if not (math.isfinite(control_period) and control_period > 0):
        raise ValueError(f"control_period must be > 0, got {control_period!r}")
    return int(round(duration / control_period))


def _wob_at(k_times: np.ndarray, initial: float, steps: Sequence[tuple[float, float]]) -> np.ndarray:
    wob = np.full(len(k_times), float(initial))
    for t, value in sorted(steps):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"weight on bit must be finite and >= 0, got {value!r} at t={t}")
        wob[k_times >= t - 1e-9] = value
    return wob


def simulate(params: DrillStringParameters, torque_source: TorqueSource | float,
             duration: float, control_period: float = 0.01, step: float = DEFAULT_STEP,
             wob_steps: Sequence[tuple[float, float]] = (),
             initial_angles: np.ndarray | None = None,
             initial_velocities: np.ndarray | None = None) -> SimulationResult:
    """Simulate one drill-string under a sampled torque source.

    Parameters
    ----------
    params : DrillStringParameters
    torque_source : callable or float
        ``source(t, angles, velocities)`` sampled at the control period, or a
        constant torque [N m].
    duration : float
        Simulated time [s].
    control_period : float
        Sample period of the torque source [s].
    step : float
        Largest integration step [s] (a control period is split into equal steps).
    wob_steps : sequence of (time [s], weight on bit [N])
    initial_angles, initial_velocities : ndarray (N,), optional
        Default: at rest and untwisted.

    Returns
    -------
    SimulationResult
    """
    model = DrillStringModel.from_parameters(params)
    integ = HybridIntegrator(model, min(step, control_period))
    n_ticks = _n_ticks(duration, control_period)
    nb = model.n_bodies
    times = np.arange(n_ticks + 1) * control_period
    wob = _wob_at(times, params.weight_on_bit, wob_steps)
    state = HybridState.from_state(model.initial_state(initial_angles, initial_velocities))
    constant = None if callable(torque_source) else float(torque_source)

    x_log = np.empty((n_ticks + 1, model.state_size))
    torque = np.empty(n_ticks + 1)
    bit_torque = np.empty(n_ticks + 1)
    phase = np.empty(n_ticks + 1, dtype=np.int8)
    diagnostics: dict[str, np.ndarray] = {}
    phase_k = PHASE_STICK if state.stuck[0] else PHASE_SLIP
    t_b = float(integ.bit_torque(state, wob[:1])[0])
    times_list, wob_list = times.tolist(), wob.tolist()
    for k in range(n_ticks + 1):
        x = state.x[0]
        x_log[k] = x
        phase[k] = phase_k
        if k and wob_list[k] != wob_list[k - 1]:
            t_b = float(integ.bit_torque(state, wob[k:k + 1])[0])
        bit_torque[k] = t_b
        if constant is None:
            out = torque_source(times_list[k], x[:nb].copy(), x[nb:2 * nb].copy())
            u = _record_diagnostics(out, k, n_ticks + 1, diagnostics)
        else:
            u = constant
        torque[k] = u
        if k < n_ticks:
            phase_k, t_b = integ.advance_single(state, control_period, u, wob_list[k])
    return SimulationResult(times, x_log[:, :nb], x_log[:, nb:2 * nb], torque, bit_torque,
                            phase, wob, x_log[:, 2 * nb:], control_period, params, diagnostics)


def _record_diagnostics(out: Any, k: int, size: int, store: dict[str, np.ndarray]) -> float:
    if isinstance(out, tuple):
        u, diag = out
        for name, value in (diag or {}).items():
            if name not in store:
                store[name] = np.full(size, np.nan)
            store[name][k] = value
    else:
        u = out
    u = float(u)
    if not math.isfinite(u):
        raise ValueError(f"torque source returned a non-finite torque {u!r} at k={k}")
    return u


@dataclass
class BatchResult:
    """Recorded speeds of a batch of constant-torque simulations.

    Attributes
    ----------
    time : ndarray (K,) [s]
    table_speed, bit_speed : ndarray (K, B) [rad/s]
    phase : ndarray (K, B) of int
    """

    time: np.ndarray
    table_speed: np.ndarray
    bit_speed: np.ndarray
    phase: np.ndarray


def simulate_batch(params: DrillStringParameters, torques: np.ndarray, duration: float,
                   weights_on_bit: np.ndarray | float | None = None,
                   record_period: float = 0.01, record_from: float = 0.0,
                   step: float = DEFAULT_STEP,
                   progress: Callable[[float], None] | None = None) -> BatchResult:
    """Run B independent constant-torque simulations at once (vectorised).

    Parameters
    ----------
    torques : ndarray (B,)
        Constant table torque of each simulation [N m].
    weights_on_bit : ndarray (B,) or float, optional
        WOB of each simulation [N] (default: ``params.weight_on_bit``).
    record_period : float
        Interval of the recorded samples [s]; also the advance interval.
    record_from : float
        Samples before this time are not kept [s].
    progress : callable, optional
        Called with the fraction done after every recorded interval.
    """
    model = DrillStringModel.from_parameters(params)
    integ = HybridIntegrator(model, min(step, record_period))
    u = np.asarray(torques, dtype=float).ravel()
    wob = np.broadcast_to(params.weight_on_bit if weights_on_bit is None else
                          np.asarray(weights_on_bit, dtype=float), u.shape).copy()
    state = HybridState.from_state(model.initial_state(), batch=len(u))
    n_ticks = _n_ticks(duration, record_period)
    first = int(math.ceil(record_from / record_period - 1e-9))
    nb = model.n_bodies
    keep = n_ticks + 1 - first
    ts, bs = np.empty((keep, len(u))), np.empty((keep, len(u)))
    ph = np.empty((keep, len(u)), dtype=np.int8)
    phase = np.where(state.stuck, PHASE_STICK, PHASE_SLIP)
    for k in range(n_ticks + 1):
        if k >= first:
            ts[k - first], bs[k - first] = state.x[:, 0], state.x[:, 2 * nb - 1]
            ph[k - first] = phase
        if k < n_ticks:
            phase = integ.advance(state, record_period, u, wob)
            if progress is not None:
                progress((k + 1) / n_ticks)
    return BatchResult(np.arange(first, n_ticks + 1) * record_period, ts, bs, ph)

