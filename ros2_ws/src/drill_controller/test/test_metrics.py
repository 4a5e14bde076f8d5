import math

import numpy as np
import pytest

from drill_controller.metrics import compute_metrics, stick_slip_index

T = np.arange(0, 100.0001, 0.01)


@pytest.mark.parametrize("amp,mean", [(0.5, 3.0), (1.0, 2.0), (2.0, 2.0)])
def test_ssi_of_a_sine(amp, mean):
    w = mean + amp * np.sin(2 * np.pi * 0.5 * T)
    assert stick_slip_index(w) == pytest.approx(amp / mean, rel=1e-3)


def test_ssi_of_a_stuck_bit_is_infinite():
    assert stick_slip_index(np.zeros(10)) == math.inf


@pytest.mark.parametrize("t_settle", [10.0, 42.0])
def test_settling_and_chattering(t_settle):
    target = 3.0
    err = np.where(T < t_settle, 1.0, 0.0)
    torque = 3000 + 50 * np.sign(np.sin(2 * np.pi * 5 * T))  # +-50 N m square wave at 5 Hz
    phase = np.where(T < 5, 0, 2)
    m = compute_metrics(T, target + err, target + err, torque, phase, target, switch_on=2.0,
                        sliding_surface=err, control_period=0.01)
    assert m["settling_time"] == pytest.approx(t_settle - 2.0, abs=0.011)
    assert m["torque_peak_to_peak"] == pytest.approx(100.0)
    # a 5 Hz square wave of p-p 100 travels 2*100 per period
    assert m["torque_total_variation_per_s"] == pytest.approx(1000.0, rel=0.02)
    assert m["stuck_fraction_after_switch_on"] == pytest.approx(3 / 98, abs=1e-3)
    assert m["final_abs_s"] == 0.0


def test_unsettled_run_and_stick_events():
    phase = np.where((T % 10) < 3, 0, 2)
    m = compute_metrics(T, np.full_like(T, 2.0), np.full_like(T, 2.0), np.ones_like(T), phase, 3.0,
                        0.0)
    assert m["settling_time"] is None
    assert m["stick_events_after_switch_on"] == 10  # t = 10, 20, ..., 100


def test_final_s_skips_a_missing_last_answer():
    s = np.linspace(1.0, 0.1, len(T))
    s[-1] = np.nan
    m = compute_metrics(T, np.full_like(T, 3.0), np.full_like(T, 3.0), np.ones_like(T),
                        np.full(len(T), 2), 3.0, 0.0, sliding_surface=s)
    assert m["final_abs_s"] == pytest.approx(s[-2])


def test_a_law_without_a_target_speed_never_reads_as_settled():
    # a NaN target makes every comparison false: such a run must never read as settled
    t = np.arange(0, 50, 0.01)
    bit = 2.0 + np.sin(t)  # never settles anywhere
    m = compute_metrics(t, bit, bit, np.full_like(t, 3000.0), np.full(t.shape, 2), math.nan, 10.0)
    assert (m["settling_time"] is None and m["settling_time_table"] is None
            and m["settling_time_bit"] is None)
