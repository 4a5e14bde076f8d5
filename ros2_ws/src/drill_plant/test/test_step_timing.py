"""drill_plant.step_timing: a lockstep step split into the answer time and the plant's own work,
on a fake clock."""
import math

import numpy as np
import pytest

from drill_plant.step_timing import LogHistogram, StepTiming, parse_described


def test_quantiles_of_the_histogram_are_within_a_bin_of_the_exact_ones():
    rng = np.random.default_rng(4)
    durations = rng.lognormal(math.log(200e-6), 0.8, 20_000)
    h = LogHistogram()
    for d in durations:
        h.add(float(d))
    for q in (0.1, 0.5, 0.9, 0.99):
        assert h.quantile(q) == pytest.approx(np.quantile(durations, q), rel=0.02)
    assert h.count == 20_000 and h.max == durations.max()
    assert h.total == pytest.approx(durations.sum())


def test_an_empty_histogram_has_no_quantile_and_extremes_land_in_its_end_bins():
    h = LogHistogram()
    assert math.isnan(h.quantile(0.5))
    h.add(0.0)
    h.add(1e6)
    assert h.counts[0] == 1 and h.counts[-1] == 1
    assert h.quantile(1.0) == 1e6  # past the range: the largest duration seen


def test_each_answered_step_is_split_at_the_answer():
    t = StepTiming()
    now = 10.0
    for _ in range(100):
        t.state_written(now)
        now += 200e-6  # the controller's answer reaches the plant
        t.answer_seen(now)
        now += 80e-6  # the plant's own work up to the next state
    t.state_written(now)
    s = t.summary()
    assert s["answered_steps"] == 100
    assert s["answer_p50_us"] == pytest.approx(200, rel=0.01)
    assert s["own_p50_us"] == pytest.approx(80, rel=0.01)
    assert s["answer_mean_us"] == pytest.approx(200) and s["own_mean_us"] == pytest.approx(80)
    assert "the answer 200 us after the state" in t.describe()
    # the line reads back as its figures (what the benchmark and the tests take from a log)
    read = parse_described(f"[INFO] duration reached: 100 steps; {t.describe()}")
    assert read == {k.removesuffix("_us"): round(v) for k, v in s.items() if k != "answered_steps"}
    assert parse_described("no such line") == {}


def test_a_step_without_an_answer_counts_in_neither_part():
    t = StepTiming()
    t.state_written(1.0)
    t.state_written(1.5)  # timed out: the fallback stepped, the next state went out
    t.answer_seen(1.5002)
    t.answer_seen(1.6)  # a second look at the same step is not a second answer
    t.state_written(1.5003)
    s = t.summary()
    assert s["answered_steps"] == 1 and t.own.count == 1
    assert s["answer_p50_us"] == pytest.approx(200, rel=0.01)
    assert StepTiming().describe() == "no step answered"
