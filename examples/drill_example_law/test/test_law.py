"""The example plugin law, found by name in every harness with no edit to the simulator's
packages."""
import math

import numpy as np
import pytest

from drill_bringup.scenario import load_scenario, run_device, run_offline, scenario_from_dict
from drill_controller.registry import LAWS, make_law
from drill_example_law.law import DampedSpeedPI


def fig9_with_the_plugin(**params):
    data = load_scenario("fig9_smc3").to_dict()
    data["controllers"] = {"constant": data["controllers"]["constant"],
                           "damped_pi": {"law": "damped_pi",
                                         "params": {"target_speed": 3.0, **params}}}
    data["timeline"] = [{"time": 0.0, "activate": "constant"},
                        {"time": 33.0, "activate": "damped_pi"}]
    return scenario_from_dict(data)


def test_the_entry_point_makes_the_law_known_by_name():
    assert LAWS["damped_pi"] is DampedSpeedPI
    law = make_law("damped_pi", {"proportional_gain": 1000})
    assert isinstance(law,
                      DampedSpeedPI) and law.proportional_gain == 1000.0 and law.KERNEL is None


def test_a_bad_gain_is_refused_by_name():
    from drill_controller.base import ConfigError
    with pytest.raises(ConfigError, match="damping_gain"):
        make_law("damped_pi", {"damping_gain": -1.0})


def test_offline_run_of_the_paper_timeline_equals_the_device_run():
    """The offline runner samples the plugin from Python through the compiled cycle; the device run
    (the plant node's runtime) must give the same run."""
    sc = fig9_with_the_plugin()
    off = run_offline(sc)
    dev, metrics = run_device(sc)
    np.testing.assert_allclose(off.result.bit_speed, dev.bit_speed, atol=1e-8)
    np.testing.assert_allclose(off.result.applied_torque, dev.applied_torque, atol=1e-6)
    assert list(off.result.active) == list(dev.active)
    assert off.result.status == "completed"
    # bumpless: the first torque of the plugin is the constant torque acting at 33 s
    k = int(np.argmax(off.result.active == "damped_pi"))
    assert off.result.commanded_torque[k] == pytest.approx(3300.0, abs=1e-6)
    assert math.isfinite(off.metrics()["ssi_last_window"])


def test_the_atlas_runs_the_plugin_beside_a_built_in_law():
    from drill_studies.atlas_runs import run_chunk
    from drill_studies.atlas_spec import parse_spec
    spec = parse_spec({"name": "plugin", "base": "fig9_smc3",
                       "controllers": {"damped_pi": {"law": "damped_pi"}, "smc3": {"law": "smc3"}},
                       "grid": {"target_speed": [3.0]}})
    rows = {r["controller"]: r for r in run_chunk(spec, spec.runs())}
    assert set(rows) == {"damped_pi", "smc3"}
    assert rows["smc3"]["settled"] is True  # the paper's nominal point, as docs/robustness.md
    assert math.isfinite(rows["damped_pi"]["ssi_last_window"])
