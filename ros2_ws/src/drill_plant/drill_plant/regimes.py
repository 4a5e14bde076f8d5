"""Classification of a bit-speed history into the motion regimes of Section 2.2.

Rule (applied to a window after the transient, e.g. the last 100 s):

* ``stuck``: the bit is in the stick phase at every sample;
* ``stick_slip``: the bit is stuck at some samples and slipping at others;
* ``steady``: never stuck and max - min of the bit speed below
  ``steady_tolerance`` [rad/s];
* ``other``: never stuck but oscillating (a torsional limit cycle without
  sticking, or a transient that has not died out).
"""
from __future__ import annotations

import numpy as np

from .friction import PHASE_STICK

REGIMES = ("stuck", "stick_slip", "steady", "other")


def classify_regimes(bit_speed: np.ndarray, phase: np.ndarray,
                     steady_tolerance: float = 1e-3) -> np.ndarray:
    """Regime of every column of a (K, B) window; returns an array of B names.

    Parameters
    ----------
    bit_speed : ndarray (K,) or (K, B) [rad/s]
    phase : ndarray, same shape, friction phases
    steady_tolerance : float [rad/s]
    """
    w = np.asarray(bit_speed, dtype=float)
    ph = np.asarray(phase)
    if w.ndim == 1:
        w, ph = w[:, None], ph[:, None]
    stuck = ph == PHASE_STICK
    all_stuck = stuck.all(axis=0)
    some_stuck = stuck.any(axis=0)
    spread = w.max(axis=0) - w.min(axis=0)
    out = np.where(all_stuck, "stuck",
                   np.where(some_stuck, "stick_slip",
                            np.where(spread < steady_tolerance, "steady", "other")))
    return out.astype(object)


def classify_regime(bit_speed: np.ndarray, phase: np.ndarray,
                    steady_tolerance: float = 1e-3) -> str:
    """Regime of one history (see module docstring)."""
    return str(classify_regimes(bit_speed, phase, steady_tolerance)[0])
