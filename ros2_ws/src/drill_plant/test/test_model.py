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
    K = np.array([[kp, -kp, 0, 0], [-kp, kp + kr, -kr, 0], [0, -kr, kr + kb, -kb],
                  [0, 0, -kb, kb]])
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


def test_the_chain_of_the_paper_string_is_its_matrices():
    m = DrillStringModel.from_parameters(load_parameters("liu"))
    chain = m.chain
    np.testing.assert_array_equal(chain[0, :-1], m.link_stiffness)
    np.testing.assert_array_equal(chain[2], [410, 0, 0, 80])
    assert not m.has_side_friction and np.all(chain[3:] == 0)
    # the chain rebuilds the same matrices
    again = DrillStringModel.from_chain(m.params, m.inertia, m.link_stiffness, m.link_damping,
                                        m.ground_damping)
    np.testing.assert_array_equal(again.damping, m.damping)
    np.testing.assert_array_equal(again.stiffness, m.stiffness)


@pytest.mark.parametrize("w", [-3.0, -0.01, 0.0, 0.01, 3.0])
def test_side_friction_is_a_regularised_coulomb_law_with_a_static_peak(w):
    p = load_parameters("liu")
    m = DrillStringModel.from_chain(p, [1.0, 1.0, 1.0], [1.0, 1.0], [0.0, 0.0], [0.0, 0.0, 0.0],
                                    side_kinetic=[0.0, 10.0, 0.0], side_excess=[0.0, 5.0, 0.0],
                                    side_regularisation_speed=0.05, side_stribeck_speed=0.1)
    t = m.side_friction(np.array([0.0, w, 0.0]))
    expected = (10.0 + 5.0 * np.exp(-abs(w) / 0.1)) * w / np.sqrt(w * w + 0.05 ** 2)
    assert t[1] == pytest.approx(expected) and t[0] == t[2] == 0.0
    assert abs(t[1]) <= 15.0


@pytest.mark.parametrize("bad, message", [
    (dict(link_stiffness=[1.0]), "needs 2 links"),
    (dict(inertia=[1.0, 0.0, 1.0]), "must be > 0"),
    (dict(side_kinetic=[0.0, -1.0, 0.0]), ">= 0"),
    (dict(side_kinetic=[0.0, 1.0, 0.0], side_regularisation_speed=0.0),
     "side_regularisation_speed"),
])
def test_bad_chains_are_refused(bad, message):
    args = dict(inertia=[1.0, 1.0, 1.0], link_stiffness=[1.0, 1.0], link_damping=[0.0, 0.0],
                ground_damping=[0.0, 0.0, 0.0])
    args.update(bad)
    with pytest.raises(ValueError, match=message):
        DrillStringModel.from_chain(load_parameters("liu"), **args)


def test_max_stable_step_is_the_rk4_limit_of_the_fastest_mode():
    # two equal bodies on one spring, free-free: omega = sqrt(2 k / J); RK4 limit 2.78 / omega
    p = load_parameters("liu")
    m = DrillStringModel.from_chain(p, [1.0, 1.0, 1.0], [100.0, 100.0], [0.0, 0.0],
                                    [0.0, 0.0, 0.0])
    omega_max = np.sqrt(3 * 100.0)  # eigenvalues of the 3-body chain: 0, k/J, 3k/J
    assert m.max_stable_step() <= 2.78 / omega_max
    assert m.max_stable_step() >= 0.5 * 2.78 / omega_max
