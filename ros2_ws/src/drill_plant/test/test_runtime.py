import math

import numpy as np
import pytest

from drill_plant.parameters import load_parameters
from drill_plant.runtime import (FAULT_COMMAND_REJECTED, FAULT_COMMAND_TIMEOUT,
                                 FAULT_TORQUE_SATURATED, FAULT_WOB_REJECTED, PlantRuntime, Realism,
                                 Watchdog)

P = load_parameters("liu")
DT = 0.01


def device(**realism):
    return PlantRuntime(P, DT, DT, Realism(**realism), Watchdog(command_timeout=3 * DT),
                        active_controller="c", initial_torque=0.0)


def cycle(rt, torque, name="c"):
    rt.apply_due_events()
    rt.measurement()
    reason = rt.submit_command(torque, name, rt.time)
    rt.advance()
    return reason


@pytest.mark.parametrize("delay_steps", [0, 1, 3])
def test_actuator_delay_is_whole_periods(delay_steps):
    rt = device(actuator_delay=delay_steps * DT)
    applied = []
    for k in range(8):
        cycle(rt, 1000.0 * (k + 1))
        applied.append(rt.applied_torque)
    # the torque of command k acts delay_steps periods later
    assert applied[delay_steps:] == [1000.0 * (k + 1) for k in range(8 - delay_steps)]


def test_saturation_and_rate_limit():
    rt = device(max_torque=5000.0, torque_rate_limit=100_000.0)
    cycle(rt, 4000.0)
    assert rt.applied_torque == 1000.0  # 100 kN m/s for 10 ms
    assert rt.take_faults() & FAULT_TORQUE_SATURATED
    for _ in range(10):
        cycle(rt, 9000.0)
    assert rt.applied_torque == 5000.0


@pytest.mark.parametrize("fallback,expected",
                         [("hold", 3000.0), ("zero", 0.0), ("constant", 1234.0)])
def test_watchdog_fallback_and_recovery(fallback, expected):
    rt = PlantRuntime(P, DT, DT, watchdog=Watchdog(3 * DT, fallback, 1234.0),
                      active_controller="c")
    cycle(rt, 3000.0)
    for _ in range(5):  # the controller is silent
        rt.apply_due_events()
        rt.advance()
    assert rt.in_fallback and rt.applied_torque == expected
    assert rt.take_faults() & FAULT_COMMAND_TIMEOUT
    cycle(rt, 2500.0)
    assert not rt.in_fallback and rt.applied_torque == 2500.0
    assert not rt.take_faults() & FAULT_COMMAND_TIMEOUT


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0, 1e9])
def test_wob_requests_are_validated(bad):
    rt = device()
    assert rt.request_wob(bad) is not None
    assert rt.take_faults() & FAULT_WOB_REJECTED and rt.counters["wob_rejected"] == 1
    assert rt.weight_on_bit == 30000.0
    assert rt.request_wob(40000.0) is None
    cycle(rt, 0.0)
    rt.apply_due_events()
    assert rt.weight_on_bit == 40000.0


def test_commands_from_others_are_ignored_and_nan_rejected():
    rt = device()
    assert "inactive" in cycle(rt, 100.0, name="other")
    assert rt.commanded_torque == 0.0
    assert "non-finite" in rt.submit_command(math.nan, "c", rt.time)
    assert rt.take_faults() & FAULT_COMMAND_REJECTED
    assert np.all(np.isfinite(rt.state.x))


def test_switch_is_scheduled_at_a_cycle_boundary():
    rt = device()
    cycle(rt, 0.0)
    t = rt.request_switch("new", at_time=0.0531)
    assert t == pytest.approx(0.06)
    while rt.time < 0.06 - 1e-9:
        assert rt.apply_due_events() == [] or rt.active_controller == "c"
        rt.submit_command(0.0, "c", rt.time)
        rt.advance()
    assert ("switch", "new") in rt.apply_due_events()
    assert rt.active_controller == "new" and rt.time == pytest.approx(0.06)


def test_noise_is_seeded_and_quantised():
    a = device(speed_noise=0.1, noise_seed=7, speed_quantum=0.01)
    b = device(speed_noise=0.1, noise_seed=7, speed_quantum=0.01)
    va, vb = a.measurement()[1], b.measurement()[1]
    np.testing.assert_array_equal(va, vb)
    np.testing.assert_allclose(va / 0.01, np.round(va / 0.01), atol=1e-9)
    assert np.any(va != 0)
    np.testing.assert_array_equal(a.true_state()[1], 0.0)


