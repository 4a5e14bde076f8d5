"""Equilibria of Section 2.2 and Proposition 1.

At every equilibrium all bodies turn at one speed, so every link carries the
same torque h and its twist is h / k_link.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .friction import friction_coefficient
from .model import DrillStringModel


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium of the drill-string.

    Attributes
    ----------
    speed : float
        Common angular speed of all bodies [rad/s] (0 when stuck).
    link_torque : float
        Torque h carried by every link [N m].
    link_twists : ndarray (N-1,)
        phi_i - phi_{i+1} [rad], table side first.
    torque : float
        Table torque u that holds it [N m].
    """

    speed: float
    link_torque: float
    link_twists: np.ndarray
    torque: float

    def paper_state(self) -> np.ndarray:
        """x of Eq. (5): [speed, twist_1, speed, ..., twist_{N-1}, speed]."""
        x = np.full(2 * len(self.link_twists) + 1, self.speed)
        x[1::2] = self.link_twists
        return x

    def angles(self, bit_angle: float = 0.0) -> np.ndarray:
        """Absolute angles with the bit at ``bit_angle`` [rad]."""
        return bit_angle + np.concatenate([np.cumsum(self.link_twists[::-1])[::-1], [0.0]])


def _slip_torque(model: DrillStringModel, speed: float, wob: float) -> float:
    p = model.params
    return float(friction_coefficient(p, speed) * p.bit_radius * wob)


def stuck_equilibrium(model: DrillStringModel, torque: float) -> Equilibrium:
    """x_s: bit stuck under a constant table torque u (exists for |u| <= tau_s)."""
    return Equilibrium(0.0, float(torque), torque / model.link_stiffness, float(torque))


def desired_equilibrium(model: DrillStringModel, speed: float,
                        weight_on_bit: float | None = None) -> Equilibrium:
    """x-bar of Proposition 1: h = c_rb Omega_d + T_b(Omega_d), u = c_rt Omega_d + h."""
    p = model.params
    wob = p.weight_on_bit if weight_on_bit is None else weight_on_bit
    h = p.bit_viscous_damping * speed + np.sign(speed) * _slip_torque(model, speed, wob)
    return Equilibrium(float(speed), float(h), h / model.link_stiffness,
                       float(p.table_viscous_damping * speed + h))


def constant_speed_equilibria(model: DrillStringModel, torque: float,
                              weight_on_bit: float | None = None,
                              max_speed: float = 100.0) -> list[Equilibrium]:
    """x_c: all Omega_c > 0 with (c_rt + c_rb) Omega_c + T_b(Omega_c) = u, ascending.

    Velocity-weakening friction can give more than one root.
    """
    p = model.params
    wob = p.weight_on_bit if weight_on_bit is None else weight_on_bit
    c = p.table_viscous_damping + p.bit_viscous_damping

    def f(w: float) -> float:
        return c * w + _slip_torque(model, w, wob) - torque

    grid = np.concatenate([np.linspace(1e-9, 10.0, 4001), np.linspace(10.0, max_speed, 2001)[1:]])
    vals = np.array([f(w) for w in grid])
    roots = []
    for i in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0):
        lo, hi = grid[i], grid[i + 1]
        if vals[i] == 0:
            roots.append(lo)
            continue
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if np.sign(f(mid)) == np.sign(f(lo)):
                lo = mid
            else:
                hi = mid
        roots.append(0.5 * (lo + hi))
    out = []
    for w in sorted(set(roots)):
        eq = desired_equilibrium(model, w, wob)
        out.append(Equilibrium(eq.speed, eq.link_torque, eq.link_twists, float(torque)))
    return out
