"""Hybrid integrator: convergence, agreement with an event-driven scipy solution, energy,
sticking."""
import numpy as np
import pytest

from drill_plant.friction import PHASE_STICK
from drill_plant.integrator import HybridIntegrator, HybridState
from drill_plant.model import DrillStringModel
from drill_plant.parameters import load_parameters
from drill_plant.reference import EventDrivenReference
from drill_plant.simulate import simulate, simulate_batch

P = load_parameters("liu")
M = DrillStringModel.from_parameters(P)
U_STICK_SLIP = 3300.0


def run(step, duration, torque=U_STICK_SLIP, params=P, events=False, compiled=False):
    m = DrillStringModel.from_parameters(params)
    integ = HybridIntegrator(m, step)
    state = HybridState.from_state(m.initial_state())
    if events:
        state.events = []
    if compiled:
        assert integ.compiled is not None
        integ.advance_single(state, duration, torque, params.weight_on_bit)
    else:
        integ.advance(state, duration, torque, params.weight_on_bit)
    return m, state


# the numpy (batch) path and the compiled single-simulation path
PATHS = pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "compiled"])


def scipy_reference(duration, torque=U_STICK_SLIP, params=P):
    ref = EventDrivenReference(params)
    ref.advance(duration, torque)
    return np.array(ref.onsets), np.array(ref.sticks), ref.y


@PATHS
def test_slip_onsets_and_period_agree_with_event_driven_scipy(compiled):
    onsets_ref, sticks_ref, y_ref = scipy_reference(60.0)
    _, state = run(0.01, 60.0, events=True, compiled=compiled)
    onsets = np.array([t for _, t, k in state.events if k == "slip_onset"])
    sticks = np.array([t for _, t, k in state.events if k == "stick"])
    assert len(onsets) == len(onsets_ref) >= 5
    assert len(sticks) == len(sticks_ref)
    np.testing.assert_allclose(onsets, onsets_ref, rtol=1e-6)
    np.testing.assert_allclose(sticks, sticks_ref, rtol=1e-6)
    period, period_ref = np.diff(onsets)[-1], np.diff(onsets_ref)[-1]
    assert abs(period - period_ref) / period_ref < 1e-6
    np.testing.assert_allclose(state.x[0, :2 * M.n_bodies], y_ref, rtol=1e-6, atol=1e-6)


@PATHS
def test_fourth_order_convergence_through_events(compiled):
    _, ref = run(0.0025, 20.0, compiled=compiled)
    errs = []
    for h in (0.04, 0.02, 0.01):
        _, s = run(h, 20.0, compiled=compiled)
        errs.append(np.max(np.abs(s.x[0, :8] - ref.x[0, :8])))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # observed order of the hybrid scheme (classic RK4 with located switches)
    assert np.all(orders > 3.5), (errs, orders)
    assert errs[-1] < 1e-7


@PATHS
@pytest.mark.parametrize("torque,preset",
                         [(3300.0, "liu"), (3500.0, "liu_n4"), (9000.0, "navarro_lopez_4dof")])
def test_energy_balance(torque, preset, compiled):
    m, s = run(0.01, 80.0, torque, load_parameters(preset), compiled=compiled)
    nb = m.n_bodies
    x = s.x[0]
    w_in, visc, fric = x[2 * nb:]
    stored = m.kinetic_energy(x[nb:2 * nb]) + m.elastic_energy(x[:nb])
    assert abs(w_in - stored - visc - fric) / w_in < 1e-6
    assert fric > 0 and visc > 0


def test_stuck_bit_stays_exactly_at_rest():
    # a torque step overshoots at the bit by up to 2x: 1500 N m never reaches tau_s = 3600 N m
    res = simulate(P, 1500.0, 60.0)
    assert np.all(res.bit_speed == 0.0)
    assert np.all(res.angles[:, -1] == 0.0)
    assert np.all(res.phase == PHASE_STICK)
    # reaction torque reaches the applied torque but never tau_s
    assert np.max(np.abs(res.bit_torque)) <= P.static_friction_torque()


def test_wob_step_down_breaks_a_stuck_bit_loose():
    # settled at tau_r = 1500 N m; 10 kN gives tau_s = 1200 N m
    res = simulate(P, 1500.0, 60.0, wob_steps=[(30.0, 10000.0)])
    before, after = res.time < 30.0, res.time > 31.0
    assert np.all(res.bit_speed[before] == 0.0)
    assert np.max(res.bit_speed[after]) > 0.5
    assert res.weight_on_bit[-1] == 10000.0


def test_batch_equals_single_runs():
    torques = np.array([3000.0, 3300.0, 8000.0])
    b = simulate_batch(P, torques, 30.0, record_period=0.01)
    for j, u in enumerate(torques):
        r = simulate(P, float(u), 30.0)
        np.testing.assert_allclose(b.bit_speed[:, j], r.bit_speed, rtol=0, atol=1e-9)


