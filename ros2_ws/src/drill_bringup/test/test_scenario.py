import numpy as np
import pytest

from drill_bringup.scenario import (ScenarioError, available_scenarios, load_scenario, run_device,
                                    run_offline, scenario_from_dict)
from drill_plant.runtime import Realism

SHORT = {"name": "s", "duration": 10.0, "control_period": 0.01,
         "controllers": {"constant": {"law": "constant", "params": {"torque": 3300.0}},
                         "smc3": {"law": "smc3"}},
         "timeline": [{"time": 0.0, "activate": "constant"}, {"time": 4.0, "activate": "smc3"},
                      {"time": 6.0, "weight_on_bit": 35000.0}]}


@pytest.mark.parametrize("name", available_scenarios())
def test_shipped_scenarios_load(name):
    sc = load_scenario(name)
    assert sc.activations and sc.duration > 0
    assert scenario_from_dict(sc.to_dict()).to_dict() == sc.to_dict()


def test_device_run_without_realism_equals_the_offline_run():
    sc = scenario_from_dict(SHORT)
    dev, m = run_device(sc)
    off = run_offline(sc)
    np.testing.assert_allclose(dev.bit_speed, off.result.bit_speed, atol=1e-9)
    np.testing.assert_allclose(dev.commanded_torque, off.result.commanded_torque, atol=1e-6)
    np.testing.assert_allclose(dev.applied_torque, off.result.applied_torque, atol=1e-6)
    np.testing.assert_allclose(dev.bit_torque, off.result.bit_torque, atol=1e-6)
    assert list(dev.active) == list(off.result.active) and m == off.metrics()
    assert off.result.weight_on_bit[-1] == 35000.0


def test_device_delay_shifts_the_applied_torque():
    sc = scenario_from_dict(SHORT)
    run0, _ = run_device(sc)
    run, _ = run_device(sc, Realism(actuator_delay=0.03))
    # after the switch the delayed torque lags the command by 3 periods
    k = 700
    assert run.applied_torque[k] == pytest.approx(run.commanded_torque[k - 3])
    assert run0.applied_torque[k] == pytest.approx(run0.commanded_torque[k])


def test_unknown_scenario():
    with pytest.raises(ScenarioError, match="unknown scenario 'nope'"):
        load_scenario("nope")


def test_a_diverging_device_run_ends_cleanly_with_its_reason():
    # after a divergence a device run ends with its reason, and every row it returns is written
    # (no uninitialised memory such as an applied torque of 4.6e-310)
    data = dict(SHORT, controllers={"boom": {"law": "constant", "params": {"torque": 1e305}}},
                timeline=[{"time": 0.0, "activate": "boom"}])
    run, m = run_device(scenario_from_dict(data))
    assert run.status == "diverged" and "diverged" in run.message and m["status"] == "diverged"
    assert len(run.time) < 1001 and np.isfinite(run.velocities).all()
    assert (run.applied_torque == 1e305).all() and (run.commanded_torque == 1e305).all()
    off = run_offline(scenario_from_dict(data)).result
    assert off.status == "diverged" and np.isfinite(off.velocities).all()


def test_offline_and_device_metrics_use_the_applied_torque():
    # metrics use the applied torque, offline and on the device alike
    data = dict(SHORT, controllers={"c": {"law": "constant", "params": {"torque": 5000.0}}},
                timeline=[{"time": 0.0, "activate": "c"}])
    sc = scenario_from_dict(data)
    dev, m_dev = run_device(sc, Realism(max_torque=3500.0))
    assert m_dev["torque_mean_last_window"] == pytest.approx(3500.0)
    assert dev.applied_torque.max() == 3500.0 and (dev.commanded_torque == 5000.0).all()


NODE_SCENARIO = {"name": "n", "duration": 1.0, "controllers": {"c": {
    "law": "constant", "params": {"torque": 1.0}}}, "timeline": [{"time": 0.0, "activate": "c"}]}


def test_plant_node_parameters_reach_the_plant_and_round_trip():
    from drill_bringup.scenario_runner import plant_args
    sc = scenario_from_dict({**NODE_SCENARIO,
                             "plant": {"preset": "liu", "node": {"lockstep_timeout": 10.0}}})
    assert sc.plant_node == {"lockstep_timeout": 10.0}
    assert scenario_from_dict(sc.to_dict()).plant_node == {"lockstep_timeout": 10.0}
    args = plant_args(sc, "lockstep")
    assert args[args.index("lockstep_timeout:=10.0") - 1] == "-p"


