"""Sensing through the graph: plant surface stream, telemetry node, observer node, controllers on
estimates.

What docs/sensing.md ("Through the graph") promises: a lockstep run on mud pulse is its offline
run, bit for bit; its bag holds the truth, the surface readings, the telemetry frames and the
estimates; every frame arrives at least its transit time after its sample and no sooner than the
bit rate allows; bad telemetry is flagged and counted, never a NaN estimate.
"""
import math

import numpy as np
import pytest

from drill_bringup.scenario import load_scenario, loop_spec, scenario_from_dict
from drill_bringup.scenario_runner import run_scenario
from drill_controller.sampled import run_sampled_spec
from drill_studies.sensing_graph import first_answers
from drill_msgs.msg import DrillState, EstimateUncertainty, SurfaceMeasurement, TelemetryFrame
from drill_tools.bag import read_messages
from graph import QOS, Graph, Listener, stamp

pytestmark = pytest.mark.ros

STREAMS = ("/drill/state", "/drill/surface", "/drill/telemetry", "/drill/state_estimate",
           "/drill/state_estimate/uncertainty", "/drill/torque_cmd")


def _check_against_offline(sc, bag):
    msgs = {topic: [m for _t, m, _ in read_messages(bag, [topic])] for topic in STREAMS}
    msgs["/drill/torque_cmd"] = first_answers(msgs["/drill/torque_cmd"])
    n = int(round(sc.duration / sc.control_period)) + 1
    for topic in STREAMS:
        if topic != "/drill/telemetry":
            assert [m.sequence if hasattr(m, "sequence") else m.state_sequence
                    for m in msgs[topic]] == list(range(n))
    states, estimates = msgs["/drill/state"], msgs["/drill/state_estimate"]
    assert all(stamp(e) == stamp(s) for e, s in zip(estimates, states))
    chain = sc.sensing_chain()
    off = run_sampled_spec(loop_spec(sc), sc.duration, sc.control_period, sc.step, sensing=chain)
    log = chain.arrays()
    np.testing.assert_allclose([m.bit_speed for m in states], off.bit_speed, rtol=0, atol=1e-8)
    np.testing.assert_allclose([m.bit_speed for m in estimates], log["bit_speed_estimate"], rtol=0,
                               atol=1e-8)
    np.testing.assert_allclose([m.torque for m in msgs["/drill/torque_cmd"]], off.commanded_torque,
                               rtol=0, atol=1e-6)
    assert all(math.isfinite(m.bit_speed) and m.faults == 0 for m in estimates)
    assert [m.frame_index
            for m in msgs["/drill/telemetry"]] == list(range(len(msgs["/drill/telemetry"])))
    assert sum(log["frames"]) == len(msgs["/drill/telemetry"])
    return msgs


def _check_frames(frames, tel, period):
    """Each frame at least its transit (depth / signal speed) after its sample, as late as the
    link's latency (to the next control instant), and sampled no faster than one frame per frame
    time."""
    transit = tel.depth / tel.signal_speed
    for f in frames:
        delay = stamp(f) - (f.sample_stamp.sec + f.sample_stamp.nanosec * 1e-9)
        assert delay >= transit and tel.latency - 1e-9 <= delay < tel.latency + period + 1e-9
        quantum = tel.fields[0].quantum()
        assert (f.names == ["bit_speed"]
                and abs(f.values[0] / quantum - round(f.values[0] / quantum)) < 1e-6)
    samples = [f.sample_stamp.sec + f.sample_stamp.nanosec * 1e-9 for f in frames]
    assert np.diff(samples).min() >= tel.frame_time - period


