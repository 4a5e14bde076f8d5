"""Regularised Coulomb friction against the exact stick-slip treatment, measured on the paper's
string.

Side friction along a field string (:mod:`drill_plant.model`) is a regularised law, because
exact event location for hundreds of bodies would stop the fixed-step integrator at every
zero crossing. Its error is measured here on a string where the exact answer exists: the Liu
string with its bit-rock law of Eq. (2) integrated exactly (located stick/slip events) and the
same law as a regularised side friction on the bit (``ros2 run drill_studies strings_doc`` puts
the table in docs/strings.md; test_regularisation.py checks the trend).
"""
from __future__ import annotations

import numpy as np

from .integrator import HybridIntegrator, HybridState
from .model import DrillStringModel
from .parameters import DrillStringParameters, load_parameters


def regularised_twin(eps: float) -> tuple[DrillStringParameters, DrillStringModel,
                                          DrillStringModel]:
    """The Liu string with its bit-rock law of Eq. (2) moved to a regularised side friction on the
    bit.

    Both have the same friction law (kinetic mu_c R W, static excess (mu_s - mu_c) R W decaying
    over v_f / gamma): the original is integrated with exactly located stick/slip events, the twin
    (W = 0 at the bit) with the regularised sign of the side friction.
    """
    p0 = load_parameters("liu")
    m = DrillStringModel.from_parameters(p0)
    rw = p0.bit_radius * p0.weight_on_bit
    side_k, side_e = np.zeros(m.n_bodies), np.zeros(m.n_bodies)
    side_k[-1] = p0.coulomb_friction_coefficient * rw
    side_e[-1] = (p0.static_friction_coefficient - p0.coulomb_friction_coefficient) * rw
    twin = DrillStringModel.from_chain(p0.replace(weight_on_bit=0.0), m.inertia, m.link_stiffness,
                                       m.link_damping, m.ground_damping, side_k, side_e, eps,
                                       p0.friction_velocity / p0.friction_decay_rate)
    return p0, m, twin


def regularisation_error(eps: float, duration: float = 60.0,
                         torque: float = 3300.0) -> tuple[float, float, float]:
    """Regularised vs exact stick-slip at the bit of the Liu string, constant table torque [N m].

    Returns (RMS, max) of the bit-speed difference [rad/s] and the regularised run's largest
    |bit speed| while the exact bit is stuck [rad/s] (the creep a regularisation lets through).
    """
    p0, exact, twin = regularised_twin(eps)
    ie, ir = HybridIntegrator(exact), HybridIntegrator(twin)
    se, sr = HybridState.from_state(
        exact.initial_state()), HybridState.from_state(twin.initial_state())
    b = 2 * exact.n_bodies - 1
    err, creep = [], []
    for _ in range(int(round(duration / 0.01))):
        ie.advance_single(se, 0.01, torque, p0.weight_on_bit)
        ir.advance_single(sr, 0.01, torque, 0.0)
        err.append(abs(se.x[0, b] - sr.x[0, b]))
        if se.stuck[0]:
            creep.append(abs(sr.x[0, b]))
    e = np.array(err)
    return float(np.sqrt(np.mean(e ** 2))), float(e.max()), float(np.max(creep)) if creep else 0.0
