"""The physics the robustness study states (drill_plant.linear_stability): where steady drilling
is unstable without control."""
import math

import pytest

from drill_plant.linear_stability import critical_speed, friction_slope, open_loop_growth
from drill_plant.parameters import load_parameters

P = load_parameters("liu")


def test_the_friction_slope_is_the_derivative_of_the_slip_law():
    from drill_plant.friction import slip_friction_torque
    w, h = 2.5, 1e-6
    numeric = (slip_friction_torque(P, w + h, 30e3,
                                    1.0) - slip_friction_torque(P, w - h, 30e3, 1.0)) / (2 * h)
    assert friction_slope(P, w, 30e3) == pytest.approx(float(numeric), rel=1e-6)


@pytest.mark.parametrize("wob", [20e3, 30e3, 50e3])
def test_steady_drilling_is_unstable_below_the_critical_speed_only(wob):
    c = critical_speed(P, wob)
    assert 0.5 < c < 10.0
    assert open_loop_growth(P, 0.9 * c, wob) > 0 > open_loop_growth(P, 1.1 * c, wob)


def test_more_weight_on_bit_needs_more_speed():
    speeds = [critical_speed(P, w) for w in (20e3, 30e3, 40e3, 50e3)]
    assert speeds == sorted(speeds) and len(set(speeds)) == 4


def test_without_velocity_weakening_steady_drilling_is_stable():
    flat = P.replace(coulomb_friction_coefficient=P.static_friction_coefficient)
    assert critical_speed(flat, 30e3) == 0.0 and not math.isinf(critical_speed(flat, 30e3))
