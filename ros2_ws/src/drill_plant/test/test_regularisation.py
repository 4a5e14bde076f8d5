"""Regularised side friction against the exact stick-slip (drill_plant.regularisation)."""
import numpy as np
import pytest

from drill_plant.regularisation import regularisation_error, regularised_twin


def test_the_twin_carries_the_bit_rock_law_as_side_friction():
    p0, exact, twin = regularised_twin(0.05)
    rw = p0.bit_radius * p0.weight_on_bit
    assert twin.params.weight_on_bit == 0.0 and twin.has_side_friction
    assert twin.side_kinetic[-1] == pytest.approx(p0.coulomb_friction_coefficient * rw)
    assert twin.side_kinetic[-1] + twin.side_excess[-1] == pytest.approx(
        p0.static_friction_coefficient * rw)
    np.testing.assert_array_equal(twin.inertia, exact.inertia)
    # far from rest the regularised law is Eq. (2): (mu_c + dmu exp(-gamma w / v_f)) R W
    w = 3.0
    expected = rw * (p0.coulomb_friction_coefficient + (p0.static_friction_coefficient
                     - p0.coulomb_friction_coefficient) * np.exp(
                         -p0.friction_decay_rate * w / p0.friction_velocity))
    assert twin.side_friction(np.r_[np.zeros(3), w])[-1] == pytest.approx(expected, rel=1e-3)


def test_regularised_side_friction_converges_to_the_exact_stick_slip():
    # the bit-rock law of Eq. (2), exact (located events) and regularised: the error shrinks with
    # eps
    rows = [regularisation_error(eps, 30.0) for eps in (0.2, 0.05, 0.01)]
    rms, creep = [r[0] for r in rows], [r[2] for r in rows]
    assert rms[0] > rms[1] > rms[2] and creep[0] > creep[1] > creep[2], rows
    # measured: RMS ~ eps^0.6 (the stick-slip phase drifts), creep while stuck ~ eps
    assert rms[2] < 0.3 * rms[0] and creep[2] < 0.1 * creep[0]
