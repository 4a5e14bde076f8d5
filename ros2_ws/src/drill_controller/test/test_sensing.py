"""Surface sensors, telemetry, the observer and the sensing chain (no ROS)."""
import math

import numpy as np
import pytest

from drill_controller.base import Measurement
from drill_controller.observer import ObserverSettings, StringObserver, discretise
from drill_controller.sensing import Sensing, SensingChain, known_model
from drill_plant.model import DrillStringModel
from drill_plant.parameters import load_parameters
from drill_plant.sensors import SurfaceSensors
from drill_plant.simulate import simulate
from drill_plant.telemetry import FrameField, Telemetry, TelemetryLink

LIU = load_parameters("liu")


def test_surface_readings_are_seeded_quantised_and_biased():
    s = SurfaceSensors(speed_noise=0.01, torque_noise=20.0, torque_quantum=10.0, speed_bias=0.1,
                       seed=3)
    a, b = s.read(7, 1.0, 3.0, 3300.0), s.read(7, 1.0, 3.0, 3300.0)
    assert a == b and a != s.read(8, 1.0, 3.0, 3300.0)
    assert a.drive_torque % 10.0 == 0 and abs(a.table_speed - 3.1) < 0.06
    speeds = np.array([s.read(k, 0.0, 3.0, 0.0).table_speed for k in range(4000)])
    assert abs(speeds.mean() - 3.1) < 0.001 and abs(speeds.std() - 0.01) < 0.001
    assert s.variances()[2] == pytest.approx(20.0 ** 2 + 10.0 ** 2 / 12)
    with pytest.raises(ValueError, match="sensors.speed_noise"):
        SurfaceSensors(speed_noise=-1.0)


def test_mud_pulse_frames_arrive_a_latency_after_their_sample_and_no_faster_than_the_bit_rate():
    tel = Telemetry()  # 3 bit/s, 100-bit frames, 3,000 m at 1,300 m/s, 0.2 s decoding
    assert tel.frame_time == pytest.approx(100 / 3) and tel.latency == pytest.approx(
        100 / 3 + 3000 / 1300 + 0.2)
    link = TelemetryLink(tel)
    frames = [f for k in range(20001) for f in link.step(k * 0.01, {"bit_speed": 1.0 + k * 1e-4})]
    assert [f.index for f in frames] == [0, 1, 2, 3, 4]
    for f in frames:
        # at least its transit after its sample
        assert f.arrival_time - f.sample_time >= tel.latency - 1e-9
        assert f.values["bit_speed"] == pytest.approx(1.0 + f.sample_time * 1e-2, abs=FrameField(
            "bit_speed", 10, 0.0, 25.0).quantum() / 2 + 1e-9)
    assert np.diff([f.sample_time for f in frames]).min() >= tel.frame_time - 0.01


def test_bit_errors_lose_frames_and_a_fast_link_gives_one_frame_per_period():
    lossy = TelemetryLink(Telemetry(bit_rate=12.0, bit_error_rate=0.01, seed=1))
    frames = [f for k in range(100001) for f in lossy.step(k * 0.01, {"bit_speed": 2.0})]
    lost = [f for f in frames if f.lost]
    assert 0 < len(lost) < len(frames) and all(math.isnan(f.values["bit_speed"]) for f in lost)
    assert abs(len(lost) / len(frames) - (1 - 0.99 ** 100)) < 0.15
    wired = TelemetryLink(Telemetry.wired_pipe())
    per_step = [len(wired.step(k * 0.01, {"bit_speed": 2.0})) for k in range(200)]
    assert set(per_step[2:]) == {1}  # 900 frames/s offered, one per 10 ms control period taken
    with pytest.raises(ValueError, match="telemetry.bit_rate"):
        Telemetry(bit_rate=0.0)


