"""The batched closed loop: every run of a batch equals its single run; divergence, resumption."""
import math

import numpy as np
import pytest

from drill_controller.base import torque_source
from drill_controller.constant import ConstantTorque
from drill_controller.registry import make_law
from drill_plant.closed_loop import ClosedLoop, LoopSpec, period_index, run_batch
from drill_plant.run_result import FLAG_DRIVE_SATURATED
from drill_plant.parameters import load_parameters
from drill_plant.simulate import simulate

P = load_parameters("liu")
FIELDS = ("angles", "velocities", "commanded_torque", "applied_torque", "bit_torque",
          "weight_on_bit", "energy")


def _specs():
    """Runs that differ in everything: strings, laws, gains, targets, WOB schedules, limits."""
    return [
        # stick-slip under a constant torque, then SMC-III (sticks, then settles)
        LoopSpec(P, [ConstantTorque(torque=3300.0), make_law("smc3")], [(0.0, 0), (33.0, 1)],
                 [(40.0, 40e3)]),
        # another true string and target
        LoopSpec(P.replace(bit_inertia=600.0, weight_on_bit=60e3),
                 [ConstantTorque(torque=4000.0), make_law("smc2", {"target_speed": 2.0})],
                 [(0.0, 0), (20.0, 1)]),
        # a PI driven backwards: the bit reverses
        LoopSpec(P,
                 [make_law("stiff_pi", {"target_speed": -1.0, "limits": {"min_torque": -50e3}})]),
        # stays stuck: torque below static friction
        LoopSpec(P, [ConstantTorque(torque=1000.0)]),
        # diverges: an absurd constant torque
        LoopSpec(P, [ConstantTorque(torque=1e305)]),
        # the drive saturates
        LoopSpec(P, [make_law("smc1")], drive_limits=(0.0, 4000.0)),
    ]


@pytest.fixture(scope="module")
def batch():
    return run_batch(_specs(), 60.0, 0.01)


@pytest.mark.parametrize("i", range(6))
def test_each_run_of_a_batch_equals_its_single_run(batch, i):
    single = run_batch([_specs()[i]], 60.0, 0.01).run(0)
    run = batch.run(i)
    assert run.status == single.status and len(run.time) == len(single.time)
    for name in FIELDS:
        np.testing.assert_allclose(getattr(run, name), getattr(single, name), rtol=1e-9, atol=1e-9,
                                   err_msg=name)
    assert (run.phase == single.phase).all() and list(run.active) == list(single.active)


def test_the_batch_holds_what_each_run_does(batch):
    stuck_run, reversing, diverged, saturated = batch.run(
        3), batch.run(2), batch.run(4), batch.run(5)
    assert (stuck_run.phase == 0).all() and (stuck_run.bit_speed == 0.0).all()
    assert reversing.bit_speed.min() < -0.5, "the backwards PI should drive the bit backwards"
    smc3 = batch.run(0)
    assert (0 in smc3.phase[:3300]
            and 0 not in smc3.phase[3500:]), "stick-slip before SMC-III, none after"
    assert diverged.status == "diverged" and "diverged" in diverged.message
    assert np.isfinite(diverged.angles).all() and np.isfinite(diverged.applied_torque).all()
    assert len(diverged.time) < 6001 and batch.status[4] == 1
    assert all(batch.run(i).status == "completed" and len(batch.run(i).time) == 6001
               for i in (0, 1, 2, 3, 5))
    assert (saturated.flags & FLAG_DRIVE_SATURATED).any()
    assert saturated.applied_torque.max() <= 4000.0
    assert batch.run(0).active[0] == "constant" and batch.run(0).active[-1] == "smc3"


@pytest.mark.parametrize("every", [1, 7])
def test_the_lean_record_holds_the_full_records_values(batch, every):
    """Speeds, applied torque and phase of every run, the diverged one included, equal to the
    last bit; the rows a diverged run never reached are NaN and phase -1 in both."""
    full = batch if every == 1 else run_batch(_specs(), 60.0, 0.01, record_every=every)
    lean = run_batch(_specs(), 60.0, 0.01, record_every=every, lean=True)
    assert lean.speeds.shape == (6, full.time.size, 2) and lean.phase.dtype == np.int8
    np.testing.assert_array_equal(lean.time, full.time)
    np.testing.assert_array_equal(lean.table_speed, full.table_speed)
    np.testing.assert_array_equal(lean.bit_speed, full.bit_speed)
    np.testing.assert_array_equal(lean.applied_torque, full.applied_torque)
    np.testing.assert_array_equal(lean.phase, full.phase)
    np.testing.assert_array_equal(lean.status, full.status)
    np.testing.assert_array_equal(lean.stop_time, full.stop_time)
    for i in range(6):
        assert lean.rows(i) == slice(0, len(full.run(i).time))
    assert lean.rows(4).stop < full.time.size and (lean.phase[4, lean.rows(4).stop:] == -1).all()


