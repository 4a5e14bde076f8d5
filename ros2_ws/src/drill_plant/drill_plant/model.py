"""Lumped-parameter drill-string of paper Eq. (1): matrices, state layout, energy.

State layout used by the integrator (one row per simulation in a batch)::

    X = [phi_0 .. phi_{N-1}, omega_0 .. omega_{N-1}, E_in, E_visc, E_fric]

with bodies ordered [table, pipe 1..n, collar, bit] and three work integrals
[J]: work of the table torque, viscous dissipation, friction work (at the bit
and, on a field string, at the wall along the string).

Every string is a chain: N bodies, N - 1 links (stiffness, damping), viscous
damping of each body to ground and, for deviated wells, side friction of each
body against the wall. The paper's string (:meth:`DrillStringModel.from_parameters`)
and a field string from pipe geometry (:mod:`drill_plant.strings`) are two ways to
fill the same arrays.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .parameters import DrillStringParameters


@dataclass(frozen=True)
class DrillStringModel:
    """Inertia, damping and stiffness matrices of Eq. (1) for given parameters.

    Attributes
    ----------
    params : DrillStringParameters
    inertia : ndarray, shape (N,)
        Diagonal of J [kg m^2].
    damping, stiffness : ndarray, shape (N, N)
        C [N m s/rad] and K [N m/rad] of Eq. (1), dense, built on first access: the
        integrators work on the chain arrays, only linear analyses need the matrices.
    link_damping, link_stiffness : ndarray, shape (N-1,)
        Damping and stiffness of the N-1 links, table side first.
    ground_damping : ndarray, shape (N,)
        Viscous damping of each body to ground [N m s/rad] (c_rt, c_rb; fluid drag).
    side_kinetic, side_excess : ndarray, shape (N,)
        Side (wall-contact) friction of each body [N m]: kinetic torque and the static
        excess over it; the regularised law is
        ``T = (side_kinetic + side_excess exp(-|w| / side_stribeck_speed)) w / sqrt(w^2 + eps^2)``
        with ``eps = side_regularisation_speed``. Zero on the paper's strings.
    side_regularisation_speed, side_stribeck_speed : float
        eps and the Stribeck speed of the side friction [rad/s].
    """

    params: DrillStringParameters
    inertia: np.ndarray
    link_damping: np.ndarray
    link_stiffness: np.ndarray
    ground_damping: np.ndarray
    side_kinetic: np.ndarray
    side_excess: np.ndarray
    side_regularisation_speed: float = 0.05
    side_stribeck_speed: float = 0.1

    def __post_init__(self) -> None:
        if self.has_side_friction and not (self.side_regularisation_speed > 0
                                           and self.side_stribeck_speed > 0):
            raise ValueError(
                "side friction needs side_regularisation_speed > 0 and side_stribeck_speed > 0")

    @classmethod
    def from_chain(cls, params: DrillStringParameters, inertia, link_stiffness, link_damping,
                   ground_damping, side_kinetic=None, side_excess=None,
                   side_regularisation_speed: float = 0.05,
                   side_stribeck_speed: float = 0.1) -> "DrillStringModel":
        """A model from the arrays of a chain (a field string); ``params`` gives the bit-rock
        friction."""
        inertia, k, c, g = (np.asarray(a, dtype=float)
                            for a in (inertia, link_stiffness, link_damping, ground_damping))
        n = len(inertia)
        if n < 3 or k.shape != (n - 1,) or c.shape != (n - 1,) or g.shape != (n,):
            raise ValueError(f"a chain of {n} bodies needs {n - 1} links and {n} ground dampers")
        if not (np.all(inertia > 0) and np.all(k > 0) and np.all(c >= 0) and np.all(g >= 0)):
            raise ValueError("chain inertias and stiffnesses must be > 0, dampings >= 0")
        sk = np.zeros(n) if side_kinetic is None else np.asarray(side_kinetic, dtype=float)
        se = np.zeros(n) if side_excess is None else np.asarray(side_excess, dtype=float)
        if sk.shape != (n,) or se.shape != (n,) or np.any(sk < 0) or np.any(se < 0):
            raise ValueError("side friction torques must be N values >= 0")
        return cls(params, inertia, c, k, g, sk, se, float(side_regularisation_speed),
                   float(side_stribeck_speed))

    @classmethod
    def from_parameters(cls, p: DrillStringParameters) -> "DrillStringModel":
        """The paper's chain from Table-1 style parameters, or a field string's from its
        geometry."""
        if p.string:
            from .string_presets import model_of_parameters
            return model_of_parameters(p)
        n = p.n_pipes
        jp, kp, cp = p.pipe_inertia, p.pipe_stiffness, p.pipe_damping
        if p.pipe_values == "split":
            jp, kp, cp = jp / n, kp * n, cp * n
        inertia = np.array([p.table_inertia] + [jp] * n + [p.collar_inertia, p.bit_inertia])
        link_k = np.array([kp] * n + [p.pipe_collar_stiffness, p.collar_bit_stiffness])
        link_c = np.array([cp] * n + [p.pipe_collar_damping, p.collar_bit_damping])
        ground_c = np.zeros(n + 3)
        ground_c[0], ground_c[-1] = p.table_viscous_damping, p.bit_viscous_damping
        none = np.zeros(n + 3)
        return cls(p, inertia, link_c, link_k, ground_c, none, none)

    @cached_property
    def damping(self) -> np.ndarray:
        """C of Eq. (1) [N m s/rad], (N, N): the links' tridiagonal part plus the ground
        dampers."""
        return _chain(self.link_damping) + np.diag(self.ground_damping)

    @cached_property
    def stiffness(self) -> np.ndarray:
        """K of Eq. (1) [N m/rad], (N, N), tridiagonal."""
        return _chain(self.link_stiffness)

    @property
    def has_side_friction(self) -> bool:
        """The string has wall friction along it (a deviated well)."""
        return bool(np.any(self.side_kinetic) or np.any(self.side_excess))

    @property
    def chain(self) -> np.ndarray:
        """The chain as the compiled core takes it: rows link_k, link_c (padded to N), ground,
        side."""
        n = self.n_bodies
        out = np.zeros((5, n))
        out[0, :-1], out[1, :-1] = self.link_stiffness, self.link_damping
        out[2], out[3], out[4] = self.ground_damping, self.side_kinetic, self.side_excess
        return out

    def side_friction(self, velocities: np.ndarray) -> np.ndarray:
        """Side friction torque of every body [N m] (last axis = bodies; zero without it)."""
        w = np.asarray(velocities, dtype=float)
        t = self.side_kinetic + self.side_excess * np.exp(-np.abs(w) / self.side_stribeck_speed)
        return t * w / np.sqrt(w * w + self.side_regularisation_speed ** 2)

    def max_stable_step(self) -> float:
        """Largest RK4 step [s] inside the stability region for the stiffest mode of the chain.

        RK4 is stable for ``h |lambda| <= 2.78`` on the imaginary axis; the bound uses the
        Gershgorin estimate of the largest eigenvalue of ``M^-1 K`` (and of ``M^-1 C`` for
        the damping, and the slope of the regularised side friction), with a factor 0.8 margin.
        """
        n = self.n_bodies
        kd = np.zeros(n)
        kd[:-1] += self.link_stiffness
        kd[1:] += self.link_stiffness
        cd = np.zeros(n)
        cd[:-1] += self.link_damping
        cd[1:] += self.link_damping
        w_max = float(np.sqrt(np.max(2 * kd / self.inertia)))
        rate = float(np.max((2 * cd + self.ground_damping) / self.inertia))
        if self.has_side_friction:
            rate = max(rate, float(np.max((self.side_kinetic + self.side_excess)
                                          / (self.side_regularisation_speed * self.inertia))))
        return 0.8 * min(2.78 / w_max, 2.78 / rate if rate > 0 else math.inf)
    @property
    def n_bodies(self) -> int:
        """Bodies of the chain N (table, pipe nodes, collar, bit)."""
        return len(self.inertia)

    @property
    def state_size(self) -> int:
        """Length of the integrator state X (2N + 3)."""
        return 2 * self.n_bodies + 3

    def reaction_torque(self, angles: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """tau_r = c_b(w_r - w_b) + k_b(phi_r - phi_b) - c_rb w_b [N m] (last axis = bodies)."""
        return (self.link_damping[-1] * (velocities[..., -2] - velocities[..., -1])
                + self.link_stiffness[-1] * (angles[..., -2] - angles[..., -1])
                - self.ground_damping[-1] * velocities[..., -1])

    def kinetic_energy(self, velocities: np.ndarray) -> np.ndarray:
        """sum J_i w_i^2 / 2 [J]."""
        return 0.5 * np.sum(self.inertia * velocities ** 2, axis=-1)

    def elastic_energy(self, angles: np.ndarray) -> np.ndarray:
        """sum k_i (phi_i - phi_{i+1})^2 / 2 [J]."""
        return 0.5 * np.sum(self.link_stiffness * np.diff(angles, axis=-1) ** 2, axis=-1)

    def initial_state(self, angles: np.ndarray | None = None,
                      velocities: np.ndarray | None = None) -> np.ndarray:
        """Integrator state X from angles and velocities (default: all at rest, untwisted)."""
        x = np.zeros(self.state_size)
        nb = self.n_bodies
        if angles is not None:
            x[:nb] = angles
        if velocities is not None:
            x[nb:2 * nb] = velocities
        return x


def paper_state(angles: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """State x of paper Eq. (5): [w_t, phi_t - phi_1, w_1, ..., w_r, phi_r - phi_b, w_b]."""
    n = len(angles)
    x = np.empty(2 * n - 1)
    x[0::2] = velocities
    x[1::2] = -np.diff(angles)
    return x


def _chain(link: np.ndarray) -> np.ndarray:
    """Tridiagonal matrix of a chain of links (no ground element)."""
    n = len(link) + 1
    m = np.zeros((n, n))
    for i, v in enumerate(link):
        m[i, i] += v
        m[i + 1, i + 1] += v
        m[i, i + 1] -= v
        m[i + 1, i] -= v
    return m
