"""Offline runner: the plant under a sampled torque source (zero-order hold).

The torque source is sampled every ``control_period`` at the state of that
instant and held until the next sample, exactly as the plant node applies the
commands of a controller node. Weight-on-bit steps take effect at the first
control instant at or after their time. :func:`simulate` is a batch of one of
:mod:`drill_plant.closed_loop`; :func:`simulate_batch` is the open-loop batch
(constant torques) of the bifurcation study, on the numpy integrator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence, Union

import numpy as np

from .closed_loop import LAW_PARAM_SIZE, ClosedLoop, LoopSpec, check_number, run_batch
from .run_result import RunResult
from .friction import PHASE_SLIP, PHASE_STICK
from .integrator import HybridIntegrator, HybridState, integration_step
from .model import DrillStringModel
from .parameters import DrillStringParameters

#: A torque source: ``source(t, angles, velocities)`` returns the torque [N m],
#: or ``(torque, diagnostics)`` with a mapping of named floats.
TorqueSource = Callable[[float, np.ndarray, np.ndarray], Union[float, tuple]]


#: the one run-result type (:class:`drill_plant.run_result.RunResult`); the old name stays
SimulationResult = RunResult


class _Constant:
    """A constant torque as a kernel law (kernel 0 of ``_control_laws.h``)."""

    name = "constant"

    def __init__(self, torque: float) -> None:
        self.torque = check_number("torque", torque)

    def kernel(self) -> tuple[int, np.ndarray]:
        p = np.zeros(LAW_PARAM_SIZE)
        p[:4] = (math.inf, -math.inf, math.inf, self.torque)
        return 0, p


def _kernel_law(source: Any) -> Any:
    """The kernel law behind a torque source, or None (a Python callable)."""
    if not callable(source):
        return _Constant(source)
    law = getattr(source, "law", source)
    if getattr(law, "KERNEL", None) is not None and hasattr(law, "kernel"):
        return law
    return None


def simulate(params: DrillStringParameters, torque_source: TorqueSource | float | Any,
             duration: float, control_period: float = 0.01, step: float | None = None,
             wob_steps: Sequence[tuple[float, float]] = (),
             initial_angles: np.ndarray | None = None,
             initial_velocities: np.ndarray | None = None) -> RunResult:
    """Simulate one drill-string under a sampled torque source.

    The cycle is :mod:`drill_plant.closed_loop`'s (a batch of one): a constant or a law
    with a compiled kernel (or ``drill_controller.base.torque_source(law)``) runs inside
    the compiled loop; any other callable is sampled from Python each period, through
    the same cycle.

    Parameters
    ----------
    params : DrillStringParameters
    torque_source : callable, law or float
        ``source(t, angles, velocities)`` sampled at the control period (returning the
        torque or ``(torque, diagnostics)``), a control law, or a constant torque [N m].
    duration : float
        Simulated time [s].
    control_period : float
        Sample period of the torque source [s].
    step : float
        Largest integration step [s] (a control period is split into equal steps).
    wob_steps : sequence of (time [s], weight on bit [N])
        Each acts at the first control instant at or after its time.
    initial_angles, initial_velocities : ndarray (N,), optional
        Default: at rest and untwisted.

    Returns
    -------
    RunResult
        ``status`` is ``diverged`` (rows up to the last finite state) if the
        integration blew up.
    """
    duration = check_number("duration", duration, 0.0, strict=True)
    control_period = check_number("control_period", control_period, 0.0, strict=True)
    if step is not None:
        step = min(check_number("step", step, 0.0, strict=True), control_period)
    n_ticks = int(round(duration / control_period))
    law = _kernel_law(torque_source)
    if law is not None:
        spec = LoopSpec(params, [law], ((0.0, 0),), wob_steps,
                        initial_angles=initial_angles, initial_velocities=initial_velocities)
        return run_batch([spec], duration, control_period, step).run(0)
    return _simulate_python_source(params, torque_source, n_ticks, control_period, step, wob_steps,
                                   initial_angles, initial_velocities)


def _simulate_python_source(params, source, n_ticks, control_period, step, wob_steps,
                            initial_angles, initial_velocities) -> RunResult:
    loop = ClosedLoop([LoopSpec(params, [_Constant(0.0)], (), wob_steps,
                                initial_angles=initial_angles,
                                initial_velocities=initial_velocities)], control_period, step)
    nb = loop.n_bodies
    diagnostics: dict[str, np.ndarray] = {}

    def torque(k: int, x: np.ndarray) -> float:
        out = source(k * control_period, x[0, :nb].copy(), x[0, nb:2 * nb].copy())
        return _record_diagnostics(out, k, n_ticks + 1, diagnostics)

    run = loop.run_sampled(torque, n_ticks).run(0)
    run.active = np.full(len(run.time), "", dtype=object)
    run.diagnostics = {k: v[:len(run.time)] for k, v in diagnostics.items()}
    return run


def _n_ticks(duration: float, control_period: float) -> int:
    duration = check_number("duration", duration, 0.0, strict=True)
    return int(round(duration / check_number("control_period", control_period, 0.0, strict=True)))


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
class OpenLoopBatch:
    """Recorded speeds of a batch of constant-torque simulations (the open-loop sweep of Fig. 4).

    Speeds and phases only, from ``record_from`` on: a diagram of thousands of long runs
    keeps what it plots. A closed-loop batch is :class:`drill_plant.run_result.BatchResult`.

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
                   step: float | None = None,
                   progress: Callable[[float], None] | None = None) -> OpenLoopBatch:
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
    integ = HybridIntegrator(model, integration_step(model, step, record_period))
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
    return OpenLoopBatch(np.arange(first, n_ticks + 1) * record_period, ts, bs, ph)

