"""The observer on bad telemetry and a diverged filter; what each law reads; the sensing settings
(no ROS)."""
import math

import numpy as np
import pytest

from drill_controller.base import Measurement
from drill_controller.controller_node import input_refusal
from drill_controller.observer import (FAULT_ESTIMATE_DIVERGED, FAULT_TELEMETRY_REJECTED,
                                       ObserverSettings, StringObserver)
from drill_controller.registry import make_law
from drill_controller.sensing import Sensing, SensingChain, known_model
from drill_plant.parameters import load_parameters
from drill_plant.sensing_parameters import SENSOR_PARAMETERS, TELEMETRY_PARAMETERS, telemetry_from
from drill_plant.sensors import SurfaceReading, SurfaceSensors
from drill_plant.telemetry import Frame, Telemetry, TelemetryLink
from drill_plant.timebase import wire_time

LIU = load_parameters("liu")


def _observer(**settings) -> StringObserver:
    return StringObserver(known_model(LIU), 0.01, SurfaceSensors(), {"bit_speed": 1e-4},
                          ObserverSettings(**settings))


def _steady(obs: StringObserver, k0: int, n: int, frames=lambda k: ()):
    """Readings of a table turning at 3 rad/s under 3,300 N m."""
    out = []
    for k in range(k0, k0 + n):
        out.append(obs.step(k, SurfaceReading(3.0 * k * 0.01, 3.0, 3300.0), list(frames(k))))
    return out


def test_lost_nan_and_malformed_frames_are_flagged_counted_and_never_reach_the_estimate():
    obs = _observer()
    _steady(obs, 0, 100)
    bad = [Frame(0, 0.5, 0.99, {"bit_speed": math.nan}),
           Frame(1, 0.6, 0.99, {"bit_speed": 2.0}, lost=True),
           Frame(2, 0.7, 0.99, {})]
    e = obs.step(100, SurfaceReading(3.0, 3.0, 3300.0), bad)
    assert e.faults & FAULT_TELEMETRY_REJECTED and obs.counters["frames_rejected"] == 3
    assert (obs.counters["frames_used"] == 0 and np.all(np.isfinite(e.velocities))
            and math.isfinite(e.bit_torque))
    ok = obs.step(101, SurfaceReading(3.03, 3.0, 3300.0), [Frame(3, 0.8, 1.0, {"bit_speed": 2.9})])
    assert ok.faults == 0 and obs.counters["frames_used"] == 1


def test_a_frame_out_of_order_is_filtered_from_its_sample_like_one_in_order():
    """Two frames, given in and out of order: the same estimate (the filter re-runs from each
    sample)."""
    frames = [Frame(0, 0.2, 1.0, {"bit_speed": 2.8}), Frame(1, 0.5, 1.0, {"bit_speed": 2.9})]
    a, b = _observer(), _observer()
    _steady(a, 0, 100)
    _steady(b, 0, 100)
    ea = a.step(100, SurfaceReading(3.0, 3.0, 3300.0), frames)
    b.step(100, SurfaceReading(3.0, 3.0, 3300.0), [frames[1]])
    eb = b.step(101, SurfaceReading(3.03, 3.0, 3300.0), [frames[0]])
    ea = a.step(101, SurfaceReading(3.03, 3.0, 3300.0), [])
    assert b.counters["frames_out_of_order"] == 1 and a.counters["frames_out_of_order"] == 0
    np.testing.assert_allclose(eb.velocities, ea.velocities, rtol=0, atol=1e-9)


def test_a_filter_the_readings_contradict_restarts_and_says_so():
    """A table speed reading that jumps by 50 rad/s and stays: far outside the filter's
    innovations."""
    obs = _observer(divergence_window=0.1)
    _steady(obs, 0, 200)
    faults = [obs.step(k, SurfaceReading(0.0, 50.0 + 3.0 * (k % 2), 3300.0)).faults
              for k in range(200, 260)]
    assert any(f & FAULT_ESTIMATE_DIVERGED for f in faults) and obs.counters["restarts"] >= 1
    assert np.all(np.isfinite(obs.x))


