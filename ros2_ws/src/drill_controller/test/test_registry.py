import pytest

from drill_controller.base import ConfigError
from drill_controller.registry import LAWS, law_parameters, load_gains, make_law
from drill_controller.smc import SMC3


def test_paper_defaults():
    c = make_law("smc3")
    assert (c.target_speed, c.surface_gain, c.delta1, c.delta2,
            c.kappa) == (3.0, 0.3, 1e-2, 1e-5, 1.0)
    e = c.estimates
    assert (e.table_inertia, e.pipe_stiffness, e.pipe_damping,
            e.table_viscous_damping) == (800, 630, 120, 350)
    assert (e.bound_table_inertia, e.bound_pipe_stiffness, e.bound_pipe_damping,
            e.bound_table_viscous_damping) == (150, 100, 40, 70)
    s2 = make_law("smc2")
    assert (s2.eta, s2.delta, s2.kappa) == (1.0, 0.1, 1.0)


@pytest.mark.parametrize("law,params,match", [
    ("smc9", {}, "unknown controller 'smc9'"),
    ("smc2", {"delta": 0.0}, "delta must be a finite number > 0, got 0.0"),
    ("smc2", {"gain": 1.0}, r"unknown parameter\(s\) \['gain'\]"),
    ("smc3", {"table_term": "torque"}, "table_term must be one of"),
    ("smc1", {"estimates": {"table_inertia": -1.0}}, "estimates.table_inertia"),
    ("smc1", {"estimates": {"J": 1.0}}, r"unknown estimates parameter\(s\) \['J'\]"),
    ("soft_torque", {"tuning_frequency": -0.2}, "tuning_frequency"),
    ("baseline", {"switching_gain": "big"}, "switching_gain"),
])
def test_validation_names_the_parameter(law, params, match):
    with pytest.raises(ConfigError, match=match):
        make_law(law, params)


@pytest.mark.parametrize("law", sorted(LAWS))
def test_defaults_round_trip(law):
    assert make_law(law, law_parameters(law)).name == law


def test_shipped_gain_file_is_the_paper(tmp_path):
    from pathlib import Path
    import drill_controller
    gains = load_gains(Path(drill_controller.__file__).parent / "paper_gains.yaml")
    for law, params in gains.items():
        built = make_law(law, params)
        assert built == make_law(law), f"{law}: paper_gains.yaml differs from the defaults"
    bad = tmp_path / "g.yaml"
    bad.write_text("smc3: {delta1: [\n")
    with pytest.raises(ConfigError, match="broken YAML"):
        load_gains(bad)
    bad.write_text("smc3: {delta1: -1}\n")
    with pytest.raises(ConfigError, match="delta1"):
        load_gains(bad)


def test_literal_table_term_option():
    assert isinstance(make_law("smc3", {"table_term": "angle"}), SMC3)


def test_plugins_that_cannot_be_taken_are_refused_with_their_reason(monkeypatch):
    """A plugin that takes a built-in law's name, fails to import, or is not a ControlLaw dataclass
    is not taken; asking for it by name gives the reason."""
    from importlib.metadata import EntryPoint

    from drill_controller import registry
    eps = [EntryPoint("smc3", "drill_controller.constant:ConstantTorque", registry.PLUGIN_GROUP),
           EntryPoint("broken", "no_such_module_anywhere:Law", registry.PLUGIN_GROUP),
           EntryPoint("not_a_law", "math:sqrt", registry.PLUGIN_GROUP),
           EntryPoint("fine", "drill_controller.constant:ConstantTorque", registry.PLUGIN_GROUP)]
    monkeypatch.setattr(registry, "entry_points",
                        lambda group: [e for e in eps if e.group == group])
    found, refused = registry.discover_plugins()
    assert list(found) == ["fine"]
    assert "built-in" in refused["smc3"]
    assert "failed to load: ModuleNotFoundError" in refused["broken"]
    assert "not a dataclass subclass" in refused["not_a_law"]
    monkeypatch.setattr(registry, "PLUGIN_ERRORS", refused)
    with pytest.raises(ConfigError,
                       match=r"unknown controller 'broken' \(plugin .*failed to load"):
        make_law("broken")
