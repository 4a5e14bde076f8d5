"""Lumped-parameter drill-string of paper Eq. (1): matrices, state layout, energy.

State layout used by the integrator (one row per simulation in a batch)::

    X = [phi_0 .. phi_{N-1}, omega_0 .. omega_{N-1}, E_in, E_visc, E_fric]

with bodies ordered [table, pipe 1..n, collar, bit] and three work integrals
[J]: work of the table torque, viscous dissipation, friction work at the bit.
"""
from __future__ import annotations

from dataclasses import dataclass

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
        C [N m s/rad] and K [N m/rad] of Eq. (1).
    link_damping, link_stiffness : ndarray, shape (N-1,)
        Damping and stiffness of the N-1 links, table side first.
    """

    params: DrillStringParameters
    inertia: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    link_damping: np.ndarray
    link_stiffness: np.ndarray

    @classmethod
    def from_parameters(cls, p: DrillStringParameters) -> "DrillStringModel":
        n = p.n_pipes
        jp, kp, cp = p.pipe_inertia, p.pipe_stiffness, p.pipe_damping
        if p.pipe_values == "split":
            jp, kp, cp = jp / n, kp * n, cp * n
        inertia = np.array([p.table_inertia] + [jp] * n + [p.collar_inertia, p.bit_inertia])
        link_k = np.array([kp] * n + [p.pipe_collar_stiffness, p.collar_bit_stiffness])
        link_c = np.array([cp] * n + [p.pipe_collar_damping, p.collar_bit_damping])
        ground_c = np.zeros(n + 3)
        ground_c[0], ground_c[-1] = p.table_viscous_damping, p.bit_viscous_damping
        return cls(p, inertia, _chain(link_c) + np.diag(ground_c), _chain(link_k), link_c, link_k)

    @property
    def n_bodies(self) -> int:
        return len(self.inertia)

    @property
    def state_size(self) -> int:
        """Length of the integrator state X (2N + 3)."""
        return 2 * self.n_bodies + 3

    def reaction_torque(self, angles: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """tau_r = c_b(w_r - w_b) + k_b(phi_r - phi_b) - c_rb w_b [N m] (last axis = bodies)."""
        p = self.params
        return (p.collar_bit_damping * (velocities[..., -2] - velocities[..., -1])
                + p.collar_bit_stiffness * (angles[..., -2] - angles[..., -1])
                - p.bit_viscous_damping * velocities[..., -1])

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
