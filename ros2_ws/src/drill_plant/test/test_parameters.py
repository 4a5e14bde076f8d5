import math

import pytest

from drill_plant.parameters import (DrillStringParameters, ParameterError, available_presets,
                                    load_parameters)


def test_liu_preset_is_table_1_in_si_units():
    p = load_parameters("liu")
    assert (p.n_pipes, p.table_inertia, p.pipe_inertia, p.bit_inertia) == (1, 910.0, 2800.0, 450.0)
    assert p.weight_on_bit == 30000.0
    assert p.static_friction_torque() == pytest.approx(3600.0)


@pytest.mark.parametrize("name", ["liu", "liu_n4", "liu_n4_split", "navarro_lopez_4dof"])
def test_presets_load(name):
    assert name in available_presets()
    p = load_parameters(name)
    assert p.n_bodies == p.n_pipes + 3


@pytest.mark.parametrize("field,value,match", [
    ("table_inertia", 0.0, "table_inertia must be > 0, got 0.0"),
    ("pipe_stiffness", -1.0, "pipe_stiffness must be > 0"),
    ("pipe_damping", -0.1, "pipe_damping must be >= 0, got -0.1"),
    ("n_pipes", 0, "n_pipes must be an integer >= 1, got 0"),
    ("n_pipes", 1.5, "n_pipes must be an integer"),
    ("bit_inertia", math.nan, "bit_inertia must be a finite number, got nan"),
    ("weight_on_bit", -5.0, "weight_on_bit must be >= 0"),
    ("pipe_values", "halves", "pipe_values must be one of"),
    ("coulomb_friction_coefficient", 0.9, "must not exceed"),
])
def test_bad_values_name_field_and_value(field, value, match):
    with pytest.raises(ParameterError, match=match):
        load_parameters("liu", **{field: value})


def test_unknown_and_missing_keys():
    d = load_parameters("liu").to_dict()
    with pytest.raises(ParameterError, match=r"unknown parameter\(s\) \['bit_size'\]"):
        DrillStringParameters.from_dict({**d, "bit_size": 1.0})
    d.pop("bit_radius")
    with pytest.raises(ParameterError, match=r"missing parameter\(s\) \['bit_radius'\]"):
        DrillStringParameters.from_dict(d)


def test_broken_yaml_and_unknown_preset(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("n_pipes: [1,\n")
    with pytest.raises(ParameterError, match="broken YAML"):
        load_parameters(bad)
    with pytest.raises(ParameterError, match="unknown preset 'nope'"):
        load_parameters("nope")
    notmap = tmp_path / "list.yaml"
    notmap.write_text("- 1\n- 2\n")
    with pytest.raises(ParameterError, match="expected a mapping"):
        load_parameters(notmap)
