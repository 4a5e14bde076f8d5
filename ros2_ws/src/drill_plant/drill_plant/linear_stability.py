"""Linear stability of steady drilling: the slip law's slope at the bit, the growth rate of the
string linearised about steady rotation under constant torque, the critical bit speed below which
that rotation is unstable, the first torsional mode and the series stiffness.

The physics the robustness study (``drill_studies.robustness``) cites for where each controller
holds; every function takes a :class:`~drill_plant.parameters.DrillStringParameters`. SI units.
"""
from __future__ import annotations

import math

import numpy as np

from .model import DrillStringModel


def friction_slope(p, speed: float, wob: float) -> float:
    """d T_b / d omega_b of the slip law at steady rotation [N m s/rad] (negative: velocity
    weakening)."""
    return -(p.static_friction_coefficient - p.coulomb_friction_coefficient) * p.bit_radius \
        * wob * p.friction_decay_rate / p.friction_velocity \
        * math.exp(-p.friction_decay_rate * speed / p.friction_velocity)


def open_loop_growth(p, speed: float, wob: float) -> float:
    """Largest real part of the string linearised about steady rotation at ``speed`` under constant
    torque [1/s].

    The slip law's slope acts as a (negative) damper at the bit; the rigid-body rotation mode
    (eigenvalue 0) is left out.
    """
    m = DrillStringModel.from_parameters(p)
    n = m.n_bodies
    c = m.damping.copy()
    c[-1, -1] += friction_slope(p, speed, wob)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -m.stiffness / m.inertia[:, None]
    a[n:, n:] = -c / m.inertia[:, None]
    ev = np.linalg.eigvals(a)
    ev = ev[np.abs(ev) > 1e-9]
    return float(np.max(ev.real))


def critical_speed(p, wob: float, hi: float = 20.0) -> float:
    """Bit speed below which steady drilling under constant torque is unstable (bisection)
    [rad/s]."""
    if open_loop_growth(p, hi, wob) > 0:
        return math.inf
    if open_loop_growth(p, 1e-3, wob) <= 0:
        return 0.0
    lo = 1e-3
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if open_loop_growth(p, mid, wob) > 0 else (lo, mid)
    return hi


def first_mode_hz(p) -> float:
    """Lowest torsional frequency with the table held (a stiff drive) and a free bit [Hz]."""
    m = DrillStringModel.from_parameters(p)
    k, j = m.stiffness[1:, 1:], m.inertia[1:]
    w2 = np.linalg.eigvals(k / j[:, None])
    return float(np.sqrt(np.min(w2.real)) / (2 * math.pi))


def series_stiffness(p) -> float:
    """Table-to-bit torsional stiffness of the links in series [N m/rad]."""
    m = DrillStringModel.from_parameters(p)
    return float(1.0 / np.sum(1.0 / m.link_stiffness))
