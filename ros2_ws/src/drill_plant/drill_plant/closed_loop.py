"""The closed-loop cycle, written once, for a batch of independent runs (compiled).

One control cycle at period index k (t_k = k * control_period), for every run::

    WOB events due at k        -> weight on bit of [t_k, t_k+1)
    activation due at k        -> the law is reset from the measurement and the torque acting
    measurement                -> the law's command (its limits applied by the law)
    actuator delay, saturation -> the applied torque (dead time in whole periods; a top
                                  drive's rating)
    record row (every record_every periods)
    integrate [t_k, t_k+1)     -> the applied torque held (zero-order hold), exact stick/slip

Runs differ in anything: true parameters (same number of bodies), WOB schedules, laws,
gains, target speeds, activation times, drive limits. A run whose state stops being
finite is rolled back to its last state, marked ``diverged`` and stopped; the others go
on. The cycle runs in ``_hybrid_core.c`` (the same integrator and the same law kernels
a controller node uses); :func:`run_batch` builds and checks its arguments and returns
a :class:`~drill_plant.run_result.BatchResult`, whose
:meth:`~drill_plant.run_result.BatchResult.run`
is the one run-result type, :class:`~drill_plant.run_result.RunResult`.

Event times (WOB steps, activations) are keyed by period index: an event at time t
acts at the first control instant at or after t (:func:`period_index`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from .friction import PHASE_SLIP, PHASE_STICK
from .integrator import HybridIntegrator, integration_step
from .model import DrillStringModel
from .parameters import DrillStringParameters
from .run_result import BatchResult, SpeedRecord

try:
    from . import _hybrid_core as _core
except ImportError:  # pragma: no cover - the build always compiles it; say so when it did not
    _core = None

LAW_PARAM_SIZE = 24
LAW_STATE_SIZE = 16
#: event time tolerance: an event at t acts at the first instant k*period >= t - TIME_TOL
TIME_TOL = 1e-9


def require_core():
    """The compiled core, or a clear error."""
    if _core is None:
        raise RuntimeError("drill_plant._hybrid_core was not built (no C compiler at build time); "
                           "the closed loop needs it: rebuild with `make setup`")
    return _core


class KernelLaw(Protocol):
    """What the loop needs of a law: its compiled kernel and its parameters."""

    name: str

    def kernel(self) -> tuple[int, np.ndarray]:
        """(kernel id, parameter vector of LAW_PARAM_SIZE floats)."""


def period_index(t: float, control_period: float) -> int:
    """Index of the first control instant at or after t [s] (within TIME_TOL)."""
    return max(0, int(math.ceil((t - TIME_TOL) / control_period)))


def check_number(name: str, value: Any, minimum: float | None = None, strict: bool = False,
                 maximum: float | None = None) -> float:
    """``value`` as a float if it is a finite number within bounds, else ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    v = float(value)
    if minimum is not None and (v < minimum or (strict and v == minimum)):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum:g}, got {v:g}")
    if maximum is not None and v > maximum:
        raise ValueError(f"{name} must be <= {maximum:g}, got {v:g}")
    return v


@dataclass
class LoopSpec:
    """One run of a batch.

    Attributes
    ----------
    params : DrillStringParameters
        The true string.
    laws : sequence of KernelLaw
        Controllers of the run (slots); activated by ``activations``.
    activations : sequence of (time [s], slot index)
        Default: slot 0 from t = 0.
    wob_steps : sequence of (time [s], weight on bit [N])
    drive_limits : (min, max) [N m]
    actuator_delay : float [s]
        Dead time between a command and its effect, rounded up to whole control periods
        (as :class:`drill_plant.runtime.Realism`); the torque acting is held until then.
    initial_torque : float [N m]
        Torque acting before the first command (bumpless start of the first law).
    initial_angles, initial_velocities : ndarray (N,), optional
    """

    params: DrillStringParameters
    laws: Sequence[KernelLaw]
    activations: Sequence[tuple[float, int]] = ((0.0, 0),)
    wob_steps: Sequence[tuple[float, float]] = ()
    drive_limits: tuple[float, float] = (-math.inf, math.inf)
    actuator_delay: float = 0.0
    initial_torque: float = 0.0
    initial_angles: np.ndarray | None = None
    initial_velocities: np.ndarray | None = None


