"""Field-scale drill strings from pipe geometry: a YAML description -> a lumped chain -> its modes.

A string is given top drive to bit as sections of pipe (length, outer and inner
diameter, shear modulus, density, tool-joint factor). Each section is cut into
equal elements of at most ``element_length``; element ``e`` of length ``l`` has the
torsional stiffness ``G I_p / l`` and the inertia ``rho I_p l`` (``I_p`` the polar
moment of area, times the tool-joint factor for the inertia), lumped half to
each of its end nodes (lumped-mass finite elements). The nodes are the bodies:
the top node carries the top-drive inertia, the bottom node the bit's. Along-string
(fluid) damping is stiffness-proportional, ``c_e = beta k_e`` with ``beta = 2
zeta / omega_1`` (fixed top), so the first mode has the damping ratio ``zeta`` and the
short-wavelength modes of the discretisation are damped more.

Wave theory of a uniform shaft: torsional wave speed ``c = sqrt(G / rho)``,
impedance ``Z = I_p sqrt(G rho)``; fixed top and free bit: ``f_k = (2k - 1) c / 4L``.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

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
        return self.polar_moment * math.sqrt(self.shear_modulus * self.density * self.tool_joint_factor)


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
    bit_rock: BitRock = field(default_factory=BitRock)

    @property
    def length(self) -> float:
        """Measured depth of the bit [m]."""
        return float(sum(s.length for s in self.sections))

    def with_element_length(self, element_length: float) -> "StringSpec":
        return dataclasses.replace(self, element_length=_positive("element_length", element_length))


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
        Viscous damping to ground [N m s/rad] (top drive, bit).
    node_depth : ndarray, shape (N,)
        Measured depth of each node [m].
    """

    spec: StringSpec
    inertia: np.ndarray
    link_stiffness: np.ndarray
    link_damping: np.ndarray
    ground_damping: np.ndarray
    node_depth: np.ndarray

    @property
    def elements(self) -> int:
        return len(self.link_stiffness)


