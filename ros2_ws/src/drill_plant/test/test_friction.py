import numpy as np
import pytest

from drill_plant.friction import (PHASE_SLIP, PHASE_STICK, PHASE_STICK_TO_SLIP,
                                  bit_friction_torque, friction_coefficient, slip_friction_torque)
from drill_plant.parameters import load_parameters

P = load_parameters("liu")


def test_coefficient_limits():
    assert friction_coefficient(P, 0.0) == pytest.approx(P.static_friction_coefficient)
    assert friction_coefficient(P, 1e6) == pytest.approx(P.coulomb_friction_coefficient)
    w = np.linspace(0, 10, 50)
    assert np.all(np.diff(friction_coefficient(P, w)) < 0), "velocity weakening"


@pytest.mark.parametrize("wob", [10e3, 30e3, 50e3])
@pytest.mark.parametrize("tau_r,phase", [(0.0, PHASE_STICK), (0.5, PHASE_STICK), (
    -0.99, PHASE_STICK), (1.01, PHASE_STICK_TO_SLIP), (-2.0, PHASE_STICK_TO_SLIP)])
def test_eq2_at_rest(wob, tau_r, phase):
    tau_s = P.static_friction_torque(wob)
    t_b, ph = bit_friction_torque(P, 0.0, tau_r * tau_s, wob)
    assert ph == phase
    expected = tau_r * tau_s if phase == PHASE_STICK else np.sign(tau_r) * tau_s
    assert t_b == pytest.approx(expected)


@pytest.mark.parametrize("speed", [-3.0, -1e-9, 1e-9, 0.7, 5.0])
def test_eq2_slip(speed):
    t_b, ph = bit_friction_torque(P, speed, 1e9, 30e3)
    assert ph == PHASE_SLIP
    mu = P.coulomb_friction_coefficient + (
        P.static_friction_coefficient - P.coulomb_friction_coefficient
    ) * np.exp(-P.friction_decay_rate * abs(speed) / P.friction_velocity)
    assert t_b == pytest.approx(np.sign(speed) * mu * P.bit_radius * 30e3)


def test_breakaway_is_continuous():
    # slip torque at omega -> 0 equals tau_s: no jump when the bit breaks loose
    assert slip_friction_torque(P, 0.0, 30e3, 1.0) == pytest.approx(P.static_friction_torque(30e3))
