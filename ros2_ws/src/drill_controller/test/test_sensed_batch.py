"""The batched observer and the batched runs on estimates agree with the one-run filter and loop
(no ROS)."""
import dataclasses

import numpy as np
import pytest

from drill_controller.constant import ConstantTorque
from drill_controller.observer_batch import BatchObserver
from drill_controller.registry import make_law
from drill_controller.sampled import run_sampled_spec
from drill_controller.sensed_batch import _PLANS, run_sensed_batch
from drill_controller.sensing import Sensing, SensingChain
from drill_plant.closed_loop import LoopSpec, require_core
from drill_plant.parameters import load_parameters
from drill_plant.sensors import SurfaceReading, SurfaceSensors
from drill_plant.telemetry import FrameField, Telemetry, TelemetryLink

LIU = load_parameters("liu")
PERIOD = 0.01
#: a mud-pulse link whose frames come every 2 s, 1.5 s late: several delayed frames in a short run
FAST_MUD = {"bit_rate": 50.0, "depth": 1300.0}


def _chain(mode: str, **telemetry) -> SensingChain:
    return SensingChain(Sensing.of(mode, **telemetry), LIU, PERIOD)


def _specs(n: int) -> list[LoopSpec]:
    """SMC-III from 2 s after a constant torque, on n true strings around the nominal one."""
    return [LoopSpec(LIU.replace(bit_inertia=LIU.bit_inertia * (1 + 0.05 * i),
                                 weight_on_bit=LIU.weight_on_bit * (1 - 0.03 * i)),
                                 [ConstantTorque(torque=3300.0), make_law("smc3")],
                     [(0.0, 0), (2.0, 1)]) for i in range(n)]


def test_the_compiled_step_reads_the_sensors_samples_the_bit_and_steps_the_laws_as_one_runs_do():
    """sensed_step's readings are SurfaceSensors.read's, its frame values FrameField.encode's and
    its torque the law's, value for value (quantisation rounds half to even in both)."""
    sensors = SurfaceSensors(speed_noise=0.01, torque_noise=20.0, speed_quantum=0.001, seed=4)
    f = FrameField("bit_speed", 10, 0.0, 25.0)
    chain = _chain("surface")
    b, nb = 3, 4
    x = np.zeros((b, 2 * nb + 3))
    x[:, 0], x[:, nb], x[:, 2 * nb - 1] = [0.3, -2.0, 1e3], [2.5, 0.0, 7.1], [3.3333, 30.0, -1.0]
    applied = np.array([3300.0, 0.0, -4e3])
    law = ConstantTorque(torque=4321.0)
    kind, p = law.kernel()
    kinds, params = np.full((b, 1), kind, dtype=np.int8), np.tile(p, (b, 1, 1))
    state, out, held = np.full((b, 1, 16), np.nan), np.zeros((b, 5)), np.zeros(b)
    field = np.r_[f.low, f.high, f.quantum(), np.zeros(b)]
    for k in (0, 1):
        observer = BatchObserver(chain.observer, b)
        if k:
            observer.filter(0, np.zeros((b, 3)), observer.open(0))
        arguments = observer.open(k)
        require_core().sensed_step(b, nb, 1, k * PERIOD, x, applied, sensors.noise(k),
                                   sensors.parameters(), field, 1, *arguments, kinds, params,
                                   state, np.zeros(b, dtype=np.int8), np.ones(b, dtype=np.int8),
                                   out, held)
        for i in range(b):
            one = sensors.read(k, x[i, 0], x[i, nb], applied[i])
            assert tuple(observer.readings[k][i]) == (one.table_angle, one.table_speed,
                                                      one.drive_torque)
            assert field[3 + i] == f.encode(float(x[i, 2 * nb - 1]))
        assert list(held) == [4321.0] * b and np.isfinite(arguments[-2]).all()


