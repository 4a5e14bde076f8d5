import numpy as np

from drill_plant.parameters import load_parameters
from drill_plant.reference import EventDrivenReference, closed_loop_reference
from drill_plant.simulate import simulate

P = load_parameters("liu")


def test_reference_keeps_a_stuck_bit_at_rest():
    ref = EventDrivenReference(P)
    ref.advance(20.0, 1500.0)
    assert ref.y[3] == 0.0 and ref.y[7] == 0.0 and not ref.onsets


def speed_loop(t, angles, velocities):
    return 3300.0 + 2000.0 * (3.0 - velocities[0])


def test_closed_loop_reference_agrees_with_the_engine():
    ref = closed_loop_reference(P, speed_loop, 10.0, 0.01)
    ours = simulate(P, speed_loop, 10.0, 0.01)
    np.testing.assert_allclose(ours.velocities[-1], ref.y[4:], atol=1e-7)