def test_a_workspace_is_written_again_with_the_same_values():
    """The second call on a workspace writes the first call's arrays (no fresh memory) and gives
    what a call without one gives; another batch size gets arrays of its own."""
    ws = {}
    first = run_batch(_specs(), 20.0, 0.01, lean=True, workspace=ws)
    speeds = first.speeds.copy()
    again = run_batch(_specs()[::-1], 20.0, 0.01, lean=True, workspace=ws)
    assert again.speeds is first.speeds  # the same memory, rewritten
    fresh = run_batch(_specs()[::-1], 20.0, 0.01, lean=True)
    for name in ("speeds", "applied_torque", "phase", "status"):
        np.testing.assert_array_equal(getattr(again, name), getattr(fresh, name), err_msg=name)
    assert not np.array_equal(again.speeds, speeds, equal_nan=True)
    other = run_batch(_specs()[:2], 20.0, 0.01, lean=True, workspace=ws)
    assert other.speeds.shape[0] == 2 and other.speeds is not first.speeds


def test_a_lean_record_is_refused_records_of_another_size():
    loop = ClosedLoop(_specs()[:2], 0.01, 0.01)
    rec = loop._records(11)  # full records where lean ones are due
    with pytest.raises(ValueError, match="rec_states must be"):
        loop._cycle(10, 1, rec, 0, lean=True)


def test_resuming_a_loop_equals_one_long_run():
    spec = _specs()[0]
    whole = run_batch([spec], 50.0, 0.01).run(0)
    loop = ClosedLoop([_specs()[0]], 0.01, 0.01)
    parts = [loop.run(1700), loop.run(1300), loop.run(2000)]
    stitched = np.concatenate([parts[0].states[0, :-1], parts[1].states[0, :-1],
                               parts[2].states[0]])
    np.testing.assert_array_equal(stitched[:, :4], whole.angles)
    torque = np.concatenate([p.commanded_torque[0, :-1]
                             for p in parts[:2]] + [parts[2].commanded_torque[0]])
    np.testing.assert_array_equal(torque, whole.commanded_torque)


def test_the_python_source_path_is_the_same_cycle():
    """A law sampled from Python each period equals the law inside the compiled loop."""
    def python_source(t, angles, velocities, law=make_law("smc3")):
        return torque_source(law)(t, angles, velocities)
    ours = simulate(P, python_source, 30.0, 0.01, wob_steps=[(10.0, 40e3)])
    compiled = simulate(P, torque_source(make_law("smc3")), 30.0, 0.01, wob_steps=[(10.0, 40e3)])
    for name in FIELDS:
        np.testing.assert_allclose(getattr(ours, name), getattr(compiled, name), rtol=1e-9,
                                   atol=1e-9, err_msg=name)
    np.testing.assert_allclose(ours.diagnostics["sliding_surface"],
                               compiled.diagnostics["sliding_surface"], atol=1e-9)


def test_a_stuck_bit_never_reports_more_than_static_friction_after_a_wob_step():
    # a stuck bit's torque never exceeds the static friction of the WOB acting (1,200 N m here)
    r = simulate(P, 1500.0, 31.0, wob_steps=[(30.0, 1e4)])
    tau_s = P.static_friction_torque(1e4)
    assert r.weight_on_bit[3000] == 1e4 and abs(r.bit_torque[3000]) <= tau_s + 1e-9
    assert np.all(
        np.abs(r.bit_torque) <= P.static_friction_torque(np.maximum(r.weight_on_bit, 1e4)) + 1e-6)


@pytest.mark.parametrize("t, k", [(0.0, 0), (0.005, 1), (0.01, 1), (0.0100000001, 1), (0.0101, 2),
                                  (33.0, 3300)])
