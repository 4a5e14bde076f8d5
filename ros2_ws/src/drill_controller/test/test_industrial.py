import numpy as np
import pytest

from drill_controller.base import Measurement
from drill_controller.industrial import LIU_PIPE_IMPEDANCE
from drill_controller.registry import make_law


def test_gain_formulas():
    z = LIU_PIPE_IMPEDANCE
    stiff = make_law("stiff_pi")
    assert (stiff.proportional_gain, stiff.integral_gain) == (50 * z, 5 * 800.0)
    soft = make_law("soft_torque", {"tuning_frequency": 0.15, "inertia_compensation": 100.0})
    assert soft.proportional_gain == pytest.approx(4 * z)
    assert soft.integral_gain == pytest.approx((2 * np.pi * 0.15) ** 2 * 700.0)


@pytest.mark.parametrize("law", ["stiff_pi", "soft_torque", "z_torque"])
def test_bumpless_start_and_clamp(law):
    c = make_law(law)
    m = Measurement(10.0, np.zeros(4), np.array([2.0, 2.0, 2.0, 2.0]), applied_torque=3300.0)
    c.reset(m)
    first = c.update(Measurement(10.0, np.zeros(4), np.array([2.0, 2.0, 2.0, 2.0])))
    assert first.torque == pytest.approx(3300.0, rel=1e-6)
    # far above the set speed: a top drive does not brake (Z-Torque needs its fast loop)
    dt = 0.001 if law == "z_torque" else 0.01
    for k in range(1, 2000):
        cmd = c.update(Measurement(10.0 + dt * k, np.zeros(4), np.full(4, 50.0)))
    assert cmd.torque == 0.0


def test_integral_action_removes_the_speed_error():
    c = make_law("stiff_pi", {"target_speed": 3.0})
    c.reset(Measurement(0.0, np.zeros(4), np.full(4, 2.9)))
    u = [c.update(Measurement(0.01 * k, np.zeros(4), np.full(4, 2.9))).torque
         for k in range(1, 100)]
    assert np.all(np.diff(u) > 0)