def test_each_law_says_what_it_reads_and_the_surface_input_refuses_the_downhole_laws_by_name():
    assert make_law("constant", {}).reads() == ()
    assert make_law("soft_torque", {}).reads() == ("table_speed",)
    assert make_law("z_torque", {}).reads() == ("table_speed", "drive_torque")
    assert make_law("z_torque",
                    {"pipe_torque": "torque_sub"}).reads() == ("table_speed", "table_twist")
    for law in ("smc1", "smc2", "smc3", "baseline"):
        reason = input_refusal(law, make_law(law, {}).reads(), "surface")
        assert reason and f"law {law} reads" in reason and "bit_speed" in reason
        assert input_refusal(law, make_law(law, {}).reads(), "estimate") is None
    assert input_refusal("soft_torque", ("table_speed",), "surface") is None
    assert "must be one of" in input_refusal("smc3", (), "oracle")


def test_sensing_settings_from_a_scenario_and_from_node_parameters():
    s = Sensing.from_dict({"mode": "mud_pulse",
                           "telemetry": {"bit_rate": 12.0, "bit_speed_bits": 12}, "sensors": {
                               "speed_noise": 0.01}, "observer": {"bit_torque_rate": 500.0}})
    assert (s.telemetry.bit_rate == 12.0 and s.telemetry.fields[0].bits == 12
            and s.sensors.speed_noise == 0.01)
    assert s.observer.bit_torque_rate == 500.0
    for bad, says in (({"mode": "psychic"}, "sensing mode"),
                      ({"mode": "surface", "telemetry": {"bit_rate": 3.0}}, "no telemetry"),
                      ({"mode": "mud_pulse", "telemetry": {"baud": 3}}, "unknown setting"),
                      ({"mode": "truth", "sensors": {"speed_noise": -1.0}}, "speed_noise"),
                      ({"mode": "truth", "colour": 1}, "sensing takes")):
        with pytest.raises(ValueError, match=says):
            Sensing.from_dict(bad)
    params = {k: p.default for k, p in {**SENSOR_PARAMETERS, **TELEMETRY_PARAMETERS}.items()}
    assert telemetry_from({**params, "telemetry.mode": "wired_pipe"}) == Telemetry.wired_pipe()
    assert telemetry_from({**params, "telemetry.mode": "mud_pulse",
                           "telemetry.bit_rate": 12.0}) == \
        Telemetry(bit_rate=12.0)


def test_the_schedule_the_observer_waits_on_counts_the_frames_the_link_delivers():
    tel = Telemetry(bit_rate=12.0)
    link, schedule = TelemetryLink(tel), TelemetryLink(tel)
    delivered = 0
    for k in range(6001):
        t = wire_time(k * 0.01)
        delivered += len(link.step(t, {"bit_speed": 2.0}))
        assert schedule.expected(t) == delivered
    assert delivered == 6  # sampled at 0, 8.3, ... 41.7 s, each 10.8 s late
    schedule.reset()
    assert schedule.expected(0.0) == 0


def test_the_chain_gives_the_law_the_table_as_read_and_the_rest_as_estimated():
    chain = SensingChain(Sensing.of("surface"), LIU, 0.01)
    n = LIU.n_pipes + 3
    true = Measurement(0.0, np.zeros(n), np.full(n, 3.0), 3300.0)
    m = chain.measurement(0, true)
    r = SurfaceSensors().read(0, 0.0, 3.0, 3300.0)
    assert (m.velocities[0] == r.table_speed and m.angles[0] == r.table_angle
            and m.applied_torque == r.drive_torque)
    # what from_stamp gives back: seconds plus nanoseconds * 1e-9
    assert wire_time(0.3) == 0 + 300000000 * 1e-9 and wire_time(37.82) == 37 + 820000000 * 1e-9