def test_step_must_be_positive():
    with pytest.raises(ValueError, match="integration step"):
        HybridIntegrator(M, 0.0)


def test_running_out_of_events_in_a_step_is_counted(monkeypatch):
    # a step holding more than MAX_EVENTS_PER_STEP switches is counted, never dropped silently
    import drill_plant.integrator as integrator_module
    model = DrillStringModel.from_parameters(P)
    integ = HybridIntegrator(model, 0.01, compiled=False)
    state = HybridState.from_state(model.initial_state())
    for _ in range(3000):
        integ.advance(state, 0.01, 3300.0, P.weight_on_bit)
    assert integ.event_overflows == 0, "one switch per step at most is handled"
    monkeypatch.setattr(integrator_module, "MAX_EVENTS_PER_STEP", 0)
    state = HybridState.from_state(model.initial_state())
    for _ in range(3000):
        integ.advance(state, 0.01, 3300.0, P.weight_on_bit)
    assert integ.event_overflows > 0


def test_the_compiled_path_reports_no_overflow_in_a_sound_run():
    model = DrillStringModel.from_parameters(P)
    integ = HybridIntegrator(model, 0.01, compiled=True)
    state = HybridState.from_state(model.initial_state())
    for _ in range(6000):
        integ.advance_single(state, 0.01, 3300.0, P.weight_on_bit)
    assert integ.event_overflows == 0
    with pytest.raises(RuntimeError, match="not built"):
        import drill_plant.integrator as integrator_module
        saved, integrator_module._CompiledCore = integrator_module._CompiledCore, None
        try:
            HybridIntegrator(model, 0.01, compiled=True)
        finally:
            integrator_module._CompiledCore = saved


def test_the_default_step_is_stable_and_a_larger_one_is_refused():
    from drill_plant.integrator import DEFAULT_STEP, integration_step
    assert integration_step(M) == DEFAULT_STEP
    assert integration_step(M, None, 0.001) == 0.001
    field = DrillStringModel.from_parameters(load_parameters("well_a"))
    limit = field.max_stable_step()
    assert integration_step(field, None, 0.01) == limit < DEFAULT_STEP
    with pytest.raises(ValueError, match="stability limit"):
        HybridIntegrator(field, 0.01)


def test_the_chain_stencil_equals_the_dense_product():
    """Both ways of forming the link torques give one right-hand side (the stencil above
    DENSE_BODIES)."""
    rng = np.random.default_rng(3)
    for m in (M, DrillStringModel.from_parameters(load_parameters("vertical_3km",
                                                                  element_length=100.0))):
        integ = HybridIntegrator(m, compiled=False)
        x = rng.normal(size=(3, m.state_size))
        args = (np.full(3, 2000.0), np.full(3, 5e4), np.array([False, True, False]),
                np.ones(3, dtype=np.int8))
        integ._dense = True
        dense = integ.rhs(x, *args)
        integ._dense = False
        np.testing.assert_allclose(integ.rhs(x, *args), dense, rtol=1e-12,
                                   atol=1e-9 * np.abs(dense).max())


def test_a_long_string_never_builds_a_dense_matrix():
    """1,500 bodies: the compiled and the numpy path both run on the chain arrays alone."""
    p = load_parameters("vertical_3km", element_length=2.0)
    m = DrillStringModel.from_parameters(p)
    assert m.n_bodies > 1000
    for compiled in (True, False):
        integ = HybridIntegrator(m, compiled=None if compiled else False)
        if compiled and integ.compiled is None:
            continue
        state = HybridState.from_state(m.initial_state(), batch=1 if compiled else 2)
        if compiled:
            integ.advance_single(state, 0.01, 5000.0, p.weight_on_bit)
        else:
            integ.advance(state, 0.01, 5000.0, p.weight_on_bit)
        assert np.all(np.isfinite(state.x))
        assert integ._coupling_matrix is None and integ._linear is None
    assert "stiffness" not in vars(m) and "damping" not in vars(m)


def test_energy_balance_on_the_chain_stencil():
    m = DrillStringModel.from_parameters(load_parameters("vertical_3km", element_length=20.0))
    assert m.n_bodies > 64
    integ = HybridIntegrator(m, compiled=False)
    s = HybridState.from_state(m.initial_state())
    integ.advance(s, 3.0, 8000.0, 5e4)
    nb = m.n_bodies
    x = s.x[0]
    w_in, visc, fric = x[2 * nb:]
    stored = m.kinetic_energy(x[nb:2 * nb]) + m.elastic_energy(x[:nb])
    assert abs(w_in - stored - visc - fric) / w_in < 1e-6
    assert visc > 0
