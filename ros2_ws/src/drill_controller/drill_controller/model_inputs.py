"""Each law's model inputs derived from the string it drives (any string: the paper's or a field
one).

The rule, one per kind of input (docs/strings.md, "Controllers on any string"):

* **SMC I/II/III and the baseline** cancel the top drive's own equation
  ``J_t w_t' = u - c_rt w_t - k_1 (phi_t - phi_1) - c_1 (w_t - w_1)``: the estimates are
  the top body's inertia ``J_t`` (top drive plus half the first element), the first link's
  stiffness ``k_1`` and damping ``c_1``, and the top's damping to ground ``c_rt``, each
  times ``1 + estimate_error``; the bounds ``M`` are ``bound_fraction`` of each estimate.
  On the paper's string this is its Eq. (1) with Table 1's values (the paper's Table 2 is
  about ``estimate_error = -0.13`` with bounds of 16-33 %).
* **Stiff PI**: ``Kp = 50 Z``, ``Ki = 5 J_t`` with the pipe impedance ``Z = sqrt(k_1 J_1)``
  of the first element (``I_p sqrt(G rho)`` of the top pipe on a field string; the
  ``sqrt(k_p J_1)`` of Table 1 on the paper's).
* **SoftTorque**: ``Z``, ``J_t`` and the tuning frequency = the string's first natural
  frequency with the top clamped (the stick-slip mode a stiff drive sees).
* **Z-Torque**: ``Z``, ``J_t`` and, for its torque-sub form, the first link's stiffness
  ``k_1`` the sub is calibrated to; its gains follow from ``Z`` and ``J_t`` (published tuning).

``estimate_error`` scales every model input (not the gains' numeric factors): an atlas axis.
"""
from __future__ import annotations

import math
from typing import Any

from drill_plant.model import DrillStringModel
from drill_plant.parameters import DrillStringParameters
from drill_plant.torsional_modes import natural_frequencies

from .base import ConfigError

SMC_LAWS = ("smc1", "smc2", "smc3", "baseline")
#: the fraction of each estimate the SMC bounds M allow by default (Table 2: 16-33 %)
BOUND_FRACTION = 0.2


def string_quantities(params: DrillStringParameters) -> dict[str, float]:
    """The string's quantities the rules use (SI): J_t, k_1, c_1, c_rt, Z = sqrt(k_1 J_1), f_1."""
    m = DrillStringModel.from_parameters(params)
    if params.string:
        from drill_plant.string_presets import lumped_of
        chain = lumped_of(params.string, params.element_length)
        # node 0 holds half of it
        first_element = 2 * (chain.inertia[0] - chain.spec.top_drive_inertia)
    else:
        first_element = m.inertia[1]
    return {"table_inertia": float(m.inertia[0]), "pipe_stiffness": float(m.link_stiffness[0]),
            "pipe_damping": float(m.link_damping[0]),
            "table_viscous_damping": float(m.ground_damping[0]),
            "impedance": math.sqrt(m.link_stiffness[0] * first_element),
            "first_frequency": float(natural_frequencies(m, "fixed", 1)[0])}


def model_inputs(law: str, params: DrillStringParameters, estimate_error: float = 0.0,
                 bound_fraction: float = BOUND_FRACTION) -> dict[str, Any]:
    """The parameters of ``law`` that describe the string, by the module's rule.

    Returns a mapping in the layout of ``paper_gains.yaml`` (nested ``estimates``); laws
    without model inputs (``constant``) get an empty one.

    Raises
    ------
    ConfigError
        ``estimate_error <= -1`` or not finite, or a negative ``bound_fraction``.
    """
    if not (math.isfinite(estimate_error) and estimate_error > -1.0):
        raise ConfigError(f"estimate_error must be a finite number > -1, got {estimate_error!r}")
    if not (math.isfinite(bound_fraction) and bound_fraction >= 0):
        raise ConfigError(f"bound_fraction must be a finite number >= 0, got {bound_fraction!r}")
    q = string_quantities(params)
    f = 1.0 + estimate_error
    if law in SMC_LAWS:
        names = ("table_inertia", "pipe_stiffness", "pipe_damping", "table_viscous_damping")
        est = {n: q[n] * f for n in names}
        est.update({f"bound_{n}": bound_fraction * est[n] for n in names})
        return {"estimates": est}
    z, jt = q["impedance"] * f, q["table_inertia"] * f
    if law == "stiff_pi":
        return {"proportional_gain": 50.0 * z, "integral_gain": 5.0 * jt}
    if law == "soft_torque":
        return {"impedance": z, "top_drive_inertia": jt,
                "tuning_frequency": q["first_frequency"] * f}
    if law == "z_torque":
        return {"impedance": z, "top_drive_inertia": jt,
                "torque_sub_stiffness": q["pipe_stiffness"] * f}
    return {}


def with_model_inputs(law: str, params: dict[str, Any], plant: DrillStringParameters,
                      estimate_error: float = 0.0) -> dict[str, Any]:
    """``params`` over the model inputs derived for ``plant`` (explicit values, nested ones too,
    win)."""
    derived = model_inputs(law, plant, estimate_error)
    params = dict(params)
    if "estimates" in derived and isinstance(params.get("estimates"), dict):
        derived["estimates"] = {**derived["estimates"], **params.pop("estimates")}
    return {**derived, **params}
