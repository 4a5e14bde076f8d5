"""Torsional modes of a lumped string and the exact two-shaft frequencies they converge to.

``natural_frequencies`` takes a :class:`drill_plant.strings.LumpedString`;
``two_section_frequencies`` solves the frequency equation of two uniform shafts in series
(the check of the lumping in docs/strings.md).
"""
from __future__ import annotations

import math

import numpy as np

from .strings import LumpedString, Section


def natural_frequencies(chain: LumpedString, top: str = "fixed", count: int | None = None,
                        vectors: bool = False):
    """Undamped natural frequencies [Hz], ascending, of the chain with a fixed or free top.

    ``top="fixed"``: the top node is clamped (a stiff speed-controlled drive); ``"free"``: it
    moves with the top-drive inertia, and the rigid-body mode (0 Hz) is left out. With
    ``vectors``, also the mode shapes (angles of all N nodes, the largest scaled to 1).
    """
    from scipy.linalg import eigh_tridiagonal
    if top not in ("fixed", "free"):
        raise ValueError(f"top must be 'fixed' or 'free', got {top!r}")
    k, j = chain.link_stiffness, chain.inertia
    diag = np.zeros(len(j))
    diag[:-1] += k
    diag[1:] += k
    first = 1 if top == "fixed" else 0
    d, e, m = diag[first:], -k[first:], j[first:]
    # M^-1/2 K M^-1/2: symmetric tridiagonal, eigenvalues omega^2
    s = 1.0 / np.sqrt(m)
    d_s, e_s = d * s * s, e * s[:-1] * s[1:]
    n = len(d_s)
    skip = 0 if top == "fixed" else 1
    hi = n - 1 if count is None else min(n - 1, count - 1 + skip)
    w2, v = eigh_tridiagonal(d_s, e_s, select="i", select_range=(0, hi))
    w2, v = w2[skip:], v[:, skip:]
    freqs = np.sqrt(np.maximum(w2, 0.0)) / (2 * math.pi)
    if not vectors:
        return freqs
    shapes = v * s[:, None]
    if first:
        shapes = np.vstack([np.zeros((1, shapes.shape[1])), shapes])
    shapes /= np.abs(shapes).max(axis=0)
    return freqs, shapes


def two_section_frequencies(upper: Section, lower: Section, count: int = 2) -> np.ndarray:
    """Exact first frequencies [Hz] of two shafts in series, fixed top, free bottom.

    With ``a_i = omega L_i / c_i``: ``Z_lower tan(a_upper) tan(a_lower) = Z_upper``
    (angle and torque continuous at the joint; uniform case: ``a_1 + a_2 = pi/2``).
    """
    from scipy.optimize import brentq

    def g(omega):
        a1, a2 = omega * upper.length / upper.wave_speed, omega * lower.length / lower.wave_speed
        # the form without poles: Z_l sin a1 sin a2 - Z_u cos a1 cos a2
        return lower.impedance * np.sin(a1) * np.sin(a2) - upper.impedance * np.cos(a1) * np.cos(
            a2)

    grid = np.linspace(1e-6, 2 * math.pi * 10.0, 200001)
    vals = g(grid)
    roots = [brentq(lambda w: float(g(w)), grid[i], grid[i + 1], xtol=1e-12)
             for i in np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[:count]]
    return np.array(roots) / (2 * math.pi)
