"""A scenario's sensing chain offline (drill_bringup.scenario: ``sensing:``)."""
from drill_bringup.scenario import load_scenario, loop_spec, run_offline, scenario_from_dict
from drill_controller.sampled import run_sampled_spec


def test_a_consistent_filter_does_not_call_itself_diverged_in_stick_slip():
    """Fig. 9's stick-slip (constant torque) and SMC-III's recovery on mud pulse: no restart."""
    sc = scenario_from_dict({**load_scenario("fig9_smc3_mud_pulse").to_dict(), "duration": 60.0})
    chain = sc.sensing_chain()
    run_sampled_spec(loop_spec(sc), sc.duration, sc.control_period, sc.step, sensing=chain)
    assert chain.observer.counters["restarts"] == 0 and chain.observer.counters["frames_used"] == 1
    assert run_offline(sc).result.status == "completed"


def test_a_scenario_without_sensing_runs_on_the_truth_and_a_bad_one_is_refused():
    import pytest
    from drill_bringup.scenario import ScenarioError
    assert load_scenario("fig9_smc3").sensing_chain() is None
    base = load_scenario("fig9_smc3").to_dict()
    with pytest.raises(ScenarioError, match="sensing must be a mapping"):
        scenario_from_dict({**base, "sensing": "mud_pulse"})
    with pytest.raises(ScenarioError, match="unknown setting"):
        scenario_from_dict({**base, "sensing": {"mode": "mud_pulse", "telemetry": {"baud": 3}}})
