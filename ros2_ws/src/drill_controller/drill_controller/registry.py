"""Control laws by name, built from plain mappings (YAML or ROS parameters) with validation.

Besides the built-in laws, a law class in a package of the user's own is found by name when
that package registers it in the entry-point group ``drill_controller.laws`` (``setup.py``:
``entry_points={"drill_controller.laws": ["my_pi = my_pkg.law:MyPI"]}``): the controller node
(``ros2 run drill_controller law my_pi``), scenarios, offline runs and the atlas then take it
like any other, with no edit to this package (docs/controller_contract.md, "Plugin laws").
"""
from __future__ import annotations

import dataclasses
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, Mapping

from drill_plant.yaml_files import read_yaml

from .base import ConfigError, ControlLaw, TorqueLimits
from .constant import ConstantTorque
from .industrial import SoftTorque, StiffPI, ZTorque
from .smc import SMC1, SMC2, SMC3, Baseline, Estimates

BUILTIN_LAWS: dict[str, type[ControlLaw]] = {
    "constant": ConstantTorque,
    "smc1": SMC1,
    "smc2": SMC2,
    "smc3": SMC3,
    "baseline": Baseline,
    "stiff_pi": StiffPI,
    "soft_torque": SoftTorque,
    "z_torque": ZTorque,
}
#: the entry-point group plugin laws register in
PLUGIN_GROUP = "drill_controller.laws"


def discover_plugins() -> tuple[dict[str, type[ControlLaw]], dict[str, str]]:
    """Plugin laws of the installed packages: (name -> class, name -> why it was not taken).

    A plugin must be a dataclass subclass of :class:`drill_controller.base.ControlLaw` and may
    not take a built-in law's name.
    """
    found: dict[str, type[ControlLaw]] = {}
    refused: dict[str, str] = {}
    for ep in entry_points(group=PLUGIN_GROUP):
        if ep.name in BUILTIN_LAWS:
            refused[ep.name] = f"plugin {ep.value!r} takes the name of a built-in law"
            continue
        try:
            cls = ep.load()
        except Exception as exc:  # noqa: BLE001 - a broken plugin must not stop the built-in laws
            refused[ep.name] = f"plugin {ep.value!r} failed to load: {type(exc).__name__}: {exc}"
            continue
        if not (isinstance(cls, type) and issubclass(cls, ControlLaw)
                and dataclasses.is_dataclass(cls)):
            refused[ep.name] = (f"plugin {ep.value!r} is not a dataclass subclass of "
                                "drill_controller.base.ControlLaw")
            continue
        found[ep.name] = cls
    return found, refused


_PLUGINS, PLUGIN_ERRORS = discover_plugins()
#: every law by name: the built-in ones, then the plugins found at import
LAWS: dict[str, type[ControlLaw]] = {**BUILTIN_LAWS, **_PLUGINS}

_NESTED = {"estimates": Estimates, "limits": TorqueLimits}


def law_parameters(law: str) -> dict[str, Any]:
    """Default parameters of a law as a flat mapping (nested ones as dicts)."""
    cls = _law_class(law)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name == "name":
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        out[f.name] = dataclasses.asdict(default) if dataclasses.is_dataclass(default) else default
    return out


def run_period(law: str, default: float) -> float:
    """The control period law ``law`` runs at where ``default`` is the harness's [s]: its design
    period (Z-Torque's 1 ms) where that is shorter, else ``default``."""
    design = _law_class(law).DESIGN_PERIOD
    return min(default, design) if design else default


def _law_class(law: str) -> type[ControlLaw]:
    try:
        return LAWS[law]
    except KeyError:
        why = f" ({PLUGIN_ERRORS[law]})" if law in PLUGIN_ERRORS else ""
        raise ConfigError(f"unknown controller {law!r}{why}; known: {sorted(LAWS)}") from None


def make_law(law: str, params: Mapping[str, Any] | None = None,
             name: str | None = None) -> ControlLaw:
    """Build law ``law`` with ``params`` (defaults for what is missing).

    Raises
    ------
    ConfigError
        Unknown law, unknown parameter, or an invalid value (named).
    """
    cls = _law_class(law)
    params = dict(params or {})
    known = {f.name for f in dataclasses.fields(cls)} - {"name"}
    unknown = sorted(set(params) - known)
    if unknown:
        raise ConfigError(f"{law}: unknown parameter(s) {unknown}; known: {sorted(known)}")
    kwargs: dict[str, Any] = {}
    for key, value in params.items():
        if key in _NESTED and isinstance(value, Mapping):
            sub = _NESTED[key]
            sub_known = {f.name for f in dataclasses.fields(sub)}
            bad = sorted(set(value) - sub_known)
            if bad:
                raise ConfigError(
                    f"{law}: unknown {key} parameter(s) {bad}; known: {sorted(sub_known)}")
            value = sub(**{k: (float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
                           for k, v in value.items()})
        elif isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        kwargs[key] = value
    try:
        return cls(name=name or law, **kwargs)
    except TypeError as exc:
        raise ConfigError(f"{law}: {exc}") from exc


def load_gains(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a YAML file mapping law name -> parameters; validated by building each law."""
    data, path = read_yaml(path, "gains", ConfigError)
    data = data or {}
    if not isinstance(data, Mapping) or not all(isinstance(v, Mapping) for v in data.values()):
        raise ConfigError(f"{path}: expected a mapping of controller name -> parameters")
    for law, params in data.items():
        make_law(law, params)
    return {k: dict(v) for k, v in data.items()}
