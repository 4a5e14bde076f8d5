"""The supervisor: activation at a boundary resets from the measurement; inactive laws stay
still."""
import numpy as np
import pytest

from drill_controller.base import ConfigError, Measurement
from drill_controller.registry import make_law
from drill_controller.supervisor import Supervisor


def m(t, speed=2.0, applied=3300.0):
    return Measurement(t, np.zeros(4), np.array([speed, speed, speed, speed - 0.5]), applied)


def test_activation_resets_from_the_measurement_and_the_torque_acting():
    sup = Supervisor({"pi": make_law("stiff_pi"), "c": make_law("constant")})
    cmd, activated = sup.step("c", m(0.0))
    assert activated and cmd.torque == 3300.0
    cmd, activated = sup.step("pi", m(1.0, speed=3.0, applied=2500.0))
    # bumpless: at the target speed the PI starts from the torque acting
    assert activated and cmd.torque == pytest.approx(2500.0)
    cmd, activated = sup.step("pi", m(1.01, speed=3.0, applied=2500.0))
    assert not activated and cmd.torque == pytest.approx(2500.0)


def test_a_law_reactivated_starts_again_from_zero_integrals():
    law = make_law("smc3")
    sup = Supervisor({"smc3": law})
    for k in range(100):
        sup.step("smc3", m(0.01 * k))
    assert law.surface_integrals[0] != 0.0
    sup.deactivate()
    _, activated = sup.step("smc3", m(5.0))
    assert activated and law.surface_integrals == (0.0, 0.0)


def test_none_active_and_unknown_names():
    sup = Supervisor({"c": make_law("constant")})
    assert sup.step(None, m(0.0)) == (None, False)
    with pytest.raises(ConfigError, match="unknown controller 'x'"):
        sup.step("x", m(0.0))
    with pytest.raises(ConfigError):
        Supervisor({})