@pytest.mark.parametrize("node", [["lockstep_timeout"], {1: 2.0}])
def test_plant_node_must_map_names_to_values(node):
    with pytest.raises(ScenarioError, match="plant.node"):
        scenario_from_dict({**NODE_SCENARIO, "plant": {"node": node}})


def test_an_unknown_plant_node_parameter_is_refused_by_name():
    from drill_bringup.scenario_runner import plant_args
    sc = scenario_from_dict({**NODE_SCENARIO, "plant": {"node": {"lockstep_timout": 10.0}}})
    with pytest.raises(ScenarioError, match="lockstep_timout"):
        plant_args(sc, "lockstep")


@pytest.mark.parametrize("change, match", [
    ({"timeline": SHORT["timeline"] + [{"time": 50.0, "activate": "smc3"}]},
     r"timeline event at t = 50 s \(activate smc3\) is not before the end of the run \(duration "
     r"10 s\)"),
    ({"timeline": SHORT["timeline"] + [{"time": 10.0, "weight_on_bit": 40000.0}]},
     r"is not before the end"),
    ({"timeline": SHORT["timeline"] + [{"time": 4.0, "activate": "constant"}]},
     r"two activate events at one control instant \(t = 4 s and 4 s"),
    ({"timeline": SHORT["timeline"] + [{"time": 5.996, "weight_on_bit": 36000.0}]},
     r"two weight_on_bit events at one control instant"),
    ({"control_period": 1e-9}, r"control_period 1e-09 s is below 0.0001 s"),
    ({"duration": 1e9, "control_period": 0.001}, r"steps; at most 1e\+08"),
    ({"timeline": SHORT["timeline"] + [{"time": 1e300, "weight_on_bit": 1.0}]},
     r"later than 1e\+09 s"),
    ({"timeline": SHORT["timeline"] + [{"time": 5.0, "weight_on_bit": 1e300}]},
     r"above the limit 500000 N"),
])
def test_a_timeline_that_could_not_run_as_written_is_refused(change, match):
    with pytest.raises(ScenarioError, match=match):
        scenario_from_dict({**SHORT, **change})


@pytest.mark.parametrize("params", [[3300.0], "torque: 3300", 3300.0])
def test_controller_params_that_are_not_a_mapping_are_refused(params):
    sc = {**SHORT, "controllers": {**SHORT["controllers"],
                                   "constant": {"law": "constant", "params": params}}}
    with pytest.raises(ScenarioError,
                       match=r"controllers.constant.params must map parameter -> value"):
        scenario_from_dict(sc)


def test_a_controller_under_test_of_the_users_own_replaces_the_scenarios():
    sc = load_scenario("fig9_smc3").with_controller_under_test("mypi")
    assert sc.controllers["mypi"] == {"external": True,
                                      "target_speed": 3.0} and "smc3" not in sc.controllers
    assert [(e.time, e.activate) for e in sc.activations] == [(0.0, "constant"), (33.0, "mypi")]
    assert sc.is_external("mypi") and sc.target_speed() == 3.0
    assert scenario_from_dict(sc.to_dict()).to_dict() == sc.to_dict()
    with pytest.raises(ScenarioError, match="controller mypi is external"):
        run_offline(sc)
    with pytest.raises(ScenarioError, match="must be a node name"):
        load_scenario("fig9_smc3").with_controller_under_test("my-pi")
    with pytest.raises(ScenarioError, match="already names another controller"):
        load_scenario("fig9_smc3").with_controller_under_test("constant")


@pytest.mark.parametrize("spec, match", [
    ({"external": True, "law": "smc3"}, "external: true and optionally target_speed"),
    ({"external": "yes"}, "external: true and optionally target_speed"),
    ({"external": True, "target_speed": "fast"}, "target_speed must be a finite number"),
])
def test_a_bad_external_controller_is_refused_by_name(spec, match):
    data = {**SHORT, "controllers": {**SHORT["controllers"], "smc3": spec}}
    with pytest.raises(ScenarioError, match=match):
        scenario_from_dict(data)