class ClosedLoop:
    """B closed loops held between calls: advance them by any number of control periods.

    Parameters
    ----------
    specs : sequence of LoopSpec
    control_period : float [s]
    step : float
        Largest integration step [s] (<= control_period).
    """

    def __init__(self, specs: Sequence[LoopSpec], control_period: float,
                 step: float | None = None) -> None:
        core = require_core()
        self._core = core
        if not specs:
            raise ValueError("a batch needs at least one run")
        self.control_period = check_number("control_period", control_period, 0.0, strict=True)
        if step is not None:
            step = check_number("step", step, 0.0, strict=True)
            if step > self.control_period * (1 + 1e-9):
                raise ValueError(f"step ({step:g} s) must not exceed control_period "
                                 f"({self.control_period:g} s)")
        models = [DrillStringModel.from_parameters(s.params) for s in specs]
        self.step = min(integration_step(m, step, self.control_period) for m in models)
        n = models[0].n_bodies
        if any(m.n_bodies != n for m in models):
            raise ValueError("every run of a batch needs the same number of bodies")
        b = len(specs)
        self.n_bodies, self.batch = n, b
        self.params = [s.params for s in specs]
        arrays = [HybridIntegrator(m, self.step).core_arrays() for m in models]
        self.inv_inertia = np.ascontiguousarray([a[0] for a in arrays])
        self.chain = np.ascontiguousarray([a[1] for a in arrays])
        self.scalars = np.ascontiguousarray([a[2] for a in arrays])
        self.x = np.ascontiguousarray([m.initial_state(s.initial_angles, s.initial_velocities)
                                       for m, s in zip(models, specs)])
        if not np.isfinite(self.x).all():
            raise ValueError("initial angles and velocities must be finite")
        wb = self.x[:, 2 * n - 1]
        self.stuck = (wb == 0.0).astype(np.int8)
        self.direction = np.where(wb < 0, -1.0, 1.0)
        self.phase = np.where(self.stuck == 1, PHASE_STICK, PHASE_SLIP).astype(np.int8)
        self.applied = np.array([check_number("initial_torque", s.initial_torque) for s in specs])
        lims = np.array([s.drive_limits for s in specs], dtype=float).reshape(b, 2)
        if np.isnan(lims).any() or (lims[:, 0] > lims[:, 1]).any():
            raise ValueError("drive_limits must be (min, max) with min <= max")
        self.drive_min, self.drive_max = lims[:, 0].copy(), lims[:, 1].copy()
        self.k = 0
        self.wob = np.array([check_number("weight_on_bit", s.params.weight_on_bit, 0.0)
                             for s in specs])
        wob_events = [sorted((period_index(check_number("wob step time", t, 0.0),
                                           self.control_period),
                              check_number("weight on bit", v, 0.0)) for t, v in s.wob_steps)
                              for s in specs]
        e = max(1, max(len(w) for w in wob_events))
        self.n_wob = max(len(w) for w in wob_events)
        self.wob_index = np.full((b, e), np.inf)
        self.wob_value = np.zeros((b, e))
        for i, w in enumerate(wob_events):
            for j, (ki, v) in enumerate(w):
                self.wob_index[i, j], self.wob_value[i, j] = ki, v
        self.wob_next = np.zeros(b)
        n_law = max(len(s.laws) for s in specs)
        if n_law < 1 or n_law > 127:
            raise ValueError("every run needs 1 to 127 laws")
        self.law_names = [[law.name for law in s.laws] for s in specs]
        self.law_kind = np.zeros((b, n_law), dtype=np.int8)
        self.law_params = np.zeros((b, n_law, LAW_PARAM_SIZE))
        self.law_state = np.full((b, n_law, LAW_STATE_SIZE), np.nan)
        for i, s in enumerate(specs):
            for j, law in enumerate(s.laws):
                kind, p = law.kernel()
                self.law_kind[i, j] = kind
                self.law_params[i, j] = p
        acts = []
        for i, s in enumerate(specs):
            a = []
            for t, slot in s.activations:
                if not (isinstance(slot, (int, np.integer)) and 0 <= slot < len(s.laws)):
                    raise ValueError(
                        f"run {i}: activation of slot {slot!r}, the run has {len(s.laws)} law(s)")
                a.append((period_index(check_number("activation time", t, 0.0),
                                       self.control_period), int(slot)))
            acts.append(sorted(a, key=lambda e: e[0]))
        na = max(1, max(len(a) for a in acts))
        self.n_act = max(len(a) for a in acts)
        self.act_index = np.full((b, na), np.inf)
        self.act_slot = np.zeros((b, na), dtype=np.int8)
        for i, a in enumerate(acts):
            for j, (ki, slot) in enumerate(a):
                self.act_index[i, j], self.act_slot[i, j] = ki, slot
        self.act_next = np.zeros(b)
        self.active = np.full(b, -1, dtype=np.int8)
        self.status = np.zeros(b, dtype=np.int8)
        self.stop_index = np.zeros(b)
        self.overflows = np.zeros(b)
        self.last_out = np.zeros((b, 5))
        self.delay_periods = np.array([float(period_index(check_number(
            "actuator_delay", s.actuator_delay, 0.0), self.control_period)) for s in specs])
        self.delay_cap = int(self.delay_periods.max()) + 1
        self.delay_first = np.full(b, np.nan)
        self.delay_buf = np.zeros((b, self.delay_cap))
        self._resume = False

    def hold_torque(self, torque: float | np.ndarray) -> None:
        """Set the torque acting from t_k on (runs with no active law hold it); cycle k is
        evaluated anew."""
        self.applied[:] = torque
        self._resume = False

    @property
    def time(self) -> float:
        """t_k of the next cycle [s]."""
        return self.k * self.control_period

    def _records(self, rows: int, lean: bool = False,
                 workspace: dict[str, Any] | None = None) -> dict[str, np.ndarray]:
        # empty, not filled: the loop writes every row of a running run (filling first would touch
        # every page twice); rows a stopped run never reached are set by _blank_stopped
        b, m = self.batch, 2 * self.n_bodies + 3
        if lean:  # speeds, applied torque, phase; the loop writes nothing else
            if workspace is not None and workspace.get("shape") == (b, rows):
                return workspace["records"]
            none, none8 = np.empty(0), np.empty(0, dtype=np.int8)
            rec = {"states": np.empty((b, rows, 2)), "command": none,
                   "applied": np.empty((b, rows)), "bit_torque": none, "wob": none, "diag": none,
                   "phase": np.empty((b, rows), dtype=np.int8), "active": none8, "flags": none8}
            if workspace is not None:
                workspace.update(shape=(b, rows), records=rec)
            return rec
        return {"states": np.empty((b, rows, m)), "command": np.empty((b, rows)),
                "applied": np.empty((b, rows)), "bit_torque": np.empty((b, rows)),
                "wob": np.empty((b, rows)), "diag": np.empty((b, rows, 3)),
                "phase": np.empty((b, rows), dtype=np.int8), "active": np.empty(
                    (b, rows), dtype=np.int8), "flags": np.zeros((b, rows), dtype=np.int8)}

    def _blank_stopped(self, rec: dict[str, np.ndarray], k0: int, record_every: int) -> None:
        """NaN (phase and active -1) in the rows after the period where a run stopped."""
        rows = rec["phase"].shape[1]
        k_rows = k0 + np.arange(rows) * record_every
        for b in np.flatnonzero(self.status != 0):
            after = k_rows > self.stop_index[b]
            for name in ("states", "command", "applied", "bit_torque", "wob", "diag"):
                if rec[name].size:  # a lean record has no command, bit torque, WOB, diag
                    rec[name][b, after] = np.nan
            rec["phase"][b, after] = -1
            if rec["active"].size:
                rec["active"][b, after] = -1

    def _cycle(self, n_periods: int, record_every: int, rec: dict[str, np.ndarray],
               offset: int, lean: bool = False) -> None:
        """Cycles k .. k + n_periods into rows offset, offset + 1, ... of ``rec``; k advances."""
        self._core.closed_loop(
            n_bodies=self.n_bodies, batch=self.batch, n_periods=int(n_periods),
            k_start=int(self.k),
            period=self.control_period, max_step=self.step, record_every=int(record_every),
            wob_slots=self.n_wob, law_slots=self.law_kind.shape[1], activation_slots=self.n_act,
            inv_inertia=self.inv_inertia, chain=self.chain, scalars=self.scalars, x=self.x,
            stuck=self.stuck, direction=self.direction, applied=self.applied, phase=self.phase,
            drive_min=self.drive_min, drive_max=self.drive_max, wob=self.wob,
            wob_index=self.wob_index,
            wob_value=self.wob_value, wob_next=self.wob_next, law_kind=self.law_kind,
            law_params=self.law_params, law_state=self.law_state, active=self.active,
            act_index=self.act_index, act_slot=self.act_slot, act_next=self.act_next,
            status=self.status,
            stop_index=self.stop_index, overflows=self.overflows, rec_states=rec["states"],
            rec_command=rec["command"], rec_applied=rec["applied"],
            rec_bit_torque=rec["bit_torque"],
            rec_wob=rec["wob"], rec_diag=rec["diag"], rec_phase=rec["phase"],
            rec_active=rec["active"],
            rec_flags=rec["flags"], last_out=self.last_out, resume=self._resume,
            rec_rows=rec["phase"].shape[1], rec_offset=int(offset),
            delay_periods=self.delay_periods,
            delay_first=self.delay_first, delay_buf=self.delay_buf, delay_cap=self.delay_cap,
            lean=lean)
        self._resume = True
        self.k += int(n_periods)

    def _result(self, rec: dict[str, np.ndarray], k0: int, record_every: int) -> BatchResult:
        rows = rec["command"].shape[1]
        time = (k0 + np.arange(rows) * record_every) * self.control_period
        return BatchResult(time, rec["states"], rec["command"], rec["applied"], rec["bit_torque"],
                           rec["wob"], rec["diag"], rec["phase"], rec["active"], rec["flags"],
                           self.status.copy(), self.stop_index * self.control_period,
                           self.overflows.copy(), self.law_names, self.control_period, self.params)

    @staticmethod
    def _check_run(n_periods: int, record_every: int) -> None:
        if not (isinstance(n_periods, (int, np.integer)) and n_periods >= 0):
            raise ValueError(f"n_periods must be an integer >= 0, got {n_periods!r}")
        if not (isinstance(record_every, (int, np.integer)) and record_every >= 1):
            raise ValueError(f"record_every must be an integer >= 1, got {record_every!r}")

    def run(self, n_periods: int, record_every: int = 1) -> BatchResult:
        """Run ``n_periods`` cycles from period k; record rows k, k+R, ..., k+n_periods.

        The last row is the cycle at k + n_periods *before* its integration; the next
        call continues from there (that cycle's command stands, it is not recomputed).
        """
        self._check_run(n_periods, record_every)
        rec = self._records(n_periods // record_every + 1)
        k0 = self.k
        self._cycle(n_periods, record_every, rec, 0)
        self._blank_stopped(rec, k0, record_every)
        return self._result(rec, k0, record_every)

    def run_speeds(self, n_periods: int, record_every: int = 1,
                   workspace: dict[str, Any] | None = None) -> SpeedRecord:
        """:meth:`run` with lean records: table and bit speed, applied torque and phase of each
        row (the same values as :meth:`run` records; nothing else is kept).

        ``workspace``: a dict in which the record arrays are kept between calls and written
        again when the next call's batch and rows are the same (each call otherwise maps fresh
        memory and faults every page in: a tenth of a chunk's time in a Dask worker, whose
        allocator returns freed memory at once). The record of an earlier call on the same
        workspace is then overwritten: one workspace per thread, its record read before the
        next call.
        """
        self._check_run(n_periods, record_every)
        rows = n_periods // record_every + 1
        rec = self._records(rows, lean=True, workspace=workspace)
        k0 = self.k
        self._cycle(n_periods, record_every, rec, 0, lean=True)
        self._blank_stopped(rec, k0, record_every)
        time = (k0 + np.arange(rows) * record_every) * self.control_period
        return SpeedRecord(time, rec["states"], rec["applied"], rec["phase"], self.status.copy(),
                           self.stop_index * self.control_period, self.control_period)

    def run_sampled(self, torque: Callable[[int, np.ndarray], np.ndarray],
                    n_periods: int) -> BatchResult:
        """``n_periods`` cycles with the torque of every run set from Python at each cycle.

        ``torque(k, x)`` gets the period index and the states (B, 2N + 3) at t_k and
        returns the B torques to hold over [t_k, t_k+1); no law is active. The same cycle
        as :meth:`run` (WOB events, drive limits, records, integration, divergence).
        """
        rec = self._records(n_periods + 1)
        k0 = self.k
        for j in range(n_periods + 1):
            self.hold_torque(torque(self.k, self.x))
            self._cycle(1 if j < n_periods else 0, 1, rec, j)
            if (self.status != 0).all():
                break
        self.k = k0 + n_periods
        self._blank_stopped(rec, k0, 1)
        return self._result(rec, k0, 1)


def run_batch(specs: Sequence[LoopSpec], duration: float, control_period: float = 0.01,
              step: float | None = None, record_every: int = 1, lean: bool = False,
              workspace: dict[str, Any] | None = None) -> BatchResult | SpeedRecord:
    """Run B independent closed loops for ``duration`` [s] (see the module docstring).

    Parameters
    ----------
    specs : sequence of LoopSpec
    duration : float [s]
    control_period : float [s]
    step : float, optional
        Largest integration step [s] (min(step, control_period) is used; default and stability
        limit: :func:`drill_plant.integrator.integration_step`).
    record_every : int
        Keep every R-th cycle (the runs are computed at every cycle regardless).
    lean : bool
        Keep only the speeds, applied torque and phase (:meth:`ClosedLoop.run_speeds`).
    workspace : dict, optional
        With ``lean``: the record arrays kept between calls (:meth:`ClosedLoop.run_speeds`).

    Returns
    -------
    BatchResult, or SpeedRecord with ``lean``
    """
    duration = check_number("duration", duration, 0.0, strict=True)
    control_period = check_number("control_period", control_period, 0.0, strict=True)
    if step is not None:
        step = min(check_number("step", step, 0.0, strict=True), control_period)
    loop = ClosedLoop(specs, control_period, step)
    n_periods = int(round(duration / control_period))
    return (loop.run_speeds(n_periods, record_every, workspace) if lean
            else loop.run(n_periods, record_every))