def test_bad_realism_values():
    with pytest.raises(ValueError, match="actuator_delay"):
        Realism(actuator_delay=-1.0)
    with pytest.raises(ValueError, match="fallback must be one of"):
        Watchdog(0.03, "panic")


# -- one answer per state, none to a state not yet published
# ------------------------------------------
from drill_plant.runtime import FAULT_COMMAND_SEQUENCE, FAULT_COMMAND_SPOOFED  # noqa: E402


@pytest.mark.parametrize("exact", [False, True])
def test_a_second_answer_to_a_state_is_refused_and_flagged(exact):
    rt = device()
    assert rt.submit_command(1000.0, "c", 0.0, 0, exact) is None
    reason = rt.submit_command(2000.0, "c", 0.0, 0, exact)
    assert "second answer" in reason and rt.commanded_torque == 1000.0
    assert rt.counters["commands_duplicate"] == 1 and rt.take_faults() & FAULT_COMMAND_SEQUENCE


@pytest.mark.parametrize("ahead", [1, 5])
def test_an_answer_to_a_future_state_is_refused_and_flagged(ahead):
    rt = device()
    reason = rt.submit_command(1000.0, "c", 0.0, ahead)
    assert "not yet published" in reason and rt.counters["commands_future"] == 1
    assert rt.take_faults() & FAULT_COMMAND_SEQUENCE and rt.commanded_torque == 0.0


def test_lockstep_takes_only_the_answer_to_the_current_state():
    rt = device()
    for _ in range(3):
        rt.advance()
    # realtime: a late answer to an unanswered older state still counts (the newest command holds)
    assert rt.submit_command(500.0, "c", 0.01, 1, exact=False) is None
    rt2 = device()
    for _ in range(3):
        rt2.advance()
    reason = rt2.submit_command(500.0, "c", 0.01, 1, exact=True)
    assert "after the step" in reason and rt2.counters["commands_late"] == 1
    # late is a timeout's business, not an attack
    assert not rt2.take_faults() & FAULT_COMMAND_SEQUENCE


def test_spoofed_and_premature_commands_are_counted_and_flagged():
    rt = device()
    assert "published by node 'x'" in rt.reject_spoofed("c", "x")
    assert rt.counters["commands_spoofed"] == 1 and rt.take_faults() & FAULT_COMMAND_SPOOFED
    assert "before that state was published" in rt.reject_premature(0)
    assert rt.counters["commands_future"] == 1 and rt.take_faults() & FAULT_COMMAND_SEQUENCE


def test_saturated_and_fallback_steps_are_counted():
    rt = device(max_torque=5000.0)
    cycle(rt, 1e12)
    assert rt.applied_torque == 5000.0 and rt.counters["saturated_steps"] == 1
    for _ in range(5):
        rt.advance()
    assert rt.counters["fallback_steps"] >= 2 and rt.counters["timeouts"] == 1


def test_a_diverged_step_rolls_back_state_modes_and_time():
    # a rollback restores the state, the friction modes and the time together
    rt = PlantRuntime(P, 0.01, 0.01)
    for _ in range(5):
        rt.advance()
    before = (rt.state.x.copy(), rt.state.time.copy(), rt.k)
    rt.submit_command(1e305, "constant", rt.time)
    with pytest.raises(FloatingPointError, match="diverged"):
        rt.advance()
    assert np.array_equal(rt.state.x,
                          before[0]) and rt.state.time[0] == before[1][0] == pytest.approx(rt.time)
    assert rt.k == before[2] and rt.torque_attempted == 1e305


def test_the_reported_bit_torque_is_the_integrators():
    # the T_b a state reports is the one the integrator used (one friction function)
    rt = PlantRuntime(P, 0.01, 0.01, active_controller="c")
    for k in range(3001):
        rt.apply_due_events()
        if k == 3000:
            break
        rt.submit_command(1500.0, "c", rt.time)
        rt.advance()
        if k == 2999:
            assert rt.request_wob(1e4) is None
    integ = rt.integrator.bit_torque(rt.state, np.array([rt.weight_on_bit]))[0]
    assert rt.weight_on_bit == 1e4 and rt.bit_torque() == integ
    assert abs(rt.bit_torque()) <= P.static_friction_torque(1e4) + 1e-9