def test_the_observer_on_the_model_it_may_know_finds_the_bit_from_the_surface_alone():
    """Fig. 9 (SMC-III on the truth): stick-slip under constant torque to 33 s, then steady
    drilling. The observer has the Table-2 estimates, not the true string. Steady: close; in
    stick-slip the bit's abrupt torque changes reach the table through the chain's low pass: better
    than the mean only (the figures are in docs/sensing.md)."""
    from drill_controller.registry import make_law
    from drill_plant.closed_loop import LoopSpec, run_batch
    laws = [make_law("constant", {"torque": 3300.0}), make_law("smc3", {"target_speed": 3.0})]
    run = run_batch([LoopSpec(LIU, laws, ((0.0, 0), (33.0, 1)))], 200.0, 0.01, 0.01).run(0)
    sensors = SurfaceSensors()
    obs = StringObserver(known_model(LIU), 0.01, sensors)
    err = []
    for k in range(len(run.time)):
        r = sensors.read(k, run.angles[k, 0], run.velocities[k, 0], run.applied_torque[k - 1] if k
                         else 0.0)
        err.append(obs.step(k, r).velocities[-1] - run.velocities[k, -1])
    err, t = np.array(err), run.time
    assert math.sqrt(np.mean(err[t > 150] ** 2)) < 0.15
    stick_slip = (t > 10) & (t < 33)
    assert math.sqrt(np.mean(err[stick_slip] ** 2)) < float(np.std(run.velocities[stick_slip, -1]))


def test_a_late_frame_gives_the_estimate_it_would_have_given_in_time():
    """Re-filtering from the frame's sample equals filtering with it there: delayed and
    out-of-order frames are applied where they belong."""
    from drill_plant.telemetry import Frame
    run = simulate(LIU, 3300.0, 12.0, control_period=0.01)
    sensors = SurfaceSensors()
    readings = [sensors.read(k, run.angles[k, 0], run.velocities[k, 0], run.applied_torque[k - 1]
                             if k else 0.0) for k in range(len(run.time))]
    frames = {300: Frame(0, 3.0, 3.0, {"bit_speed": float(run.velocities[300, -1])}),
              500: Frame(1, 5.0, 5.0, {"bit_speed": float(run.velocities[500, -1])})}

    def estimate(deliver):
        obs = StringObserver(DrillStringModel.from_parameters(LIU), 0.01, sensors,
                             {"bit_speed": 1e-4})
        for k, r in enumerate(readings):
            e = obs.step(k, r, deliver.get(k, []))
        return e
    in_time = estimate({300: [frames[300]], 500: [frames[500]]})
    late_reversed = estimate({900: [frames[500], frames[300]]})
    assert np.allclose(in_time.velocities, late_reversed.velocities, rtol=0, atol=1e-9)
    assert abs(in_time.bit_torque - late_reversed.bit_torque) < 1e-6
    without = estimate({})
    assert not np.allclose(in_time.velocities, without.velocities, atol=1e-6)


def test_the_discretisation_is_exact_for_a_constant_input():
    model = DrillStringModel.from_parameters(LIU)
    ad1, bd1, _ = discretise(model, 0.01, ObserverSettings())
    ad2, bd2, _ = discretise(model, 0.005, ObserverSettings())
    assert np.allclose(ad1, ad2 @ ad2, atol=1e-12) and np.allclose(bd1, ad2 @ bd2 + bd2,
                                                                   atol=1e-12)


def test_the_chain_gives_the_truth_untouched_or_the_table_as_read():
    m = Measurement(1.0, np.arange(4.0), np.arange(4.0) + 1, 3300.0)
    truth = SensingChain(Sensing("truth"), LIU, 0.01)
    assert truth.measurement(100, m) is m
    chain = SensingChain(Sensing.of("surface"), LIU, 0.01)
    out = chain.measurement(100, m)
    r = SurfaceSensors().read(100, 0.0, 1.0, 3300.0)
    assert (out.angles[0], out.velocities[0], out.applied_torque) == (r.table_angle, r.table_speed,
                                                                      r.drive_torque)
    # the estimate, not the truth
    assert known_model(LIU).inertia[0] == 800.0 and LIU.table_inertia == 910.0
    with pytest.raises(ValueError, match="sensing mode"):
        Sensing("psychic")
