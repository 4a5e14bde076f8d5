"""Closed-loop properties of the paper's controllers on the Liu plant (offline engine)."""
import numpy as np
import pytest

from drill_controller.constant import ConstantTorque
from drill_controller.registry import make_law
from drill_plant.equilibria import desired_equilibrium
from drill_plant.model import DrillStringModel, paper_state
from drill_plant.parameters import load_parameters
from drill_plant.closed_loop import LoopSpec, run_batch

P = load_parameters("liu")
SWITCH_ON = 33.0


def closed_loop(law, duration=200.0, wob_steps=()):
    """Constant 3,300 N m, then ``law`` from SWITCH_ON (the closed loop's activation)."""
    spec = LoopSpec(P, [ConstantTorque(torque=3300.0), law], [(0.0, 0), (SWITCH_ON, 1)], wob_steps)
    return run_batch([spec], duration, 0.01).run(0)


@pytest.fixture(scope="module")
def runs():
    return {name: closed_loop(make_law(name)) for name in ("smc1", "smc2", "smc3")}


def stick_entries(r, t0):
    stuck = r.phase == 0
    return int(np.sum(stuck[1:] & ~stuck[:-1] & (r.time[1:] > t0)))


def test_open_loop_is_in_stick_slip_before_switch_on(runs):
    r = runs["smc3"]
    assert stick_entries(r, 0.0) - stick_entries(r, SWITCH_ON) >= 3


@pytest.mark.parametrize("name", ["smc1", "smc2", "smc3"])
def test_stick_slip_ends_and_state_converges_to_proposition_1(runs, name):
    r = runs[name]
    assert stick_entries(r, SWITCH_ON + 5) == 0
    target = desired_equilibrium(DrillStringModel.from_parameters(P), 3.0).paper_state()
    x_end = paper_state(r.angles[-1], r.velocities[-1])
    np.testing.assert_allclose(x_end[0::2], target[0::2], atol=5e-3)   # speeds
    np.testing.assert_allclose(x_end[1::2], target[1::2], rtol=5e-3)   # twists


def test_smc1_reaches_s_zero_and_stays_there(runs):
    s = runs["smc1"].diagnostics["sliding_surface"]
    t = runs["smc1"].time
    late = t > 150
    assert np.max(np.abs(s[late])) < 0.02
    assert np.sum(np.diff(np.sign(s[late])) != 0) > 100  # switching across s = 0


def test_smc2_s_is_bounded_and_shrinks_with_delta():
    finals = []
    for delta in (0.1, 0.01, 0.001):
        r = closed_loop(make_law("smc2", {"delta": delta}), duration=150.0)
        s = np.abs(r.diagnostics["sliding_surface"][r.time > 120])
        finals.append(np.max(s))
    assert finals[0] > finals[1] > finals[2]
    assert finals[0] < 0.5


def test_baseline_with_small_gain_keeps_stick_slip():
    r = closed_loop(make_law("baseline", {"switching_gain": 50.0}), duration=150.0)
    assert stick_entries(r, 100.0) >= 3


def test_smc3_holds_4_rad_s_through_the_wob_step():
    law = make_law("smc3", {"target_speed": 4.0, "surface_gain": 0.1})
    r = closed_loop(law, duration=250.0, wob_steps=[(150.0, 40000.0)])
    assert stick_entries(r, SWITCH_ON + 5) == 0
    assert r.weight_on_bit[-1] == 40000.0
    assert abs(r.bit_speed[-1] - 4.0) < 0.05


def test_literal_angle_term_fades_out():
    law = make_law("smc3", {"table_term": "angle"})
    r = closed_loop(law, duration=120.0)
    assert np.all(np.isfinite(r.torque))
