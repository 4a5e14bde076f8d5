"""Field-scale drill strings from pipe geometry: a YAML description -> a lumped chain -> its modes.

A string is given top drive to bit as sections of pipe (length, outer and inner
diameter, shear modulus, density, tool-joint factor). Each section is cut into
equal elements of at most ``element_length``; element ``e`` of length ``l`` has the
torsional stiffness ``G I_p / l`` and the inertia ``rho I_p l`` (``I_p`` the polar
moment of area, times the tool-joint factor for the inertia), lumped half to
each of its end nodes (lumped-mass finite elements). The nodes are the bodies:
the top node carries the top-drive inertia, the bottom node the bit's. Along-string
(fluid) damping is viscous drag of the mud on the pipe, a damper to ground at every
node proportional to its pipe inertia, ``c_i = alpha J_pipe,i`` with ``alpha = 2 zeta
omega_1`` (fixed top): the first mode has the damping ratio ``zeta`` and mode k the
ratio ``zeta omega_1 / omega_k``, as for a distributed drag term (Aarsnes & Shor). Unlike
stiffness-proportional damping it does not make the short discretisation modes stiff,
so the explicit step stays at the wave-speed limit.

Side friction (deviated wells): with a survey (measured depth, inclination), the
soft-string normal force per length of each element (:mod:`drill_plant.torque_drag`,
Johancsik et al. 1984) is the buoyed weight ``w = g A (rho - rho_mud) f_tj`` normal to the
pipe and the effective tension pulled round the build, ``n = |T dtheta/ds - w sin(inc)|``,
the tension integrated from the bit (``-WOB``, the string's ``bit_rock.weight_on_bit``)
upwards. An element of length ``l`` and outer radius ``r`` rubs with ``mu n l r``, lumped
half to each end node. The top and the bit node carry none (the bit's contact is the
bit-rock law). The Coulomb law with a static peak is regularised
(:class:`drill_plant.model.DrillStringModel`): static ``mu_s`` decaying to kinetic ``mu_k``
over ``stribeck_speed`` (1 rad/s by default, the peers' static-to-kinetic transition);
its error against the exact stick-slip treatment is measured in docs/strings.md. The
normal force is that of the string's own WOB: a WOB step during a run changes the load
on the bit, not the wall's.

Along-string damping is given either as the first mode's ratio (``damping.ratio``) or as a
rate (``damping.rate`` [1/s], ``alpha`` directly, as DrillPyze's ``k_t``).

Wave theory of a uniform shaft: torsional wave speed ``c = sqrt(G / rho)``,
impedance ``Z = I_p sqrt(G rho)``; fixed top and free bit: ``f_k = (2k - 1) c / 4L``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .torque_drag import soft_string_loads
from .yaml_files import read_yaml

STRING_DIR = Path(__file__).resolve().parent / "strings"
SECTION_KINDS = ("drill_pipe", "heavy_weight_pipe", "collar")


class StringSpecError(ValueError):
    """A string description is invalid; the message names the key."""


@dataclass(frozen=True)
class Section:
    """One section of pipe.

    Attributes
    ----------
    kind : str
        ``drill_pipe``, ``heavy_weight_pipe`` or ``collar``.
    length, outer_diameter, inner_diameter : float
        [m].
    shear_modulus : float
        G [Pa].
    density : float
        rho [kg/m^3].
    tool_joint_factor : float
        Inertia multiplier for the tool joints (>= 1; 1.04 for 5" pipe).
    """

    kind: str
    length: float
    outer_diameter: float
    inner_diameter: float
    shear_modulus: float = 79.3e9
    density: float = 7850.0
    tool_joint_factor: float = 1.0

    @property
    def polar_moment(self) -> float:
        """I_p = pi (OD^4 - ID^4) / 32 [m^4]."""
        return math.pi * (self.outer_diameter ** 4 - self.inner_diameter ** 4) / 32.0

    @property
    def wave_speed(self) -> float:
        """c = sqrt(G / rho) [m/s] (the tool joints' extra inertia slows it by sqrt(factor))."""
        return math.sqrt(self.shear_modulus / (self.density * self.tool_joint_factor))

    @property
    def impedance(self) -> float:
        """Z = I_p sqrt(G rho factor) [N m s]."""
        return self.polar_moment * math.sqrt(
            self.shear_modulus * self.density * self.tool_joint_factor)


@dataclass(frozen=True)
class BitRock:
    """Bit-rock friction of paper Eq. (2) at field values (defaults: Aarsnes & Shor, FIELD.md)."""

    static_friction_coefficient: float = 0.3
    coulomb_friction_coefficient: float = 0.195
    friction_decay_rate: float = 0.9
    friction_velocity: float = 1.5
    weight_on_bit: float = 100e3
    bit_viscous_damping: float = 0.0


@dataclass(frozen=True)
class SideFriction:
    """Wall-contact friction along a deviated string (defaults: DrillPyze open hole, FIELD.md).

    Attributes
    ----------
    static_coefficient, kinetic_coefficient : float
        mu_s, mu_k [-].
    mud_density : float
        For the buoyed weight [kg/m^3].
    regularisation_speed : float
        eps of the regularised sign [rad/s].
    stribeck_speed : float
        Speed over which the static excess decays [rad/s]: the static-to-kinetic transition
        (1 rad/s, DrillPyze's ``omega_c``).
    """

    static_coefficient: float = 0.45
    kinetic_coefficient: float = 0.25
    mud_density: float = 1200.0
    regularisation_speed: float = 0.05
    stribeck_speed: float = 1.0


GRAVITY = 9.81


@dataclass(frozen=True)
class StringSpec:
    """A drill string, top drive to bit (see the module docstring)."""

    name: str
    top_drive_inertia: float
    sections: tuple[Section, ...]
    bit_radius: float
    element_length: float
    top_drive_damping: float = 0.0
    bit_inertia: float = 0.0
    damping_ratio: float = 0.0
    damping_rate: float = 0.0
    bit_rock: BitRock = field(default_factory=BitRock)
    survey: tuple[tuple[float, float], ...] = ()
    side_friction: SideFriction | None = None

    def inclination(self, depth: np.ndarray) -> np.ndarray:
        """Inclination [rad] at measured depths (linear between survey stations; 0 without one)."""
        if not self.survey:
            return np.zeros_like(np.asarray(depth, dtype=float))
        md, inc = np.array(self.survey).T
        return np.radians(np.interp(depth, md, inc))

    @property
    def length(self) -> float:
        """Measured depth of the bit [m]."""
        return float(sum(s.length for s in self.sections))

    def with_element_length(self, element_length: float) -> "StringSpec":
        """This string with another element length [m] (checked against its sections)."""
        return dataclasses.replace(self,
                                   element_length=_element_length(element_length, self.sections))


@dataclass(frozen=True)
class LumpedString:
    """The chain of a :class:`StringSpec`: N bodies (nodes) top to bit, N - 1 links (elements).

    Attributes
    ----------
    inertia : ndarray, shape (N,)
        [kg m^2]; ``inertia[0]`` includes the top drive, ``inertia[-1]`` the bit.
    link_stiffness, link_damping : ndarray, shape (N - 1,)
        [N m/rad], [N m s/rad].
    ground_damping : ndarray, shape (N,)
        Viscous damping to ground [N m s/rad]: the fluid drag of every node, plus the top
        drive's and the bit's own.
    node_depth : ndarray, shape (N,)
        Measured depth of each node [m].
    fluid_damping : ndarray, shape (N,)
        The fluid-drag part of ``ground_damping``.
    side_kinetic, side_excess : ndarray, shape (N,)
        Side friction of each node [N m]: kinetic, and static minus kinetic.
    """

    spec: StringSpec
    inertia: np.ndarray
    link_stiffness: np.ndarray
    link_damping: np.ndarray
    ground_damping: np.ndarray
    node_depth: np.ndarray
    fluid_damping: np.ndarray
    side_kinetic: np.ndarray
    side_excess: np.ndarray

    @property
    def elements(self) -> int:
        """Number of elements of the lumped chain."""
        return len(self.link_stiffness)


#: plausible range of every physical input of a string file: (lowest, highest, unit). A value
#: outside is refused with the range and unit in the message (a diameter of 5.0 is inches typed
#: as metres). docs/string_files.md lists the same table (a test keeps them equal).
PLAUSIBLE = {
    "top_drive.inertia": (1.0, 1e10, "kg m^2"),  # up to a speed source idealised by a huge inertia
    "top_drive.viscous_damping": (0.0, 1e5, "N m s/rad"),
    "length": (0.1, 20000.0, "m"),
    "outer_diameter": (0.02, 1.0, "m"),
    "inner_diameter": (0.0, 0.99, "m"),
    "wall_thickness": (0.002, 0.5, "m"),
    "shear_modulus": (10e9, 120e9, "Pa"),
    "density": (2000.0, 20000.0, "kg/m^3"),
    "tool_joint_factor": (1.0, 2.0, "-"),
    "bit.radius": (0.02, 0.5, "m"),
    "bit.inertia": (0.0, 1e3, "kg m^2"),
    "element_length": (1.0, 1000.0, "m"),
    "damping.ratio": (0.0, 0.99, "-"),
    "damping.rate": (0.0, 10.0, "1/s"),
    "bit_rock.static_friction_coefficient": (0.01, 2.0, "-"),
    "bit_rock.coulomb_friction_coefficient": (0.0, 2.0, "-"),
    "bit_rock.friction_decay_rate": (0.01, 1.0, "-"),
    "bit_rock.friction_velocity": (0.01, 100.0, "rad/s"),
    "bit_rock.weight_on_bit": (0.0, 500e3, "N"),
    "bit_rock.bit_viscous_damping": (0.0, 1e5, "N m s/rad"),
    "side_friction.static_coefficient": (0.0, 1.0, "-"),
    "side_friction.kinetic_coefficient": (0.0, 1.0, "-"),
    "side_friction.mud_density": (800.0, 2500.0, "kg/m^3"),
    "side_friction.regularisation_speed": (1e-4, 10.0, "rad/s"),
    "side_friction.stribeck_speed": (1e-4, 10.0, "rad/s"),
    "survey.measured_depth": (0.0, 20000.0, "m"),
    "survey.inclination": (0.0, 180.0, "deg"),
}
#: most lumped elements of a string (a body each): the plant's cost grows with them
MAX_ELEMENTS = 2000


def _positive(key: str, value: Any, allow_zero: bool = False, limits: str | None = None) -> float:
    """``value`` as a float: a finite number > 0 (>= 0 with ``allow_zero``) inside
    ``PLAUSIBLE[limits]``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0 or (value == 0 and not allow_zero):
        raise StringSpecError(
            f"{key} must be a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    if limits is not None:
        _plausible(key, float(value), limits)
    return float(value)


def _element_length(value: Any, sections: Sequence["Section"]) -> float:
    """A plausible element length [m] that lumps ``sections`` into at most ``MAX_ELEMENTS``
    elements."""
    element_length = _positive("element_length", value, limits="element_length")
    elements = sum(math.ceil(sec.length / element_length - 1e-9) for sec in sections)
    if elements > MAX_ELEMENTS:
        raise StringSpecError(f"element_length {element_length:g} m makes {elements} elements of "
                              f"a {sum(sec.length for sec in sections):g} m string; at most "
                              f"{MAX_ELEMENTS} (a body each)")
    return element_length


def _plausible(key: str, value: float, limits: str) -> None:
    lo, hi, unit = PLAUSIBLE[limits]
    if not lo <= value <= hi:
        raise StringSpecError(
            f"{key} = {value:g} {unit} is outside the plausible range [{lo:g}, {hi:g}] {unit}")


def _mapping(key: str, value: Any, known: Sequence[str]) -> Mapping:
    if not isinstance(value, Mapping):
        raise StringSpecError(f"{key} must be a mapping, got {type(value).__name__}")
    unknown = sorted(set(value) - set(known))
    if unknown:
        raise StringSpecError(f"{key}: unknown key(s) {unknown}; known: {sorted(known)}")
    return value


def spec_from_dict(data: Any, source: str = "string") -> StringSpec:
    """Validate a string description (the YAML layout of ``strings/*.yaml``).

    Raises
    ------
    StringSpecError
        Naming the bad key, e.g. ``sections[1].inner_diameter``.
    """
    top = (_mapping(source, data,
                    ("name", "description", "top_drive", "sections", "bit", "element_length",
                     "damping", "bit_rock", "survey", "side_friction")))
    for key in ("name", "top_drive", "sections", "bit", "element_length"):
        if key not in top:
            raise StringSpecError(f"{source}: missing key {key!r}")
    td = _mapping("top_drive", top["top_drive"], ("inertia", "viscous_damping"))
    if "inertia" not in td:
        raise StringSpecError("top_drive: missing key 'inertia'")
    if not isinstance(top["sections"], list) or not top["sections"]:
        raise StringSpecError("sections must be a non-empty list, top to bottom")
    sections = []
    for i, raw in enumerate(top["sections"]):
        key = f"sections[{i}]"
        s = _mapping(key, raw, ("kind", "length", "outer_diameter", "inner_diameter",
                                "shear_modulus", "density", "tool_joint_factor"))
        for k in ("kind", "length", "outer_diameter", "inner_diameter"):
            if k not in s:
                raise StringSpecError(f"{key}: missing key {k!r}")
        if s["kind"] not in SECTION_KINDS:
            raise StringSpecError(f"{key}.kind must be one of {SECTION_KINDS}, got {s['kind']!r}")
        vals = {k: _positive(f"{key}.{k}", s[k], allow_zero=(k == "inner_diameter"), limits=k)
                for k in s if k != "kind"}
        if vals["inner_diameter"] >= vals["outer_diameter"]:
            raise StringSpecError(f"{key}.inner_diameter ({vals['inner_diameter']} m) must be "
                                  f"below outer_diameter ({vals['outer_diameter']} m)")
        _plausible(f"{key} wall thickness", (vals["outer_diameter"] - vals["inner_diameter"]) / 2,
                   "wall_thickness")
        sections.append(Section(kind=s["kind"], **vals))
    bit = _mapping("bit", top["bit"], ("radius", "inertia"))
    if "radius" not in bit:
        raise StringSpecError("bit: missing key 'radius'")
    damping = _mapping("damping", top.get("damping", {}), ("ratio", "rate"))
    if len(damping) > 1:
        raise StringSpecError("damping: give ratio or rate, not both")
    ratio = _positive("damping.ratio", damping.get("ratio", 0.0), allow_zero=True,
                      limits="damping.ratio")
    rate = _positive("damping.rate", damping.get("rate", 0.0), allow_zero=True,
                     limits="damping.rate")
    rock = _mapping("bit_rock", top.get("bit_rock", {}),
                    [f.name for f in BitRock.__dataclass_fields__.values()])
    rock_vals = {k: _positive(f"bit_rock.{k}", v, allow_zero=k in (
        "weight_on_bit", "bit_viscous_damping", "coulomb_friction_coefficient"),
                              limits=f"bit_rock.{k}")
                 for k, v in rock.items()}
    name = top["name"]
    if not isinstance(name, str) or not name:
        raise StringSpecError(f"name must be a non-empty string, got {name!r}")
    survey = _survey(top.get("survey", []))
    length = sum(sec.length for sec in sections)
    if survey and survey[-1][0] < length - 1e-6:
        raise StringSpecError(f"survey ends at {survey[-1][0]:g} m measured depth, above the bit "
                              f"at {length:g} m: it must reach the bit")
    side = None
    if "side_friction" in top:
        raw = _mapping("side_friction", top["side_friction"],
                       [f.name for f in SideFriction.__dataclass_fields__.values()])
        side = SideFriction(**{k: _positive(f"side_friction.{k}", v,
                                            allow_zero=k != "regularisation_speed"
                                            and k != "stribeck_speed", limits=f"side_friction.{k}")
                               for k, v in raw.items()})
        if side.kinetic_coefficient > side.static_coefficient:
            raise StringSpecError(
                "side_friction.kinetic_coefficient must not exceed static_coefficient")
        denser = [i for i, sec in enumerate(sections) if sec.density <= side.mud_density]
        if denser:
            raise StringSpecError(f"side_friction.mud_density {side.mud_density:g} kg/m^3 is not "
                                  f"below the density of sections{denser} "
                                  f"({sections[denser[0]].density:g} kg/m^3): the string would "
                                  "float")
    element_length = _element_length(top["element_length"], sections)
    return StringSpec(
        survey=survey, side_friction=side,
        name=name, top_drive_inertia=_positive("top_drive.inertia", td["inertia"],
                                               limits="top_drive.inertia"),
        top_drive_damping=_positive("top_drive.viscous_damping", td.get("viscous_damping", 0.0),
                                    True, limits="top_drive.viscous_damping"),
        sections=tuple(sections),
        bit_radius=_positive("bit.radius", bit["radius"], limits="bit.radius"),
        bit_inertia=_positive("bit.inertia", bit.get("inertia", 0.0), True, limits="bit.inertia"),
        element_length=element_length, damping_ratio=ratio, damping_rate=rate,
        bit_rock=BitRock(**rock_vals))


def _survey(raw: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(raw, list):
        raise StringSpecError(
            f"survey must be a list of [measured_depth, inclination_deg], got {raw!r}")
    out = []
    for i, st in enumerate(raw):
        if not isinstance(st, (list, tuple)) or len(st) != 2:
            raise StringSpecError(
                f"survey[{i}] must be [measured_depth, inclination_deg], got {st!r}")
        md = _positive(f"survey[{i}][0]", st[0], allow_zero=True, limits="survey.measured_depth")
        inc = _positive(f"survey[{i}][1]", st[1], allow_zero=True, limits="survey.inclination")
        if out and md <= out[-1][0]:
            raise StringSpecError(
                f"survey[{i}][0]: measured depths must increase, got {md} after {out[-1][0]}")
        out.append((md, inc))
    return tuple(out)


def load_string(source: str | Path) -> StringSpec:
    """A shipped string by name (``vertical_3km``) or a YAML file path."""
    data, path = read_yaml(source, "string", StringSpecError, STRING_DIR)
    return spec_from_dict(data, str(path))


def available_strings() -> list[str]:
    """Names of the shipped strings (``drill_plant/strings/*.yaml``)."""
    from .yaml_files import available
    return available(STRING_DIR)


def lump(spec: StringSpec) -> LumpedString:
    """Cut every section into equal elements of at most ``element_length`` and lump them."""
    k, j, depth, section_of = [], [], [0.0], []
    for s in spec.sections:
        m = max(1, math.ceil(s.length / spec.element_length - 1e-9))
        section_of += [s] * m
        le = s.length / m
        k += [s.shear_modulus * s.polar_moment / le] * m
        j += [s.density * s.polar_moment * s.tool_joint_factor * le] * m
        depth += [depth[-1] + le * (i + 1) for i in range(m)]
    k_arr, j_el = np.array(k), np.array(j)
    inertia = np.zeros(len(k) + 1)
    inertia[:-1] += j_el / 2
    inertia[1:] += j_el / 2
    pipe_inertia = inertia.copy()
    inertia[0] += spec.top_drive_inertia
    inertia[-1] += spec.bit_inertia
    depth_arr = np.array(depth)
    own = np.zeros(len(inertia))
    own[0], own[-1] = spec.top_drive_damping, spec.bit_rock.bit_viscous_damping
    zero = np.zeros(len(inertia))
    undamped = LumpedString(spec, inertia, k_arr, np.zeros_like(k_arr), own, depth_arr, zero, zero,
                            zero)
    fluid = spec.damping_rate * pipe_inertia
    if spec.damping_ratio > 0:
        from .torsional_modes import natural_frequencies  # it builds on LumpedString
        omega1 = 2 * math.pi * natural_frequencies(undamped, "fixed", 1)[0]
        fluid = 2 * spec.damping_ratio * omega1 * pipe_inertia
    kinetic, excess = _side_friction(spec, depth_arr, section_of)
    return LumpedString(spec, inertia, k_arr, np.zeros_like(k_arr), own + fluid, depth_arr, fluid,
                        kinetic, excess)


def _side_friction(spec: StringSpec, depth: np.ndarray,
                   section_of: Sequence[Section]) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and static-excess side friction torque of every node [N m] (module docstring)."""
    n = len(depth)
    kinetic, static = np.zeros(n), np.zeros(n)
    sf = spec.side_friction
    if sf is None or not spec.survey:
        return kinetic, static
    weight = np.array([GRAVITY * math.pi * (s.outer_diameter ** 2 - s.inner_diameter ** 2) / 4
                       * (s.density - sf.mud_density) * s.tool_joint_factor for s in section_of])
    loads = soft_string_loads(depth, spec.inclination, weight, spec.bit_rock.weight_on_bit)
    for e, s in enumerate(section_of):
        # [N m] per unit mu
        rub = loads.normal_force[e] * (depth[e + 1] - depth[e]) * s.outer_diameter / 2
        for node in (e, e + 1):
            kinetic[node] += 0.5 * sf.kinetic_coefficient * rub
            static[node] += 0.5 * sf.static_coefficient * rub
    kinetic[0] = kinetic[-1] = static[0] = static[-1] = 0.0
    return kinetic, static - kinetic