_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _positive(key: str, value: Any, allow_zero: bool = False) -> float:
    if isinstance(value, str) and _FLOAT.match(value.strip()):
        value = float(value)  # PyYAML (YAML 1.1) reads 79.3e9 as a string; YAML 1.2 and users mean a number
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0 or (value == 0 and not allow_zero):
        raise StringSpecError(f"{key} must be a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    return float(value)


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
    top = _mapping(source, data, ("name", "description", "top_drive", "sections", "bit", "element_length",
                                  "damping", "bit_rock"))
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
        s = _mapping(key, raw, ("kind", "length", "outer_diameter", "inner_diameter", "shear_modulus",
                                "density", "tool_joint_factor"))
        for k in ("kind", "length", "outer_diameter", "inner_diameter"):
            if k not in s:
                raise StringSpecError(f"{key}: missing key {k!r}")
        if s["kind"] not in SECTION_KINDS:
            raise StringSpecError(f"{key}.kind must be one of {SECTION_KINDS}, got {s['kind']!r}")
        vals = {k: _positive(f"{key}.{k}", s[k], allow_zero=(k == "inner_diameter"))
                for k in s if k != "kind"}
        if vals["inner_diameter"] >= vals["outer_diameter"]:
            raise StringSpecError(f"{key}.inner_diameter ({vals['inner_diameter']}) must be below "
                                  f"outer_diameter ({vals['outer_diameter']})")
        if vals.get("tool_joint_factor", 1.0) < 1.0:
            raise StringSpecError(f"{key}.tool_joint_factor must be >= 1, got {vals['tool_joint_factor']}")
        sections.append(Section(kind=s["kind"], **vals))
    bit = _mapping("bit", top["bit"], ("radius", "inertia"))
    if "radius" not in bit:
        raise StringSpecError("bit: missing key 'radius'")
    damping = _mapping("damping", top.get("damping", {}), ("ratio",))
    ratio = _positive("damping.ratio", damping.get("ratio", 0.0), allow_zero=True)
    if ratio >= 1:
        raise StringSpecError(f"damping.ratio must be below 1, got {ratio}")
    rock = _mapping("bit_rock", top.get("bit_rock", {}), [f.name for f in BitRock.__dataclass_fields__.values()])
    rock_vals = {k: _positive(f"bit_rock.{k}", v, allow_zero=k in ("weight_on_bit", "bit_viscous_damping",
                                                                   "coulomb_friction_coefficient"))
                 for k, v in rock.items()}
    name = top["name"]
    if not isinstance(name, str) or not name:
        raise StringSpecError(f"name must be a non-empty string, got {name!r}")
    return StringSpec(
        name=name, top_drive_inertia=_positive("top_drive.inertia", td["inertia"]),
        top_drive_damping=_positive("top_drive.viscous_damping", td.get("viscous_damping", 0.0), True),
        sections=tuple(sections), bit_radius=_positive("bit.radius", bit["radius"]),
        bit_inertia=_positive("bit.inertia", bit.get("inertia", 0.0), True),
        element_length=_positive("element_length", top["element_length"]), damping_ratio=ratio,
        bit_rock=BitRock(**rock_vals))


def load_string(source: str | Path) -> StringSpec:
    """A shipped string by name (``vertical_3km``) or a YAML file path."""
    data, path = read_yaml(source, "string", StringSpecError, STRING_DIR)
    return spec_from_dict(data, str(path))


def available_strings() -> list[str]:
    from .yaml_files import available
    return available(STRING_DIR)


def lump(spec: StringSpec) -> LumpedString:
    """Cut every section into equal elements of at most ``element_length`` and lump them."""
    k, j, depth = [], [], [0.0]
    for s in spec.sections:
        m = max(1, math.ceil(s.length / spec.element_length - 1e-9))
        le = s.length / m
        k += [s.shear_modulus * s.polar_moment / le] * m
        j += [s.density * s.polar_moment * s.tool_joint_factor * le] * m
        depth += [depth[-1] + le * (i + 1) for i in range(m)]
    k_arr, j_el = np.array(k), np.array(j)
    inertia = np.zeros(len(k) + 1)
    inertia[:-1] += j_el / 2
    inertia[1:] += j_el / 2
    inertia[0] += spec.top_drive_inertia
    inertia[-1] += spec.bit_inertia
    ground = np.zeros(len(inertia))
    ground[0], ground[-1] = spec.top_drive_damping, spec.bit_rock.bit_viscous_damping
    undamped = LumpedString(spec, inertia, k_arr, np.zeros_like(k_arr), ground, np.array(depth))
    c = np.zeros_like(k_arr)
    if spec.damping_ratio > 0:
        omega1 = 2 * math.pi * natural_frequencies(undamped, "fixed", 1)[0]
        c = 2 * spec.damping_ratio / omega1 * k_arr
    return LumpedString(spec, inertia, k_arr, c, ground, np.array(depth))


def natural_frequencies(chain: LumpedString, top: str = "fixed", count: int | None = None,
                        vectors: bool = False):
    """Undamped natural frequencies [Hz], ascending, of the chain with a fixed or free top.

    ``top="fixed"``: the top node is clamped (a stiff speed-controlled drive); ``"free"``: it
    moves with the top-drive inertia, and the rigid-body mode (0 Hz) is left out. With
    ``vectors``, also the mode shapes (angles of all N nodes, the largest scaled to 1).
    """
    from scipy.linalg import eigh_tridiagonal
    if top not in ("fixed", "free"):
        raise ValueError(f"top must be 'fixed' or 'free', got {top!r}")
    k, j = chain.link_stiffness, chain.inertia
    diag = np.zeros(len(j))
    diag[:-1] += k
    diag[1:] += k
    first = 1 if top == "fixed" else 0
    d, e, m = diag[first:], -k[first:], j[first:]
    # M^-1/2 K M^-1/2: symmetric tridiagonal, eigenvalues omega^2
    s = 1.0 / np.sqrt(m)
    d_s, e_s = d * s * s, e * s[:-1] * s[1:]
    n = len(d_s)
    skip = 0 if top == "fixed" else 1
    hi = n - 1 if count is None else min(n - 1, count - 1 + skip)
    w2, v = eigh_tridiagonal(d_s, e_s, select="i", select_range=(0, hi))
    w2, v = w2[skip:], v[:, skip:]
    freqs = np.sqrt(np.maximum(w2, 0.0)) / (2 * math.pi)
    if not vectors:
        return freqs
    shapes = v * s[:, None]
    if first:
        shapes = np.vstack([np.zeros((1, shapes.shape[1])), shapes])
    shapes /= np.abs(shapes).max(axis=0)
    return freqs, shapes


def two_section_frequencies(upper: Section, lower: Section, count: int = 2) -> np.ndarray:
    """Exact first frequencies [Hz] of two shafts in series, fixed top, free bottom.

    With ``a_i = omega L_i / c_i``: ``Z_lower tan(a_upper) tan(a_lower) = Z_upper``
    (angle and torque continuous at the joint; uniform case: ``a_1 + a_2 = pi/2``).
    """
    from scipy.optimize import brentq

    def g(omega):
        a1, a2 = omega * upper.length / upper.wave_speed, omega * lower.length / lower.wave_speed
        # the form without poles: Z_l sin a1 sin a2 - Z_u cos a1 cos a2
        return lower.impedance * np.sin(a1) * np.sin(a2) - upper.impedance * np.cos(a1) * np.cos(a2)

    grid = np.linspace(1e-6, 2 * math.pi * 10.0, 200001)
    vals = g(grid)
    roots = [brentq(lambda w: float(g(w)), grid[i], grid[i + 1], xtol=1e-12)
             for i in np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[:count]]
    return np.array(roots) / (2 * math.pi)
