"""The peers' published checks on our strings (docs/strings.md, "Against the peers").

DrillPyze (``tests/test_dynamics.py``, after Aarsnes, di Meglio & Shor 2018): on its Well A off
bottom at 60 rpm, wall friction alone makes a stiff top drive stick-slip (the bit swings by more
than 100 rpm over the last 20 s of 60 s) and Z-Torque keeps the bit within 5 rpm; steady rotation
matches soft-string torque and drag within 2 %.
"""
import numpy as np
import pytest

from drill_plant.strings import load_string, lump
from drill_studies.field_strings import (off_bottom_runs, reference_wall_torque,
                                         steady_rotation_torque)


def test_z_torque_suppresses_the_off_bottom_stick_slip_a_stiff_drive_sustains():
    stiff, sub, estimate, soft = off_bottom_runs([
        ("stiff", "stiff_pi", {}),
        # the test's t_hp = 2 s
        ("sub", "z_torque", {"pipe_torque": "torque_sub", "torque_highpass": 2.0}),
        ("estimate", "z_torque", {"pipe_torque": "drive_estimate", "torque_highpass": 2.0}),
        ("soft", "soft_torque", {})])
    assert stiff.swing > 100.0 and stiff.lowest < 1.0          # sticks: the bit stops every cycle
    assert sub.swing < 5.0 and sub.mean == pytest.approx(60.0, abs=1.0)
    assert estimate.swing < 5.0 and estimate.mean == pytest.approx(60.0, abs=1.0)
    # SoftTorque at f1: the bit never stops
    assert soft.lowest > 20.0


def test_z_torque_works_by_its_impedance_feedback_and_needs_its_fast_loop():
    """With wave gain 0 Z-Torque is its stiff inner PI, and sticks; at a 10 ms period its 1 ms
    filters are not resolved and the swing comes back."""
    no_feedback, = off_bottom_runs([("pi", "z_torque", {"wave_gain": 0.0})])
    slow, = off_bottom_runs([("slow", "z_torque", {"torque_highpass": 2.0})], period=0.01)
    assert no_feedback.swing > 100.0
    assert slow.swing > 5.0 and np.isfinite(slow.mean)


@pytest.mark.parametrize("name, tension_share", [("well_a", 0.01), ("drillpyze_well_a", 0.05)])
def test_wall_torque_matches_an_independent_torque_and_drag(name, tension_share):
    """The lumped chain's wall friction at kinetic mu sums to the soft-string surface torque of an
    independent vector-form calculation within 2 % (DrillPyze's tolerance), and the tension pulled
    round the build is part of it: without it the answer is off by more than ``tension_share``
    (100 kN of WOB on ``well_a`` leaves less tension in its build than the off-bottom string
    has)."""
    spec = load_string(name)
    chain = lump(spec)
    wob = spec.bit_rock.weight_on_bit
    # vertical: no normal force
    assert np.all(chain.side_kinetic[chain.node_depth < 1500.0] == 0.0)
    assert chain.side_kinetic[-1] == 0.0 and chain.side_kinetic[0] == 0.0
    expected = reference_wall_torque(spec, wob)
    weight_only = reference_wall_torque(spec, wob, curvature=False)
    assert chain.side_kinetic.sum() == pytest.approx(expected, rel=0.02)
    assert abs(weight_only - expected) > tension_share * expected
    sf = spec.side_friction
    excess = chain.side_kinetic * (sf.static_coefficient / sf.kinetic_coefficient - 1)
    np.testing.assert_allclose(chain.side_excess, excess, rtol=1e-12)


def test_steady_rotation_torque_is_the_torque_and_drag():
    measured, reference = steady_rotation_torque()
    assert measured == pytest.approx(reference, rel=0.02)
