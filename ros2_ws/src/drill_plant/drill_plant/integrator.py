"""Hybrid fixed-step RK4 integrator with exact stick/slip switching.

Between switching instants the smooth dynamics are integrated with classic
RK4. After every step the guard of each simulation is checked:

* slipping in direction d: ``g = d * omega_b`` must stay >= 0 (the bit stops or
  reverses when it reaches 0);
* stuck: ``g = tau_s - |tau_r|`` must stay >= 0 (the bit breaks loose).

When a guard turns negative, the instant inside the step is located by the
Illinois (modified regula-falsi) method on RK4 sub-steps from the start of the
step, the mode is switched there and the rest of the step is integrated. A
stuck bit has omega_b = 0 exactly and T_b = tau_r, so it stays exactly at rest.

Everything is vectorised over a leading batch axis; a single simulation is a
batch of one. Regular steps use :class:`~drill_plant.stage_rk4.StageRK4`, the same RK4 step written
as a few matrix products (the modes fixed, the system is linear but for the scalar bit friction);
sub-steps at switches use the right-hand side directly.

A batch of one spends its time in numpy's per-call overhead, so
:meth:`HybridIntegrator.advance_single` runs the same algorithm compiled
(``_hybrid_core.c``, built with the package) when it is available; the numpy
code is the reference it is tested against (test_hybrid_core.py). The
``compiled`` argument chooses explicitly.

A step that holds more than ``MAX_EVENTS_PER_STEP`` switches is not finished
(the state stays at the last switch): both paths count it in
:attr:`HybridIntegrator.event_overflows` so a run can report it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .friction import PHASE_SLIP, PHASE_STICK, PHASE_STICK_TO_SLIP, slip_friction_torque
from .friction import bit_torque as _bit_torque
from .model import DrillStringModel
from .stage_rk4 import StageRK4

try:
    from ._hybrid_core import Core as _CompiledCore
except ImportError:  # built without a C compiler: the numpy path does everything
    _CompiledCore = None

#: default integration step [s]: omega_max*h = 0.02 for the Liu string (docs/model.md)
DEFAULT_STEP = 1e-2
MAX_EVENTS_PER_STEP = 16  # the same in _hybrid_core.c
# Up to this many bodies the numpy batch path forms the link torques as one dense product
# (faster than the stencil for short chains); above it the chain stencil keeps memory O(N).
DENSE_BODIES = 64
_LOCATE_TOL = 1e-13
_LOCATE_MAX_ITER = 80


def integration_step(model: DrillStringModel, step: float | None = None,
                     control_period: float | None = None) -> float:
    """The RK4 step for ``model`` [s].

    ``step`` given: it (at most ``control_period``), unless it exceeds the stability limit of the
    chain (:meth:`DrillStringModel.max_stable_step`), an error naming the limit. Not given:
    ``min(DEFAULT_STEP, control_period, limit)``, so a field string gets a stable step by default.
    """
    limit = model.max_stable_step()
    period = math.inf if control_period is None else float(control_period)
    if step is None:
        return min(DEFAULT_STEP, period, limit)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"integration step must be > 0, got {step!r}")
    step = min(float(step), period)
    if step > limit * (1 + 1e-9):
        raise ValueError(f"integration step {step:g} s exceeds the RK4 stability limit "
                         f"{limit:.3g} s of this string ({model.n_bodies} bodies); use a step <= "
                         f"{limit:.3g} s or leave it unset")
    return step


@dataclass
class HybridState:
    """Mutable batch state of the hybrid system.

    Attributes
    ----------
    x : ndarray, shape (B, 2N + 3)
        Integrator state, layout of :mod:`drill_plant.model`.
    stuck : ndarray of bool, shape (B,)
        Bit in the stick phase (omega_b == 0 exactly).
    direction : ndarray, shape (B,)
        Slip direction +1 / -1 (kept while stuck: the last one).
    time : ndarray, shape (B,)
        Simulated time of each simulation [s].
    events : list or None
        When a list, every switch is appended as ``(index, time, kind)`` with
        kind ``"stick"``, ``"reverse"`` or ``"slip_onset"``.
    """

    x: np.ndarray
    stuck: np.ndarray
    direction: np.ndarray
    time: np.ndarray | None = None
    events: list | None = None

    def __post_init__(self) -> None:
        if self.time is None:
            self.time = np.zeros(self.x.shape[0])

    @classmethod
    def from_state(cls, x0: np.ndarray, batch: int | None = None) -> "HybridState":
        """Batch state from X (shape (M,) repeated ``batch`` times, or (B, M)).

        A bit at rest starts stuck (it breaks loose at the first step if
        |tau_r| > tau_s); a moving bit slips in the direction of its speed.
        """
        x = np.array(x0, dtype=float, ndmin=2)
        if batch is not None and x.shape[0] == 1:
            x = np.repeat(x, batch, axis=0)
        nb = (x.shape[1] - 3) // 2
        wb = x[:, 2 * nb - 1]
        return cls(x, wb == 0.0, np.where(wb < 0, -1.0, 1.0))

    @property
    def batch(self) -> int:
        """Number of runs integrated together."""
        return self.x.shape[0]


class HybridIntegrator:
    """Integrates the drill-string of Eq. (1) with bit friction Eq. (2).

    Parameters
    ----------
    model : DrillStringModel
    step : float, optional
        Largest RK4 step [s]; an interval given to :meth:`advance` is split
        into equal steps no longer than this (default and limit: :func:`integration_step`).
    compiled : bool or None
        True: :meth:`advance_single` uses the compiled core (an error if it was not
        built); False: the numpy path everywhere; None: compiled when built.

    Attributes
    ----------
    event_overflows : int
        Steps left unfinished because they held more than ``MAX_EVENTS_PER_STEP``
        switches (0 in any sound run).
    """

    def __init__(self, model: DrillStringModel, step: float | None = None,
                 compiled: bool | None = None) -> None:
        step = integration_step(model, step)
        if compiled and _CompiledCore is None:
            raise RuntimeError(
                "drill_plant._hybrid_core was not built (no C compiler at build time)")
        self.event_overflows = 0
        self.model = model
        self.step = float(step)
        self._n = model.n_bodies
        self._inv_inertia = 1.0 / model.inertia
        self._coupling_matrix: np.ndarray | None = None  # the batch path's, built on first use
        self._dense = self._n <= DENSE_BODIES
        p = model.params
        self._bit_radius = p.bit_radius
        self._mu_c = p.coulomb_friction_coefficient
        self._dmu = p.static_friction_coefficient - p.coulomb_friction_coefficient
        self._decay = -p.friction_decay_rate / p.friction_velocity
        self._side = model.has_side_friction
        self._linear: tuple | None = None  # built when the numpy stage path first needs it
        self._stage_cache: dict[float, tuple[StageRK4, StageRK4]] = {}
        self._tau_s_per_newton = model.params.static_friction_coefficient * model.params.bit_radius
        use_compiled = _CompiledCore is not None if compiled is None else compiled
        self.compiled = _CompiledCore(*self.core_arrays()) if use_compiled else None

    def core_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(1/J, chain, scalars): the model as the compiled core takes it."""
        m = self.model
        scalars = np.array([self._bit_radius, self._mu_c, self._dmu, self._decay,
                            self._tau_s_per_newton, m.link_damping[-1], m.link_stiffness[-1],
                            m.ground_damping[-1], m.side_regularisation_speed,
                            m.side_stribeck_speed])
        return self._inv_inertia.copy(), np.ascontiguousarray(m.chain.reshape(-1)), scalars

    # -- dynamics -----------------------------------------------------------
    def rhs(self, x: np.ndarray, torque: np.ndarray, wob: np.ndarray,
            stuck: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Time derivative of the batch state X (with the modes held fixed)."""
        return self._rhs(x, torque, wob, stuck, direction, bool(np.any(stuck)))

    def _rhs(self, x, torque, wob, stuck, direction, any_stuck):
        # one product gives the internal torques -(Kq + Cw) and Cw (for the dissipation)
        n = self._n
        w = x[:, n:2 * n]
        if self._dense:
            y = x[:, :2 * n] @ self._coupling
            internal = y[:, :n]
            viscous_work = np.einsum("ij,ij->i", y[:, n:], w)
        else:
            internal, viscous_work = self._chain_torques(x[:, :n], w)
        wb = x[:, 2 * n - 1]
        side_work = 0.0
        if self._side:
            t_side = self.model.side_friction(w)
            internal -= t_side
            side_work = np.einsum("ij,ij->i", t_side, w)
        t_b = slip_friction_torque(self.model.params, wb, wob, direction)
        if any_stuck:
            t_b = np.where(stuck, internal[:, n - 1], t_b)
        dx = np.empty_like(x)
        dx[:, :n] = w
        np.multiply(internal, self._inv_inertia, out=dx[:, n:2 * n])
        dx[:, n] += torque * self._inv_inertia[0]
        dx[:, 2 * n - 1] -= t_b * self._inv_inertia[-1]
        if any_stuck:
            dx[stuck, 2 * n - 1] = 0.0
        dx[:, 2 * n] = torque * x[:, n]
        dx[:, 2 * n + 1] = viscous_work
        dx[:, 2 * n + 2] = t_b * wb + side_work
        return dx

    def _chain_torques(self, phi: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """-(K phi + C w) of every body [N m] and the viscous power w^T C w [W], from the links."""
        m = self.model
        dw = w[:, :-1] - w[:, 1:]
        link = m.link_stiffness * (phi[:, :-1] - phi[:, 1:]) + m.link_damping * dw
        internal = -m.ground_damping * w
        internal[:, :-1] -= link
        internal[:, 1:] += link
        power = np.einsum("ij,ij->i", m.link_damping * dw, dw)
        return internal, power + np.einsum("ij,ij->i", m.ground_damping * w, w)

    def rk4(self, x: np.ndarray, h: np.ndarray, torque: np.ndarray, wob: np.ndarray,
            stuck: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """One classic RK4 step of length h (shape (B,)) with fixed modes."""
        hc = h[:, None]
        half = 0.5 * hc
        a = bool(np.any(stuck))
        k1 = self._rhs(x, torque, wob, stuck, direction, a)
        k2 = self._rhs(x + half * k1, torque, wob, stuck, direction, a)
        k3 = self._rhs(x + half * k2, torque, wob, stuck, direction, a)
        k4 = self._rhs(x + hc * k3, torque, wob, stuck, direction, a)
        return x + (hc / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    @property
    def _coupling(self) -> np.ndarray:
        """[[-K, 0], [-C, C]] (2N x 2N): the batch right-hand side's link torques as one product.

        Built when a batch is first advanced: a single run through the compiled core (the plant
        node) never needs this dense matrix.
        """
        if self._coupling_matrix is None:
            n, model = self._n, self.model
            c = np.zeros((2 * n, 2 * n))
            c[:n, :n] = -model.stiffness
            c[n:, :n] = -model.damping
            c[n:, n:] = model.damping
            self._coupling_matrix = c
        return self._coupling_matrix

    def _linear_parts(self) -> tuple:
        if self._linear is None:
            n, model = self._n, self.model
            a = np.zeros((2 * n, 2 * n))
            a[:n, n:] = np.eye(n)
            a[n:, :n] = -model.stiffness * self._inv_inertia[:, None]
            a[n:, n:] = -model.damping * self._inv_inertia[:, None]
            b = np.zeros(2 * n)
            b[n] = self._inv_inertia[0]
            fric = np.zeros(2 * n)
            fric[2 * n - 1] = -self._inv_inertia[-1]
            a_stick = a.copy()
            a_stick[2 * n - 1] = 0.0
            self._linear = (a, b, fric, a_stick)
        return self._linear

    def _stages(self, h: float) -> tuple[StageRK4, StageRK4]:
        pair = self._stage_cache.get(h)
        if pair is None:
            a, b, fric, a_stick = self._linear_parts()
            wb = 2 * self._n - 1
            pair = (StageRK4(a, b, fric, wb, h), StageRK4(a_stick, b, np.zeros_like(fric), wb, h))
            if len(self._stage_cache) > 16:
                self._stage_cache.clear()
            self._stage_cache[h] = pair
        return pair

    def _stage_step(self, st: StageRK4, x: np.ndarray, torque: np.ndarray, wob: np.ndarray,
                    direction: np.ndarray, slipping: bool) -> np.ndarray:
        n, m = self._n, st.size
        xs = x[:, :m]
        z = xs @ st.alpha + torque[:, None] * st.beta
        f = np.zeros_like(z)
        if slipping:
            params = self.model.params
            for j in range(4):
                if j:
                    z[:, j] += f[:, :j] @ st.gamma[j, :j]
                f[:, j] = slip_friction_torque(params, z[:, j], wob, direction)
        y = xs @ st.p_t + torque[:, None] * st.q + f @ st.r_t
        w = y[:, m:].reshape(-1, 4, n)
        dissipation = np.sum((w @ self.model.damping) * w, axis=2) @ st.weights
        out = np.empty_like(x)
        out[:, :m] = y[:, :m]
        out[:, m] = x[:, m] + torque * (y[:, 0] - xs[:, 0])
        out[:, m + 1] = x[:, m + 1] + dissipation
        out[:, m + 2] = x[:, m + 2] + (f * z) @ st.weights
        return out

    def fast_rk4(self, x: np.ndarray, h: float, torque: np.ndarray, wob: np.ndarray,
                 stuck: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """The RK4 step of :meth:`rk4` for one step size h, through :class:`StageRK4`.

        The stages are linear but for the bit friction; with side friction (nonlinear in every
        body's speed) or above ``DENSE_BODIES`` bodies (the stage matrices are dense) the step is
        :meth:`rk4` itself.
        """
        if self._side or not self._dense:
            return self.rk4(x, np.full(x.shape[0], h), torque, wob, stuck, direction)
        slip_st, stick_st = self._stages(h)
        if not stuck.any():
            return self._stage_step(slip_st, x, torque, wob, direction, True)
        if stuck.all():
            return self._stage_step(stick_st, x, torque, wob, direction, False)
        return np.where(stuck[:, None],
                        self._stage_step(stick_st, x, torque, wob, direction, False),
                        self._stage_step(slip_st, x, torque, wob, direction, True))

    def reaction_torque(self, x: np.ndarray) -> np.ndarray:
        """tau_r of every simulation in the batch [N m]."""
        n = self._n
        return self.model.reaction_torque(x[:, :n], x[:, n:2 * n])

    def bit_torque(self, state: HybridState, wob: np.ndarray) -> np.ndarray:
        """Friction torque T_b of Eq. (2) in the current modes [N m]
        (:func:`friction.bit_torque`)."""
        n = self._n
        return _bit_torque(self.model.params, self.reaction_torque(state.x), state.x[:, 2 * n - 1],
                           wob, state.stuck, state.direction)

    # -- switching ----------------------------------------------------------
    def _guard(self, x: np.ndarray, stuck: np.ndarray, direction: np.ndarray,
               tau_s: np.ndarray) -> np.ndarray:
        slip_g = direction * x[:, 2 * self._n - 1]
        if not stuck.any():
            return slip_g
        return np.where(stuck, tau_s - np.abs(self.reaction_torque(x)), slip_g)

    def _switch(self, x: np.ndarray, stuck: np.ndarray, direction: np.ndarray,
                tau_s: np.ndarray, events: list | None = None, index: np.ndarray | None = None,
                times: np.ndarray | None = None) -> np.ndarray:
        """Apply the mode change at a located event (in place); return broke-loose flags."""
        was_stuck = stuck.copy()
        old_direction = direction.copy()
        x[:, 2 * self._n - 1] = np.where(was_stuck, x[:, 2 * self._n - 1], 0.0)
        tau_r = self.reaction_torque(x)
        sticks = ~was_stuck & (np.abs(tau_r) <= tau_s)
        stuck[:] = sticks
        direction[:] = np.where(sticks, direction, np.where(tau_r < 0, -1.0, 1.0))
        if events is not None:
            for i, t, ws, st, d0, d1 in zip(index, times, was_stuck, sticks, old_direction,
                                            direction):
                kind = "slip_onset" if ws else ("stick" if st
                                                else ("reverse" if d1 != d0 else "slip"))
                events.append((int(i), float(t), kind))
        return was_stuck

    def _locate(self, x0, h, torque, wob, stuck, direction, tau_s, g1):
        """Illinois root-finding of the guard on sub-steps; return theta in (0, 1]."""
        lo = np.zeros_like(h)
        hi = np.ones_like(h)
        glo = np.maximum(self._guard(x0, stuck, direction, tau_s), 0.0)
        ghi = g1.copy()
        side = np.zeros(h.shape, dtype=np.int8)
        for _ in range(_LOCATE_MAX_ITER):
            if np.all(hi - lo <= _LOCATE_TOL):
                break
            denom = ghi - glo
            theta = np.where(denom != 0, hi - ghi * (hi - lo) / np.where(denom != 0, denom, 1.0),
                             0.5 * (lo + hi))
            bad = ~((theta > lo) & (theta < hi))
            theta = np.where(bad, 0.5 * (lo + hi), theta)
            g = self._guard(self.rk4(x0, theta * h, torque, wob, stuck, direction),
                            stuck, direction, tau_s)
            neg = g < 0
            glo = np.where(neg & (side == 1), 0.5 * glo, glo)
            ghi = np.where(~neg & (side == -1), 0.5 * ghi, ghi)
            hi, ghi = np.where(neg, theta, hi), np.where(neg, g, ghi)
            lo, glo = np.where(neg, lo, theta), np.where(neg, glo, g)
            side = np.where(neg, 1, -1).astype(np.int8)
        return hi

    def _step(self, state: HybridState, h: float, torque: np.ndarray, wob: np.ndarray,
              tau_s: np.ndarray) -> np.ndarray | None:
        """One step of length h; return the broke-loose flags (None: nobody broke loose)."""
        broke = None
        if state.stuck.any():
            # a WOB step or an initial condition may already exceed static friction
            loose = state.stuck & (np.abs(self.reaction_torque(state.x)) > tau_s)
            if loose.any():
                broke = loose
                idx = np.flatnonzero(loose)
                x, st, d = state.x[idx], state.stuck[idx], state.direction[idx]
                self._switch(x, st, d, tau_s[idx], state.events, idx, state.time[idx])
                state.x[idx], state.stuck[idx], state.direction[idx] = x, st, d
        x1 = self.fast_rk4(state.x, h, torque, wob, state.stuck, state.direction)
        g1 = self._guard(x1, state.stuck, state.direction, tau_s)
        ok = g1 >= 0
        if ok.all():
            state.x = x1
            state.time += h
            return broke
        broke = np.zeros(state.batch, dtype=bool) if broke is None else broke
        remaining = np.where(ok, 0.0, h)
        idx = np.flatnonzero(~ok)
        x0 = state.x[idx]
        state.x[ok] = x1[ok]
        g1 = g1[idx]
        for _ in range(MAX_EVENTS_PER_STEP):
            st, d = state.stuck[idx], state.direction[idx]
            u, wb, ts, rem = torque[idx], wob[idx], tau_s[idx], remaining[idx]
            theta = self._locate(x0, rem, u, wb, st, d, ts, g1)
            xe = self.rk4(x0, theta * rem, u, wb, st, d)
            st_e, d_e = st.copy(), d.copy()
            t_ev = state.time[idx] + h - rem + theta * rem if state.events is not None else None
            broke[idx] |= self._switch(xe, st_e, d_e, ts, state.events, idx, t_ev)
            state.x[idx], state.stuck[idx], state.direction[idx] = xe, st_e, d_e
            remaining[idx] = rem * (1.0 - theta)
            idx = idx[remaining[idx] > 0]
            if idx.size == 0:
                break
            # the rest of the step in the new modes; another switch is located likewise
            x0, st, d, rem = state.x[idx], state.stuck[idx], state.direction[idx], remaining[idx]
            x1 = self.rk4(x0, rem, torque[idx], wob[idx], st, d)
            g1 = self._guard(x1, st, d, tau_s[idx])
            ok = g1 >= 0
            state.x[idx[ok]] = x1[ok]
            remaining[idx[ok]] = 0.0
            x0, g1, idx = x0[~ok], g1[~ok], idx[~ok]
            if idx.size == 0:
                break
        else:
            self.event_overflows += int(idx.size)
        state.time += h
        return broke

    def advance(self, state: HybridState, duration: float, torque: np.ndarray | float,
                wob: np.ndarray | float) -> np.ndarray:
        """Advance every simulation by ``duration`` [s] at constant torque and WOB.

        Returns
        -------
        ndarray of int, shape (B,)
            Friction phase at the end: PHASE_STICK, PHASE_STICK_TO_SLIP (broke
            loose during the interval and slipping now) or PHASE_SLIP.
        """
        b = state.batch
        u = np.asarray(torque, dtype=float).reshape(-1)
        w = np.asarray(wob, dtype=float).reshape(-1)
        u = u if u.size == b else np.full(b, u[0])
        w = w if w.size == b else np.full(b, w[0])
        tau_s = self._tau_s_per_newton * w
        n_steps = max(1, math.ceil(duration / self.step - 1e-9))
        h = duration / n_steps
        broke = None
        for _ in range(n_steps):
            b_k = self._step(state, h, u, w, tau_s)
            if b_k is not None:
                broke = b_k if broke is None else broke | b_k
        if broke is None:
            return np.where(state.stuck, PHASE_STICK, PHASE_SLIP)
        return np.where(state.stuck, PHASE_STICK, np.where(broke, PHASE_STICK_TO_SLIP, PHASE_SLIP))

    def advance_single(self, state: HybridState, duration: float, torque: float,
                       wob: float) -> tuple[int, float]:
        """:meth:`advance` for a batch of one, compiled when available.

        Returns
        -------
        phase : int
            Friction phase at the end (as :meth:`advance`).
        bit_torque : float
            Friction torque T_b at the end [N m] (as :meth:`bit_torque`).
        """
        if self.compiled is None or state.batch != 1:
            phase = int(self.advance(state, duration, torque, wob)[0])
            return phase, float(self.bit_torque(state, np.array([float(wob)]))[0])
        events = None if state.events is None else []
        phase, t_b, overflows = self.compiled.advance(state.x, state.stuck, state.direction,
                                                      state.time, duration, self.step, torque, wob,
                                                      events)
        self.event_overflows += overflows
        if events:
            state.events.extend((0, te, kind) for te, kind in events)
        return phase, t_b
