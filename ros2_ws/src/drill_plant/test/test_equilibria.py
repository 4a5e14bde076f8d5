import numpy as np
import pytest

from drill_plant.equilibria import (constant_speed_equilibria, desired_equilibrium,
                                    stuck_equilibrium)
from drill_plant.friction import friction_coefficient
from drill_plant.model import DrillStringModel
from drill_plant.parameters import load_parameters
from drill_plant.simulate import simulate

P = load_parameters("liu")
M = DrillStringModel.from_parameters(P)


@pytest.mark.parametrize("u", [0.0, 1000.0, 3500.0])
def test_stuck_equilibrium_matches_section_2_2(u):
    eq = stuck_equilibrium(M, u)
    x = eq.paper_state()
    np.testing.assert_allclose(x, [0, u / 700, 0, u / 1080, 0, u / 910, 0])


@pytest.mark.parametrize("speed", [1.0, 3.0, 4.0])
def test_desired_equilibrium_is_proposition_1(speed):
    eq = desired_equilibrium(M, speed)
    t_b = friction_coefficient(P, speed) * P.bit_radius * P.weight_on_bit
    h = P.bit_viscous_damping * speed + t_b
    assert eq.link_torque == pytest.approx(h)
    np.testing.assert_allclose(eq.paper_state(),
                               [speed, h / 700, speed, h / 1080, speed, h / 910, speed])
    assert eq.torque == pytest.approx(P.table_viscous_damping * speed + h)


@pytest.mark.parametrize("u", [6000.0, 9000.0, 12000.0])
def test_constant_speed_equilibrium_solves_the_balance_and_is_reached(u):
    roots = constant_speed_equilibria(M, u)
    assert roots
    c = P.table_viscous_damping + P.bit_viscous_damping
    for eq in roots:
        t_b = friction_coefficient(P, eq.speed) * P.bit_radius * P.weight_on_bit
        assert c * eq.speed + t_b == pytest.approx(u, rel=1e-9)
    # the paper's h = (c_rt T_b + c_rb u) / (c_rt + c_rb)
    top = roots[-1]
    t_b = friction_coefficient(P, top.speed) * P.bit_radius * P.weight_on_bit
    assert top.link_torque == pytest.approx(
        (P.table_viscous_damping * t_b + P.bit_viscous_damping * u) / c)
    res = simulate(P, u, 300.0)
    assert res.bit_speed[-1] == pytest.approx(top.speed, rel=1e-4)
    twists = -np.diff(res.angles[-1])
    np.testing.assert_allclose(twists, top.link_twists, rtol=1e-3)


def test_angles_put_the_bit_at_the_reference():
    eq = desired_equilibrium(M, 3.0)
    a = eq.angles(bit_angle=2.0)
    assert a[-1] == 2.0
    np.testing.assert_allclose(-np.diff(a), eq.link_twists)
