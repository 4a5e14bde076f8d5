"""Unit tests of drill_plant.node_main: parameter declaration as ROS users expect, names."""

import pytest
import rclpy
from rclpy.parameter import Parameter

from drill_plant.node_main import ConfigurationError, Param, check_name, declare_parameters

SPEC = {"rate": Param(100.0, "[Hz]", minimum=0.0), "count": Param(3, "[-]"),
        "mode": Param("a", "mode"), "gain": Param(1.0, "gain", read_only=False)}


@pytest.fixture
def make_node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes = []

    def make(**overrides):
        params = [Parameter(k, value=v) for k, v in overrides.items()]
        node = rclpy.create_node(f"n{len(nodes)}", context=ctx, parameter_overrides=params,
                                 start_parameter_services=False)
        nodes.append(node)
        return node
    yield make
    for n in nodes:
        n.destroy_node()
    rclpy.shutdown(context=ctx)


def test_defaults_and_descriptors(make_node):
    node = make_node()
    values = declare_parameters(node, SPEC)
    assert values == {"rate": 100.0, "count": 3, "mode": "a", "gain": 1.0}
    d = node.describe_parameter("rate")
    assert d.read_only and d.description == "[Hz]" and d.floating_point_range[0].from_value == 0.0
    assert not node.describe_parameter("gain").read_only


@pytest.mark.parametrize("value", [100, 7])
def test_an_integer_is_accepted_for_a_float(make_node, value):
    values = declare_parameters(make_node(rate=value), SPEC)
    assert values["rate"] == float(value) and isinstance(values["rate"], float)


@pytest.mark.parametrize("name,value,match", [
    ("count", 2.0, "parameter count must be an integer, got 2.0"),
    ("mode", 3, "parameter mode must be a string, got 3"),
    ("rate", "fast", "parameter rate must be a number, got 'fast'"),
    ("rate", -1.0, r"parameter rate must be in \[0.0, inf\]"),
])
def test_a_wrong_type_or_range_is_one_line_naming_the_parameter(make_node, name, value, match):
    with pytest.raises(ConfigurationError, match=match):
        declare_parameters(make_node(**{name: value}), SPEC)


def test_param_set_with_an_integer_on_a_float_is_converted(make_node):
    node = make_node()
    declare_parameters(node, SPEC)
    res = node.set_parameters([Parameter("gain", value=2)])[0]
    assert res.successful and node.get_parameter("gain").value == 2.0
    assert not node.set_parameters([Parameter("rate", value=5.0)])[0].successful  # read-only


@pytest.mark.parametrize("name,ok", [("smc3", True), ("smc3_fast", True), ("x" * 64, True), (
    "x" * 65, False), ("3smc", False), ("a b", False), ("", False), ("a'b", False)])
def test_controller_names(name, ok):
    assert (check_name("name", name) is None) == ok


def test_a_long_name_is_shown_shortened():
    assert len(check_name("name", "x" * 100000)) < 200


def test_an_unknown_executor_is_named():
    from drill_plant.node_main import EXECUTORS, make_executor
    assert EXECUTORS == ("single_threaded", "events")
    with pytest.raises(ValueError, match="executor must be one of"):
        make_executor("turbo")