def test_the_batched_filter_equals_the_one_run_filter_with_delayed_lost_and_reordered_frames():
    """Three runs with their own readings and frame values through one BatchObserver, each against
    its own StringObserver: the same estimates to rounding, frames delayed, lost and out of order
    included."""
    chain = _chain("mud_pulse", bit_error_rate=0.005, seed=2, **FAST_MUD)
    ones = [_chain("mud_pulse", bit_error_rate=0.005, seed=2, **FAST_MUD).observer
            for _ in range(3)]
    batch = BatchObserver(chain.observer, 3)
    links = [TelemetryLink(chain.sensing.link()) for _ in range(3)]
    rng = np.random.default_rng(0)
    held_back: list = []
    lost = 0
    for k in range(3000):
        t = k * PERIOD
        speed = 3.0 + np.array([0.0, 0.5, -0.7]) * np.sin(0.7 * t) + 0.01 * rng.standard_normal(3)
        readings = np.column_stack((3.0 * t + 0.01 * np.arange(3), speed,
                                    5000.0 + 10.0 * rng.standard_normal(3)))
        frames = [links[i].step(t, {"bit_speed": 2.5 + 0.3 * i + np.sin(0.3 * t)})
                  for i in range(3)]
        lost += sum(f.lost for f in frames[0])
        # the second frame of the run is held back one step and delivered with the next, reversed
        if frames[0] and frames[0][0].index == 1:
            held_back, frames = frames, [[] for _ in range(3)]
        elif held_back and frames[0]:
            frames = [frames[i] + held_back[i] for i in range(3)]
            held_back = []
        batched = [(f, np.array([frames[i][j].values["bit_speed"] for i in range(3)]))
                   for j, f in enumerate(frames[0])]
        x = batch.step(k, readings, batched)
        for i in range(3):
            e = ones[i].step(k, SurfaceReading(*readings[i]), frames[i])
            np.testing.assert_allclose(x[i], np.r_[e.angles, e.velocities, e.bit_torque],
                                       rtol=1e-9, atol=1e-9)
    assert ones[0].counters["frames_used"] == batch.counters["frames_used"] >= 3
    assert (batch.counters["frames_out_of_order"] >= 1 and lost >= 1
            and batch.counters["frames_rejected"] == lost)
    assert not batch.alone.any()


@pytest.mark.parametrize("mode, telemetry",
                         [("surface", {}), ("mud_pulse", FAST_MUD), ("wired_pipe", {})])
def test_batched_runs_on_estimates_agree_with_the_one_run_loop(mode, telemetry):
    """Until the first stick-slip event the runs agree to rounding; over the whole run
    (sliding-mode chattering on a noisy estimate amplifies rounding) the bit speed to 2e-2 rad/s
    and the run's verdicts are the same."""
    specs, duration = _specs(3), 12.0
    chains = [_chain(mode, **telemetry) for _ in specs]
    batch = run_sensed_batch(specs, chains, duration, PERIOD)
    for spec, got in zip(specs, batch):
        want = run_sampled_spec(spec, duration, PERIOD, sensing=_chain(mode, **telemetry))
        assert list(got.active) == list(want.active) and got.status == want.status == "completed"
        early = got.time <= 3.0
        np.testing.assert_allclose(got.velocities[early], want.velocities[early], rtol=1e-9,
                                   atol=1e-9)
        np.testing.assert_allclose(got.commanded_torque[early], want.commanded_torque[early],
                                   rtol=1e-9, atol=1e-6)
        assert np.abs(got.velocities - want.velocities).max() < 2e-2
        assert set(got.diagnostics) == set(want.diagnostics)


def test_a_replayed_plan_gives_the_recorded_runs_bit_for_bit_and_a_diverged_filter_runs_alone():
    specs = _specs(2)
    _PLANS.clear()
    first = run_sensed_batch(specs, [_chain("mud_pulse", **FAST_MUD) for _ in specs], 6.0, PERIOD)
    assert len(_PLANS) == 1
    again = run_sensed_batch(specs, [_chain("mud_pulse", **FAST_MUD) for _ in specs], 6.0, PERIOD)
    for a, b in zip(first, again):
        assert np.array_equal(a.velocities, b.velocities) and np.array_equal(
            a.commanded_torque, b.commanded_torque)
    # a filter that counts as diverged at once: the one-run filter restarts it, so the batch runs
    # it alone
    touchy = Sensing("surface",
                     observer=dataclasses.replace(Sensing().observer, divergence_ratio=1e-6))
    chains = [SensingChain(touchy, LIU, PERIOD) for _ in specs]
    alone = run_sensed_batch(specs, chains, 4.0, PERIOD)
    for spec, got in zip(specs, alone):
        want = run_sampled_spec(spec, 4.0, PERIOD, sensing=SensingChain(touchy, LIU, PERIOD))
        assert np.array_equal(got.velocities, want.velocities)


def test_runs_of_different_sensing_or_without_an_observer_are_not_mixed():
    specs = _specs(3)
    chains = [_chain("surface"), None, _chain("wired_pipe")]
    got = run_sensed_batch(specs, chains, 4.0, PERIOD)
    truth = run_sampled_spec(specs[1], 4.0, PERIOD)
    assert np.array_equal(got[1].velocities, truth.velocities)
    alone = run_sensed_batch([specs[2]], [_chain("wired_pipe")], 4.0, PERIOD)[0]
    np.testing.assert_allclose(got[2].velocities, alone.velocities, rtol=0, atol=0)
    with pytest.raises(ValueError, match="2 specs and 1 chains"):
        run_sensed_batch(specs[:2], chains[:1], 1.0, PERIOD)
    assert Telemetry.of("mud_pulse", **FAST_MUD).frame_time == pytest.approx(2.0)
