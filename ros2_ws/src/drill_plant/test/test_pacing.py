"""RealtimePacer on a fake clock: one step per wall period, overruns counted, never a burst."""
import numpy as np
import pytest

from drill_plant.pacing import RealtimePacer

T = 0.01


def run(ticks, period=T):
    """Feed tick times to a pacer started at 0; return (step times, ticks taken, pacer)."""
    p = RealtimePacer(period)
    p.start(0.0)
    taken = [(now, p.tick(now)) for now in ticks]
    return [now for now, t in taken if t.step], [t for _, t in taken if t.step], p


def test_on_time_ticks_step_once_each_and_report_nothing():
    steps, ticks, p = run([m * T + 1e-4 for m in range(1, 101)])
    assert len(steps) == 100 and not any(t.overrun for t in ticks)
    assert p.counters() == {"overruns": 0, "overrun_periods": 0, "overrun_max_lag": 0.0}


def test_a_double_tick_in_one_slot_takes_one_step():
    steps, _, _ = run([T, T + 1e-4, 2 * T, 2 * T + 2e-3])
    assert steps == [T, 2 * T]


def test_a_freeze_is_one_overrun_not_a_burst():
    # a 0.3 s freeze after slot 10: the ticks the timer delivers afterwards (rcl skips missed ones)
    before = [m * T for m in range(1, 11)]
    after = [0.4 + 1e-4] + [0.4 + m * T for m in range(1, 20)]
    steps, ticks, p = run(before + [0.4 + 1e-4, 0.4 + 1e-4, 0.4 + 2e-4] + after[1:])
    assert min(np.diff(steps)) >= T / 4, "two states less than a quarter period apart"
    assert p.overruns == 1 and p.missed_periods == 29
    assert p.max_lag == pytest.approx(0.4 + 1e-4 - 11 * T)
    assert len(steps) == 10 + 20
    late = [t for t in ticks if t.overrun]
    assert len(late) == 1 and late[0].missed == 29


def test_a_tick_late_by_three_quarters_of_a_period_is_an_overrun_and_the_next_slot_waits():
    steps, ticks, p = run([T, 2 * T + 0.8 * T, 3 * T, 4 * T])
    # the late tick counts for slot 3; slot 3's own tick is not a second step
    assert steps == pytest.approx([T, 2.8 * T, 4 * T])
    assert [t.overrun for t in ticks] == [False, True, False]
    assert ticks[1].missed == 1 and ticks[1].lag == pytest.approx(0.8 * T)
    assert p.overruns == 1


def test_a_tick_late_by_less_is_on_time_and_the_next_keeps_a_quarter_period():
    steps, ticks, p = run([T, 2 * T + 0.7 * T, 3 * T, 4 * T])
    assert steps == pytest.approx([T, 2.7 * T, 3 * T, 4 * T]) and p.overruns == 0
    assert ticks[1].lag == pytest.approx(0.7 * T)


def test_a_late_write_pushes_the_next_step():
    p = RealtimePacer(T)
    p.start(0.0)
    assert p.tick(T + 0.5 * T).step
    p.wrote(T + 0.9 * T)  # the step took 0.4 periods to write its state
    assert not p.tick(2 * T).step, "a state written 0.1 period after the last"
    assert p.tick(2 * T + 0.2 * T).step


@pytest.mark.parametrize("seed", range(5))
def test_random_late_ticks_never_burst(seed):
    rng = np.random.default_rng(seed)
    # a busy machine: every tick late by 0..0.9 periods, some by several periods, some ticks twice
    ticks = []
    for m in range(1, 2000):
        late = rng.exponential(0.2 * T) if rng.random() > 0.02 else rng.uniform(1, 30) * T
        ticks.append(m * T + late)
        if rng.random() < 0.1:
            ticks.append(ticks[-1] + rng.uniform(0, T))
    ticks.sort()
    steps, taken, p = run(ticks)
    assert min(np.diff(steps)) >= T / 4
    assert p.overruns == sum(t.overrun for t in taken) > 0
    # simulated time behind the wall: exactly the missed periods
    last_slot = int(np.floor(steps[-1] / T + 0.25))
    assert len(steps) + p.missed_periods == last_slot


def test_not_started_takes_no_step_and_bad_periods_are_refused():
    p = RealtimePacer(T)
    assert not p.tick(1.0).step
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            RealtimePacer(bad)
