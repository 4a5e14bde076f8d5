import numpy as np
import pytest

from drill_plant.model import DrillStringModel, paper_state
from drill_plant.parameters import load_parameters


def test_n1_matrices_are_eq_28():
    p = load_parameters("liu")
    m = DrillStringModel.from_parameters(p)
    cp, cr, cb, crt, crb = 150, 190, 180, 410, 80
    kp, kr, kb = 700, 1080, 910
    C = np.array([[cp + crt, -cp, 0, 0], [-cp, cp + cr, -cr, 0],
                  [0, -cr, cr + cb, -cb], [0, 0, -cb, cb + crb]])
    K = np.array([[kp, -kp, 0, 0], [-kp, kp + kr, -kr, 0], [0, -kr, kr + kb, -kb], [0, 0, -kb, kb]])
    np.testing.assert_array_equal(m.damping, C)
    np.testing.assert_array_equal(m.stiffness, K)
    np.testing.assert_array_equal(m.inertia, [910, 2800, 750, 450])


@pytest.mark.parametrize("n", [1, 2, 4, 7])
@pytest.mark.parametrize("reading", ["per_pipe", "split"])
def test_chain_structure(n, reading):
    p = load_parameters("liu", n_pipes=n, pipe_values=reading)
    m = DrillStringModel.from_parameters(p)
    assert m.stiffness.shape == (n + 3, n + 3)
    np.testing.assert_allclose(m.stiffness.sum(axis=1), 0, atol=1e-9)
    ground = np.zeros(n + 3)
    ground[0], ground[-1] = p.table_viscous_damping, p.bit_viscous_damping
    np.testing.assert_allclose(m.damping.sum(axis=1), ground, atol=1e-9)
    assert np.allclose(m.stiffness, m.stiffness.T) and np.allclose(m.damping, m.damping.T)
    pipes = m.inertia[1:-2]
    if reading == "split":
        # the same pipe cut in n: total inertia and series stiffness are Table 1's
        assert pipes.sum() == pytest.approx(p.pipe_inertia)
        assert 1 / np.sum(1 / m.link_stiffness[:n]) == pytest.approx(p.pipe_stiffness)
    else:
        np.testing.assert_array_equal(pipes, p.pipe_inertia)


def test_paper_state_layout():
    x = paper_state(np.array([4.0, 3.0, 1.5, 1.0]), np.array([10.0, 11.0, 12.0, 13.0]))
    np.testing.assert_array_equal(x, [10, 1.0, 11, 1.5, 12, 0.5, 13])


def test_energy_functions():
    m = DrillStringModel.from_parameters(load_parameters("liu"))
    assert m.kinetic_energy(np.array([1.0, 0, 0, 0])) == pytest.approx(455.0)
    assert m.elastic_energy(np.array([1.0, 0, 0, 0])) == pytest.approx(350.0)
