"""Field-string studies: wave arrival, energy balance, stick-slip period, controllers
(drill_studies.field_strings)."""
import math

import numpy as np
import pytest
import yaml

from drill_studies import field_strings as fs
from drill_plant.parameters import load_parameters

PIPE = {"kind": "drill_pipe", "outer_diameter": 0.127, "inner_diameter": 0.1086}


def _uniform(tmp_path, length=3000.0):
    spec = {"name": "uniform", "top_drive": {"inertia": 1e9}, "bit": {"radius": 0.108},
            "sections": [{**PIPE, "length": length, "shear_modulus": 79.3e9, "density": 7850.0}],
            "element_length": 10.0}
    path = tmp_path / "uniform.yaml"
    path.write_text(yaml.safe_dump(spec))
    return load_parameters(path)


@pytest.mark.parametrize("length", [1000.0, 3000.0])
def test_a_top_drive_speed_step_reaches_the_bit_after_l_over_c(tmp_path, length):
    arrival, _t, bit = fs.speed_step_arrival(_uniform(tmp_path, length))
    assert arrival == pytest.approx(length / math.sqrt(79.3e9 / 7850.0), rel=0.02)
    assert bit[0] == 0.0 and np.max(bit) > 1.5  # the free end doubles the wave


@pytest.mark.parametrize("compiled", [True, False])
def test_energy_balance_on_well_a_with_fluid_damping_and_side_friction(compiled):
    residual, terms = fs.energy_residual("well_a", compiled=compiled, element_length=50.0)
    assert residual < 1e-6
    assert terms["viscous"] > 0 and terms["friction"] > 0 and terms["stored"] > 0


def test_stick_slip_period_is_the_build_up_plus_the_fundamental():
    rows = fs.stick_slip_period_rows("vertical_3km", speeds=(0.5, 6.0, 14.0), duration=160.0)
    slow, fast, none = rows
    # Aarsnes & Shor: never shorter than T1, shorter at a higher top speed, gone at a high one
    assert slow.measured >= 0.95 * slow.fundamental and fast.measured >= 0.95 * fast.fundamental
    assert slow.measured > fast.measured
    assert math.isnan(none.measured) and none.stuck_fraction == 0.0
    for r in (slow, fast):
        assert r.measured == pytest.approx(r.predicted, rel=0.25)


def test_every_controller_runs_on_well_a_with_its_model_inputs():
    runs = fs.controller_runs("well_a", duration=20.0)
    assert set(runs) == set(fs.CONTROLLERS)
    for law, (run, metrics) in runs.items():
        assert run.status == "completed", law
        assert np.isfinite(run.bit_speed).all()
        assert metrics["table_speed_mean_last_window"] > 0
