"""Field strings as plant presets: a string's name or file where a preset is asked for.

``load_parameters("well_a")`` comes here: the string is lumped once per (file, element
length, modification time) and its chain fills the parameter set; ``model_of_parameters``
builds the :class:`drill_plant.model.DrillStringModel` of such a set.
"""
from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any, Mapping

from .strings import STRING_DIR, LumpedString, SideFriction, StringSpecError, load_string, lump
from .yaml_files import load_yaml_text


def is_string_source(source: str | Path) -> bool:
    """A shipped string's name (not also a paper preset) or a YAML file describing a string."""
    from .parameters import PRESET_DIR
    path = Path(source)
    if not path.suffix:
        return (STRING_DIR / f"{source}.yaml").exists() and not (
            PRESET_DIR / f"{source}.yaml").exists()
    try:
        data = load_yaml_text(path.read_text(encoding="utf-8"))
    except Exception:  # noqa: BLE001 - unreadable: load_parameters reports it
        return False
    return isinstance(data, Mapping) and "sections" in data


def _string_key(source: str | Path) -> str:
    path = Path(source)
    return str(source) if not path.suffix else str(path.resolve())


@functools.lru_cache(maxsize=32)
def _lumped(source: str, element_length: float, mtime: float) -> LumpedString:
    spec = load_string(source)
    if element_length > 0:
        spec = spec.with_element_length(element_length)
    return lump(spec)


def lumped_of(source: str | Path, element_length: float = 0.0) -> LumpedString:
    """The lumped chain of a string (cached; a changed file is read again)."""
    key = _string_key(source)
    path = Path(key) if Path(key).suffix else STRING_DIR / f"{key}.yaml"
    try:
        mtime = path.stat().st_mtime
    except OSError:
        mtime = 0.0
    return _lumped(key, float(element_length), mtime)


def chain_fields(chain: LumpedString) -> dict[str, Any]:
    """The DrillStringParameters chain fields a string implies (parameters.CHAIN_FIELDS)."""
    j, k, c = chain.inertia, chain.link_stiffness, chain.link_damping
    return {"n_pipes": len(j) - 3, "pipe_values": "per_pipe", "table_inertia": float(j[0]),
            "pipe_inertia": float(j[1]), "collar_inertia": float(j[-2]),
            "bit_inertia": float(j[-1]), "pipe_damping": float(c[0]),
            "pipe_collar_damping": float(c[-2]), "collar_bit_damping": float(c[-1]),
            "pipe_stiffness": float(k[0]), "pipe_collar_stiffness": float(k[-2]),
            "collar_bit_stiffness": float(k[-1])}


def parameters_of_string(source: str | Path, **overrides: Any):
    """DrillStringParameters of a field string: its chain, its bit-rock friction, then
    ``overrides``.

    Only the fields outside ``parameters.CHAIN_FIELDS`` (friction, WOB, bit radius, top and bit
    viscous damping) and ``element_length`` can be overridden; the chain comes from the geometry.
    """
    from .parameters import CHAIN_FIELDS, DrillStringParameters, ParameterError
    try:
        spec = load_string(source)
        fixed = sorted(set(overrides) & set(CHAIN_FIELDS))
        if fixed:
            raise ParameterError(f"{fixed} of field string {spec.name!r} come from its pipe "
                                 "geometry; change the string file instead")
        chain = lumped_of(source, float(overrides.get("element_length", 0.0) or 0.0))
    except StringSpecError as exc:
        raise ParameterError(str(exc)) from None
    rock = spec.bit_rock
    data = {**chain_fields(chain), "static_friction_coefficient": rock.static_friction_coefficient,
            "coulomb_friction_coefficient": rock.coulomb_friction_coefficient,
            "friction_decay_rate": rock.friction_decay_rate,
            "friction_velocity": rock.friction_velocity, "weight_on_bit": rock.weight_on_bit,
            "bit_radius": spec.bit_radius, "table_viscous_damping": spec.top_drive_damping,
            "bit_viscous_damping": rock.bit_viscous_damping, "string": _string_key(source)}
    data.update(overrides)
    return DrillStringParameters.from_dict(data, source=f"string {spec.name}")


def check_chain_fields(p) -> None:
    """Raise ParameterError when a chain field of ``p`` is not what its string implies."""
    from .parameters import ParameterError
    try:
        chain = lumped_of(p.string, p.element_length)
    except StringSpecError as exc:
        raise ParameterError(f"string {p.string!r}: {exc}") from None
    for name, value in chain_fields(chain).items():
        have = getattr(p, name)
        same = have == value if isinstance(value,
                                           (str, int)) else math.isclose(have, value, rel_tol=1e-9,
                                                                                 abs_tol=1e-12)
        if not same:
            raise ParameterError(f"{name} = {have!r} does not match field string {p.string!r} "
                                 f"({value!r}): the chain comes from the pipe geometry; change "
                                 "the string file instead")


def model_of_parameters(p):
    """The DrillStringModel of a field-string parameter set (chain from geometry, the rest from
    ``p``)."""
    from .model import DrillStringModel
    chain = lumped_of(p.string, p.element_length)
    ground = chain.fluid_damping.copy()
    ground[0] += p.table_viscous_damping
    ground[-1] += p.bit_viscous_damping
    sf = chain.spec.side_friction or SideFriction()
    return DrillStringModel.from_chain(p, chain.inertia, chain.link_stiffness, chain.link_damping,
                                       ground, chain.side_kinetic, chain.side_excess,
                                       sf.regularisation_speed, sf.stribeck_speed)
