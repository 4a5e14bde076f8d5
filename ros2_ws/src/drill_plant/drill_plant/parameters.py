"""Physical parameters of the lumped drill-string, loaded from YAML presets.

All values are SI: kg*m^2, N*m*s/rad, N*m/rad, m, N. The names follow the
paper's Table 1 (symbol in brackets).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from .yaml_files import available, read_yaml

PRESET_DIR = Path(__file__).resolve().parent / "presets"

PIPE_VALUES = ("per_pipe", "split")


class ParameterError(ValueError):
    """A parameter set is invalid; the message names the field and the value."""


@dataclass(frozen=True)
class DrillStringParameters:
    """Lumped-parameter drill-string of paper Eq. (1).

    Attributes
    ----------
    n_pipes : int
        Number of drill-pipe bodies n (N = n + 3 bodies in all).
    pipe_values : str
        ``"per_pipe"``: every pipe has ``pipe_inertia``, ``pipe_stiffness``,
        ``pipe_damping`` (the literal Eq. (1)). ``"split"``: the one pipe of
        Table 1 is split into n equal segments (J/n, n*k, n*c).
    table_inertia : float
        Rotary-table inertia J_t [kg m^2].
    pipe_inertia, collar_inertia, bit_inertia : float
        J_p (J_1 in Table 1), J_r, J_b [kg m^2].
    table_viscous_damping : float
        c_rt, viscous damping of the top drive [N m s/rad].
    pipe_damping, pipe_collar_damping, collar_bit_damping : float
        c_p, c_r, c_b, torsional damping between bodies [N m s/rad].
    bit_viscous_damping : float
        c_rb, viscous damping of the mud on the bit [N m s/rad].
    pipe_stiffness, pipe_collar_stiffness, collar_bit_stiffness : float
        k_p, k_r, k_b [N m/rad].
    static_friction_coefficient, coulomb_friction_coefficient : float
        mu_sb, mu_cb [-].
    friction_decay_rate : float
        gamma_b in (0, 1] [-].
    friction_velocity : float
        v_f [rad/s].
    bit_radius : float
        R_b [m].
    weight_on_bit : float
        W_ob [N] (Table 1 gives kN).
    string : str
        ``""`` for the paper's lumped string. Otherwise a field string (a name of
        :func:`drill_plant.strings.available_strings` or a YAML path): its pipe geometry
        gives the chain, and the chain fields here (inertias, link stiffness and damping,
        ``n_pipes``) are derived from it and cannot be set (see :data:`CHAIN_FIELDS`).
    element_length : float
        Field string: lumped elements of at most this length [m] (0: the file's).
    """

    n_pipes: int
    table_inertia: float
    pipe_inertia: float
    collar_inertia: float
    bit_inertia: float
    table_viscous_damping: float
    pipe_damping: float
    pipe_collar_damping: float
    collar_bit_damping: float
    bit_viscous_damping: float
    pipe_stiffness: float
    pipe_collar_stiffness: float
    collar_bit_stiffness: float
    static_friction_coefficient: float
    coulomb_friction_coefficient: float
    friction_decay_rate: float
    friction_velocity: float
    bit_radius: float
    weight_on_bit: float
    pipe_values: str = "per_pipe"
    string: str = ""
    element_length: float = 0.0

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def n_bodies(self) -> int:
        """Number of bodies N = n + 3."""
        return self.n_pipes + 3

    def static_friction_torque(self, weight_on_bit: float | None = None) -> float:
        """tau_s = mu_sb R_b W_ob [N m]."""
        w = self.weight_on_bit if weight_on_bit is None else weight_on_bit
        return self.static_friction_coefficient * self.bit_radius * w

    def replace(self, **changes: Any) -> "DrillStringParameters":
        """Copy with some fields changed (validated again).

        On a field string a new ``element_length`` (or ``string``) lumps the chain again; the
        other fields are kept.
        """
        string = changes.get("string", self.string)
        if string and {"element_length", "string"} & set(changes):
            from .string_presets import parameters_of_string
            keep = {k: v for k, v in self.to_dict().items() if k not in CHAIN_FIELDS
                    and k != "string"}
            keep.update({k: v for k, v in changes.items() if k != "string"})
            return parameters_of_string(string, **keep)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict, the YAML layout."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any],
                  source: str = "parameters") -> "DrillStringParameters":
        """Build from a mapping; unknown or missing keys raise ParameterError."""
        if not isinstance(data, Mapping):
            raise ParameterError(
                f"{source}: expected a mapping of parameters, got {type(data).__name__}")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ParameterError(
                f"{source}: unknown parameter(s) {unknown}; known: {sorted(names)}")
        required = {f.name for f in fields(cls) if f.default is dataclasses.MISSING}
        missing = sorted(required - set(data))
        if missing:
            raise ParameterError(f"{source}: missing parameter(s) {missing}")
        return cls(**dict(data))


def _validate(p: DrillStringParameters) -> None:
    n = p.n_pipes
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"n_pipes must be an integer >= 1, got {n!r}")
    if p.pipe_values not in PIPE_VALUES:
        raise ParameterError(f"pipe_values must be one of {PIPE_VALUES}, got {p.pipe_values!r}")
    positive = ("table_inertia", "pipe_inertia", "collar_inertia", "bit_inertia",
                "pipe_stiffness", "pipe_collar_stiffness", "collar_bit_stiffness",
                "bit_radius", "friction_velocity", "static_friction_coefficient")
    non_negative = ("table_viscous_damping", "pipe_damping", "pipe_collar_damping",
                    "collar_bit_damping", "bit_viscous_damping",
                    "coulomb_friction_coefficient", "weight_on_bit", "friction_decay_rate")
    if not isinstance(p.string, str):
        raise ParameterError(f"string must be a string name or path, got {p.string!r}")
    for f in fields(p):
        if f.name in ("n_pipes", "pipe_values", "string"):
            continue
        v = getattr(p, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParameterError(f"{f.name} must be a finite number, got {v!r}")
        if f.name in positive and v <= 0:
            raise ParameterError(f"{f.name} must be > 0, got {v!r}")
        if f.name in non_negative and v < 0:
            raise ParameterError(f"{f.name} must be >= 0, got {v!r}")
    if p.coulomb_friction_coefficient > p.static_friction_coefficient:
        raise ParameterError(
            f"coulomb_friction_coefficient ({p.coulomb_friction_coefficient}) must not exceed "
            f"static_friction_coefficient ({p.static_friction_coefficient})")
    if p.element_length < 0:
        raise ParameterError(f"element_length must be >= 0, got {p.element_length!r}")
    if p.string:
        from .string_presets import check_chain_fields
        check_chain_fields(p)


#: fields a field string derives from its geometry (the rest: bit-rock friction, WOB, top and bit
#: damping)
CHAIN_FIELDS = ("n_pipes", "pipe_values", "table_inertia", "pipe_inertia", "collar_inertia",
                "bit_inertia", "pipe_damping", "pipe_collar_damping", "collar_bit_damping",
                "pipe_stiffness", "pipe_collar_stiffness", "collar_bit_stiffness")


def available_presets() -> list[str]:
    """Names of the presets: the paper's parameter sets and the field strings (``strings/``)."""
    from .strings import available_strings
    return sorted(set(available(PRESET_DIR)) | set(available_strings()))


def load_parameters(source: str | Path, **overrides: Any) -> DrillStringParameters:
    """Load a preset by name (``"liu"``) or a YAML file path, then apply overrides.

    Raises
    ------
    ParameterError
        Unknown preset, unreadable or broken YAML, or an invalid value.
    """
    from .string_presets import is_string_source, parameters_of_string
    if is_string_source(source):
        return parameters_of_string(source, **overrides)
    data, path = read_yaml(source, "preset", ParameterError, PRESET_DIR)
    if isinstance(data, Mapping) and "drill_string" in data:
        data = data["drill_string"]
    if not isinstance(data, Mapping):
        raise ParameterError(f"{path}: expected a mapping of parameters")
    merged = {k: v for k, v in data.items() if k != "description"}
    merged.update(overrides)
    return DrillStringParameters.from_dict(merged, source=str(path))
