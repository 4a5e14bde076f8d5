"""The compiled single-simulation path (_hybrid_core.c) against the numpy reference path."""
import math

import numpy as np
import pytest

from drill_plant.integrator import HybridIntegrator, HybridState
from drill_plant.model import DrillStringModel
from drill_plant.parameters import load_parameters


def _pair(preset, step=0.01, velocities=None):
    p = load_parameters(preset)
    model = DrillStringModel.from_parameters(p)
    integ = HybridIntegrator(model, step)
    x0 = model.initial_state(velocities=velocities)
    states = []
    for _ in range(2):
        st = HybridState.from_state(x0)
        st.events = []
        states.append(st)
    return p, integ, states


def test_extension_is_built():
    integ = HybridIntegrator(DrillStringModel.from_parameters(load_parameters("liu")))
    assert integ.compiled is not None, "drill_plant._hybrid_core was not built (no C compiler?)"


# torque profiles [N m] as a function of time, sampled every control period
PROFILES = {
    "stick_slip": lambda t: 3300.0,
    "sweep": lambda t: 6000.0 + 3000.0 * math.sin(0.2 * t),
    "reversing": lambda t: 2000.0 + 9000.0 * math.sin(0.5 * t),
    "reversing_spinning": lambda t: 2000.0 + 40000.0 * math.sin(0.5 * t),
}


@pytest.mark.parametrize("preset", ["liu", "liu_n4", "navarro_lopez_4dof"])
@pytest.mark.parametrize("profile", sorted(PROFILES))
@pytest.mark.parametrize("period", [0.01, 0.025])
def test_compiled_path_matches_numpy_path(preset, profile, period):
    p, integ, (ref, fast) = _pair(preset)
    torque = PROFILES[profile]
    wob = p.weight_on_bit
    for k in range(int(round(40.0 / period))):
        u = torque(k * period)
        if k == int(round(20.0 / period)):
            wob = 1.5 * p.weight_on_bit  # a WOB step: the bit may stick or break loose at once
        phase_ref = int(integ.advance(ref, period, u, wob)[0])
        phase_fast, t_b = integ.advance_single(fast, period, u, wob)
        assert phase_fast == phase_ref, f"phase differs at k={k}"
        assert bool(fast.stuck[0]) == bool(ref.stuck[0]) and fast.direction[0] == ref.direction[0]
        np.testing.assert_allclose(fast.x, ref.x, rtol=1e-9, atol=1e-9)
        assert t_b == pytest.approx(float(integ.bit_torque(ref, np.array([wob]))[0]), rel=1e-9,
                                    abs=1e-6)
    assert fast.time[0] == pytest.approx(ref.time[0], abs=1e-12)
    assert [e[2] for e in fast.events] == [e[2] for e in ref.events]
    np.testing.assert_allclose([e[1] for e in fast.events], [e[1] for e in ref.events], atol=1e-9)
    if profile.startswith("reversing") or (profile == "stick_slip" and preset.startswith("liu")):
        assert len(ref.events) > 2, "the profile should make the bit switch"


@pytest.mark.parametrize("profile, kinds", [("reversing", {"stick", "slip_onset"}),
                                            ("reversing_spinning", {"reverse", "slip_onset"})])
def test_every_kind_of_switch_is_exercised(profile, kinds):
    p, integ, (_, fast) = _pair("liu")
    for k in range(6000):
        integ.advance_single(fast, 0.01, PROFILES[profile](k * 0.01), p.weight_on_bit)
    assert kinds <= {e[2] for e in fast.events}


def test_stuck_bit_stays_exactly_at_rest():
    p, integ, (_, fast) = _pair("liu")
    for _ in range(500):
        phase, t_b = integ.advance_single(fast, 0.01, 1000.0, p.weight_on_bit)
        assert phase == 0 and fast.x[0, 2 * integ.model.n_bodies - 1] == 0.0
        assert abs(t_b) <= p.static_friction_coefficient * p.bit_radius * p.weight_on_bit


@pytest.mark.parametrize("bad", [
    dict(duration=0.0), dict(duration=math.nan), dict(step=-1.0), dict(events=()),
])
def test_bad_arguments_raise(bad):
    p, integ, (_, st) = _pair("liu")
    args = dict(duration=0.01, step=0.01, torque=1000.0, weight_on_bit=p.weight_on_bit,
                events=None)
    args.update(bad)
    before = st.x.copy()
    with pytest.raises((ValueError, TypeError)):
        integ.compiled.advance(st.x, st.stuck, st.direction, st.time, **args)
    np.testing.assert_array_equal(st.x, before)


def test_wrong_state_size_raises():
    p, integ, (_, st) = _pair("liu")
    with pytest.raises(ValueError, match="x must be"):
        integ.compiled.advance(np.zeros(3), st.stuck, st.direction, st.time, 0.01, 0.01, 0.0, 1.0)
    with pytest.raises(ValueError, match="stuck"):
        integ.compiled.advance(st.x, np.zeros(1), st.direction, st.time, 0.01, 0.01, 0.0, 1.0)


def test_without_the_extension_the_numpy_path_runs(monkeypatch):
    from drill_plant import integrator
    monkeypatch.setattr(integrator, "_CompiledCore", None)
    p, integ, (ref, single) = _pair("liu")
    assert integ.compiled is None
    for k in range(300):
        phase_ref = int(integ.advance(ref, 0.1, 3300.0, p.weight_on_bit)[0])
        phase, t_b = integ.advance_single(single, 0.1, 3300.0, p.weight_on_bit)
        assert phase == phase_ref
    np.testing.assert_array_equal(single.x, ref.x)
    assert [e[2] for e in single.events] == [e[2] for e in ref.events]