def test_events_act_at_the_first_instant_at_or_after_their_time(t, k):
    assert period_index(t, 0.01) == k


@pytest.mark.parametrize("bad, match", [
    (dict(duration=-1.0), "duration"), (dict(duration=math.nan), "duration"),
    (dict(control_period=0.0), "control_period"), (dict(step=0.02), "step"),
])
def test_bad_arguments_are_named(bad, match):
    args = dict(duration=1.0, control_period=0.01, step=0.01) | bad
    with pytest.raises(ValueError, match=match):
        ClosedLoop([_specs()[3]], args["control_period"],
                   args["step"]).run(int(args["duration"] / 0.01)) \
            if "duration" not in bad else run_batch([_specs()[3]], **args)


def test_runs_of_different_sizes_are_refused():
    with pytest.raises(ValueError, match="same number of bodies"):
        run_batch([LoopSpec(P, [ConstantTorque()]),
                   LoopSpec(load_parameters("liu_n4"), [ConstantTorque()])], 1.0)


@pytest.mark.parametrize("delay", [0.0, 0.03, 0.025, 0.2])
def test_actuator_delay_matches_the_device_runtime(delay):
    """The loop's dead time is PlantRuntime's: the command of cycle k - d acts at cycle k."""
    from drill_plant.runtime import PlantRuntime, Realism, Watchdog
    law_loop, law_dev = make_law("smc3"), make_law("smc3")
    spec = LoopSpec(P, [law_loop], actuator_delay=delay, initial_torque=3300.0,
                    drive_limits=(-60e3, 60e3))
    loop = run_batch([spec], 20.0, 0.01).run(0)
    rt = PlantRuntime(P, 0.01, 0.01,
                      Realism(actuator_delay=delay, max_torque=60e3, min_torque=-60e3), Watchdog(
                          command_timeout=1.0), active_controller="smc3", initial_torque=3300.0)
    from drill_controller.base import Measurement
    for k in range(2001):
        a, v = rt.true_state()
        if k == 0:
            law_dev.reset(Measurement(0.0, a, v, rt.applied_torque))
        cmd = law_dev.update(Measurement(rt.time, a, v))
        assert cmd.torque == pytest.approx(loop.commanded_torque[k], rel=1e-9, abs=1e-6), k
        rt.submit_command(cmd.torque, "smc3", rt.time)
        if k < 2000:
            rt.advance()
            assert rt.applied_torque == pytest.approx(loop.applied_torque[k], rel=1e-9,
                                                      abs=1e-6), k
    d = int(np.ceil(delay / 0.01 - 1e-9))
    if d:
        assert (loop.applied_torque[:d] == 3300.0).all()
        np.testing.assert_array_equal(loop.applied_torque[d:], loop.commanded_torque[:-d])


def test_a_law_sampled_from_python_gives_the_compiled_run():
    """The Python-sampled path (plugin laws) runs the same cycle: a kernel law sampled from Python
    through it matches the compiled loop, activations and WOB steps included."""
    from drill_controller.sampled import needs_sampling, run_sampled_spec
    from drill_plant.closed_loop import LoopSpec, run_batch
    from drill_plant.parameters import load_parameters
    p = load_parameters("liu")
    spec = LoopSpec(p, [make_law("constant", {"torque": 3300.0}),
                        make_law("smc3", {"target_speed": 3.0})],
                    ((0.0, 0), (20.0, 1)), ((30.0, 35000.0),), drive_limits=(0.0, 20e3))
    assert not needs_sampling(spec)
    compiled = run_batch([spec], 60.0, 0.01, 0.01, record_every=2).run(0)
    spec2 = LoopSpec(p, [make_law("constant", {"torque": 3300.0}),
                         make_law("smc3", {"target_speed": 3.0})],
                     ((0.0, 0), (20.0, 1)), ((30.0, 35000.0),), drive_limits=(0.0, 20e3))
    sampled = run_sampled_spec(spec2, 60.0, 0.01, 0.01, record_every=2)
    np.testing.assert_allclose(sampled.bit_speed, compiled.bit_speed, atol=1e-9)
    np.testing.assert_allclose(sampled.applied_torque, compiled.applied_torque, atol=1e-6)
    assert list(sampled.active) == list(compiled.active)
    np.testing.assert_allclose(sampled.diagnostics["sliding_surface"],
                               compiled.diagnostics["sliding_surface"], atol=1e-9)