def test_mud_pulse_through_the_graph_is_its_offline_run_and_the_bag_holds_all_four_streams(
    tmp_path):
    """fig9_smc3_mud_pulse at 12 bit/s (frames every 8.3 s, 10.8 s late), SMC-III on from 12 s, 20
    s."""
    base = load_scenario("fig9_smc3_mud_pulse").to_dict()
    timeline = [{"time": 0.0, "activate": "constant"}, {"time": 12.0, "activate": "smc3"}]
    sc = scenario_from_dict({**base, "duration": 20.0, "timeline": timeline,
                             "sensing": {"mode": "mud_pulse", "telemetry": {"bit_rate": 12.0}}})
    bag = run_scenario(sc, "lockstep", tmp_path / "mud")
    msgs = _check_against_offline(sc, bag)
    tel = sc.sensing_spec().telemetry
    frames = msgs["/drill/telemetry"]
    # sampled at 0 and 8.3 s, each arriving 10.8 s later; the next after 20 s
    assert len(frames) == 2
    _check_frames(frames, tel, sc.control_period)
    unc = msgs["/drill/state_estimate/uncertainty"]
    assert unc[-1].frames_used == 2 and unc[-1].frames_rejected == 0
    assert {m.controller for m in msgs["/drill/torque_cmd"]} == {"constant", "smc3"}
    assert all(len(u.velocity_std) == len(msgs["/drill/state"][0].velocities) for u in unc)


@pytest.mark.slow  # the shipped scenarios whole: make test-all
@pytest.mark.parametrize("name",
                         ["fig9_smc3_mud_pulse", "fig9_smc3_wired_pipe", "fig11_smc3_mud_pulse"])
def test_a_shipped_sensing_scenario_through_the_graph_is_its_offline_run(tmp_path, name):
    sc = load_scenario(name)
    bag = run_scenario(sc, "lockstep", tmp_path / name)
    msgs = _check_against_offline(sc, bag)
    _check_frames(msgs["/drill/telemetry"], sc.sensing_spec().telemetry, sc.control_period)


def test_bad_telemetry_is_flagged_and_counted_and_the_estimate_stays_finite(tmp_path):
    """The observer alone, fed by this test: readings, a NaN frame, a malformed one, a lost one."""
    lis = Listener({"/drill/state_estimate": (DrillState, QOS),
                    "/drill/state_estimate/uncertainty": (EstimateUncertainty, QOS)})
    try:
        with Graph(tmp_path) as g:
            g.start("observer", "drill_controller", "observer", "--ros-args", "-p",
                    "telemetry.mode:=mud_pulse", "-p", "telemetry_timeout:=0.0")
            surface = lis.publisher(SurfaceMeasurement, "/drill/surface")
            frames = lis.publisher(TelemetryFrame, "/drill/telemetry")
            lis.wait_matched("/drill/state_estimate")
            lis.wait_for(lambda: surface.get_subscription_count() >= 1
                         and frames.get_subscription_count() >= 1, 30, "the observer's readers")

            def reading(k):
                m = SurfaceMeasurement(sequence=k, table_angle=0.03 * k, table_speed=3.0,
                                       drive_torque=3300.0, active_controller="smc3")
                m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 10_000_000, 1_000_000_000)
                return m

            def frame(i, values, names=("bit_speed",), lost=False):
                f = TelemetryFrame(frame_index=i, link=TelemetryFrame.LINK_MUD_PULSE,
                                   names=list(names), values=list(values), lost=lost)
                f.header.stamp.sec = 1
                return f
            # one reading, and its estimate (the observer reads the newest few, as a controller)
            def step(k):
                surface.publish(reading(k))
                lis.wait_for(lambda: len(lis.get("/drill/state_estimate/uncertainty")) > k, 30,
                             f"estimate {k}")
            for k in range(100):
                step(k)
            frames.publish(frame(0, [math.nan]))
            frames.publish(frame(1, [2.0, 3.0]))  # two values for one name
            frames.publish(frame(2, [math.nan], lost=True))
            # readings until the observer reports the three frames rejected (it takes frames as
            # they come)
            k = 100
            while (lis.get("/drill/state_estimate/uncertainty")[-1].frames_rejected < 3
                   and k < 1000):
                step(k)
                k += 1
        est, unc = lis.get("/drill/state_estimate"), lis.get("/drill/state_estimate/uncertainty")
        assert all(math.isfinite(v) for m in est for v in (*m.velocities, *m.angles, m.bit_torque))
        assert unc[-1].frames_rejected == 3 and unc[-1].frames_used == 0
        assert any(u.faults & DrillState.FAULT_TELEMETRY_REJECTED for u in unc[100:])
        assert any(m.faults & DrillState.FAULT_TELEMETRY_REJECTED for m in est[100:])
        assert [m.sequence for m in est] == list(range(k))
    finally:
        lis.close()
