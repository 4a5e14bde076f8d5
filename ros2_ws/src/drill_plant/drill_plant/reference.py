"""Independent reference solution of the hybrid drill-string with scipy (tests and benchmarks
only).

Each mode (stick, slip+, slip-) is integrated by ``scipy.integrate.solve_ivp`` (DOP853)
with a terminal event function at its switch; nothing is shared with
:mod:`drill_plant.integrator` but the matrices of :mod:`drill_plant.model` and the
friction law of :mod:`drill_plant.friction`.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .friction import slip_friction_torque, static_friction_torque
from .model import DrillStringModel
from .parameters import DrillStringParameters


class EventDrivenReference:
    """Event-driven solution under a torque held constant over each call of :meth:`advance`."""

    def __init__(self, params: DrillStringParameters, rtol: float = 1e-12,
                 atol: float = 1e-12) -> None:
        from scipy.integrate import solve_ivp  # scipy is a test/benchmark dependency
        self._solve_ivp = solve_ivp
        self.params = params
        m = DrillStringModel.from_parameters(params)
        self.n = m.n_bodies
        self.J, self.C, self.K = m.inertia, m.damping, m.stiffness
        self.rtol, self.atol = rtol, atol
        self.t = 0.0
        self.y = np.zeros(2 * self.n)
        self.mode = 0  # 0 stick, +-1 slip direction
        self.onsets: list[float] = []
        self.sticks: list[float] = []

    def reaction(self, y: np.ndarray) -> float:
        """The bit's reaction torque in the stuck phase for the state ``y`` [N m]."""
        n = self.n
        return float(-(self.C[-1] @ y[n:] + self.K[-1] @ y[:n]))

    def _rhs(self, t, y, mode, torque):
        n, p = self.n, self.params
        force = -(self.C @ y[n:] + self.K @ y[:n])
        force[0] += torque
        if mode == 0:
            t_b = force[-1]
        else:
            t_b = float(slip_friction_torque(p, y[2 * n - 1], p.weight_on_bit, mode))
        force[-1] -= t_b
        acc = force / self.J
        if mode == 0:
            acc[-1] = 0.0
        return np.concatenate([y[n:], acc])

    def advance(self, duration: float, torque: float) -> None:
        """Integrate ``duration`` [s] with the table torque ``torque`` [N m] held."""
        t_end = self.t + duration
        n = self.n
        tau_s = float(static_friction_torque(self.params, self.params.weight_on_bit))
        while self.t < t_end - 1e-12:
            mode = self.mode
            if mode == 0:
                def ev(t, y, mode, torque):
                    return abs(self.reaction(y)) - tau_s
                ev.direction = 1
            else:
                def ev(t, y, mode, torque):
                    return y[2 * n - 1]
                ev.direction = -mode
            ev.terminal = True
            sol = self._solve_ivp(self._rhs, (self.t, t_end), self.y, method="DOP853",
                                  rtol=self.rtol, atol=self.atol, events=ev, args=(mode, torque))
            self.t, self.y = float(sol.t[-1]), sol.y[:, -1].copy()
            if sol.status != 1:
                self.t = t_end
                break
            if mode == 0:
                self.mode = 1 if self.reaction(self.y) > 0 else -1
                self.onsets.append(self.t)
            else:
                self.y[2 * n - 1] = 0.0
                tau_r = self.reaction(self.y)
                if abs(tau_r) <= tau_s:
                    self.mode = 0
                    self.sticks.append(self.t)
                else:
                    self.mode = 1 if tau_r > 0 else -1


def closed_loop_reference(params: DrillStringParameters,
                          torque_source: Callable[[float, np.ndarray, np.ndarray], float],
                          duration: float, control_period: float) -> EventDrivenReference:
    """The reference under a sampled torque source (zero-order hold)."""
    ref = EventDrivenReference(params)
    n = ref.n
    for k in range(int(round(duration / control_period))):
        u = torque_source(k * control_period, ref.y[:n].copy(), ref.y[n:].copy())
        ref.advance(control_period, float(u[0] if isinstance(u, tuple) else u))
    return ref
