"""Bit-rock friction of paper Eq. (2) in the zeta -> 0 limit.

The Karnopp band |omega_b| < zeta of Eq. (2) is treated as its limit: the bit is
either stuck (omega_b = 0 exactly, T_b = tau_r while |tau_r| <= tau_s) or
slipping (T_b = mu_b(omega_b) R_b W_ob sgn(omega_b)). The integrator locates
the switching instants; this module holds the pointwise laws.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .parameters import DrillStringParameters

PHASE_STICK = 0
PHASE_STICK_TO_SLIP = 1
PHASE_SLIP = 2
PHASE_NAMES = {PHASE_STICK: "stick", PHASE_STICK_TO_SLIP: "stick_to_slip", PHASE_SLIP: "slip"}


def friction_coefficient(p: DrillStringParameters, speed: ArrayLike) -> np.ndarray:
    """mu_b = mu_cb + (mu_sb - mu_cb) exp(-gamma_b |omega_b| / v_f) [-]."""
    s = np.abs(np.asarray(speed, dtype=float))
    return p.coulomb_friction_coefficient + (
        p.static_friction_coefficient - p.coulomb_friction_coefficient
    ) * np.exp(-p.friction_decay_rate * s / p.friction_velocity)


def slip_friction_torque(p: DrillStringParameters, bit_speed: ArrayLike,
                         weight_on_bit: ArrayLike, direction: ArrayLike) -> np.ndarray:
    """Slip-phase torque mu_b R_b W_ob d [N m] for slip direction d = +-1.

    ``direction`` rather than sgn(omega_b) so the law stays smooth while the
    integrator locates a zero crossing of omega_b (it is the analytic
    continuation of the one-sided law).
    """
    d = np.asarray(direction, dtype=float)
    w = np.asarray(bit_speed, dtype=float)
    mu = p.coulomb_friction_coefficient + (
        p.static_friction_coefficient - p.coulomb_friction_coefficient
    ) * np.exp(-p.friction_decay_rate * d * w / p.friction_velocity)
    return d * mu * p.bit_radius * np.asarray(weight_on_bit, dtype=float)


def static_friction_torque(p: DrillStringParameters, weight_on_bit: ArrayLike) -> np.ndarray:
    """tau_s = mu_sb R_b W_ob [N m] (:meth:`DrillStringParameters.static_friction_torque` on
    arrays)."""
    return np.asarray(p.static_friction_torque(np.asarray(weight_on_bit, dtype=float)))


def bit_torque(p: DrillStringParameters, reaction_torque: ArrayLike, bit_speed: ArrayLike,
               weight_on_bit: ArrayLike, stuck: ArrayLike, direction: ArrayLike) -> np.ndarray:
    """T_b of Eq. (2) in a given mode [N m]: the one definition every path reports.

    A stuck bit carries tau_r while |tau_r| <= tau_s; beyond that (after a WOB
    step, or at the instant it breaks loose) the friction at rest is the slip law
    at omega_b = 0, sgn(tau_r) tau_s. A slipping bit: :func:`slip_friction_torque`.
    ``_hybrid_core.c`` computes the same (test_friction.py checks both).
    """
    tau_r = np.asarray(reaction_torque, dtype=float)
    tau_s = static_friction_torque(p, weight_on_bit)
    at_rest = np.clip(tau_r, -tau_s, tau_s)
    return np.where(stuck, at_rest, slip_friction_torque(p, bit_speed, weight_on_bit, direction))


def bit_friction_torque(p: DrillStringParameters, bit_speed: float, reaction_torque: float,
                        weight_on_bit: float) -> tuple[float, int]:
    """Eq. (2) at a point, zeta -> 0: return (T_b [N m], phase).

    Parameters
    ----------
    bit_speed : float
        omega_b [rad/s]; exactly 0 means the bit is at rest.
    reaction_torque : float
        tau_r = c_b(omega_r - omega_b) + k_b(phi_r - phi_b) - c_rb omega_b [N m].
    weight_on_bit : float
        W_ob [N].
    """
    at_rest = bit_speed == 0.0
    d = 1.0 if bit_speed >= 0 else -1.0
    t_b = float(bit_torque(p, reaction_torque, bit_speed, weight_on_bit, at_rest, d))
    if not at_rest:
        return t_b, PHASE_SLIP
    held = abs(reaction_torque) <= float(static_friction_torque(p, weight_on_bit))
    return t_b, PHASE_STICK if held else PHASE_STICK_TO_SLIP
