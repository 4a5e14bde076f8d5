import dataclasses
import math

import numpy as np
import pytest

from drill_plant.strings import (PLAUSIBLE, Section, StringSpecError, available_strings,
                                 load_string, lump, spec_from_dict)
from drill_plant.torsional_modes import natural_frequencies, two_section_frequencies

PIPE = {"kind": "drill_pipe", "outer_diameter": 0.127, "inner_diameter": 0.1086}
COLLAR = {"kind": "collar", "length": 200.0, "outer_diameter": 0.1715, "inner_diameter": 0.0714}


def _spec(sections, element_length=10.0, **extra):
    return spec_from_dict({"name": "t", "top_drive": {"inertia": 2900.0}, "sections": sections,
                           "bit": {"radius": 0.108}, "element_length": element_length, **extra})


def test_section_geometry_matches_published_pipe_values():
    s = Section("drill_pipe", 1000.0, 0.127, 0.1086, 79.3e9, 7850.0)
    assert s.wave_speed == pytest.approx(3178.35, abs=0.01)  # FIELD.md: 3,178 m/s at 79.3 GPa
    assert s.impedance == pytest.approx(296, abs=1.0)  # FIELD.md: Z ~ 296 N m s for 5" pipe
    assert Section("drill_pipe", 1.0, 0.127, 0.1086, 61e9,
                   7850.0).wave_speed == pytest.approx(2788, abs=1)


@pytest.mark.parametrize("length", [1000.0, 3000.0, 5000.0])
def test_uniform_string_fixed_top_free_bit_matches_quarter_wave_frequencies(length):
    spec = _spec([{**PIPE, "length": length}])
    c = spec.sections[0].wave_speed
    f = natural_frequencies(lump(spec), "fixed", 3)
    assert f[0] == pytest.approx(c / (4 * length), rel=0.005)
    assert f[1] == pytest.approx(3 * c / (4 * length), rel=0.01)
    assert f[2] == pytest.approx(5 * c / (4 * length), rel=0.01)


def test_lumped_frequencies_converge_at_second_order_in_element_length():
    spec = _spec([{**PIPE, "length": 3000.0}])
    c = spec.sections[0].wave_speed
    errors = [abs(natural_frequencies(lump(spec.with_element_length(el)), "fixed",
                                      2)[1] / (3 * c / 12000.0) - 1)
                                      for el in (40.0, 20.0, 10.0, 5.0)]
    assert all(a > b for a, b in zip(errors, errors[1:]))
    for a, b in zip(errors, errors[1:]):
        assert b / a == pytest.approx(0.25, abs=0.02)


@pytest.mark.parametrize("km,published", [(2, 0.265), (3, 0.195), (4, 0.155), (5, 0.130)])
def test_pipe_over_collars_matches_the_two_shaft_equation_and_published_values(km, published):
    spec = _spec([{**PIPE, "length": km * 1000.0 - 200.0}, COLLAR])
    exact = two_section_frequencies(*spec.sections, count=2)
    lumped = natural_frequencies(lump(spec), "fixed", 2)
    np.testing.assert_allclose(lumped, exact, rtol=0.01)
    assert exact[0] == pytest.approx(published, abs=0.0015)  # FIELD.md, three decimals


def test_two_shaft_equation_of_one_material_is_the_quarter_wave():
    a = Section("drill_pipe", 1200.0, 0.127, 0.1086)
    b = Section("drill_pipe", 800.0, 0.127, 0.1086)
    np.testing.assert_allclose(two_section_frequencies(a, b, 2),
                               np.array([1, 3]) * a.wave_speed / 8000.0, rtol=1e-9)


def test_free_top_leaves_out_the_rigid_mode_and_sits_above_the_fixed_top():
    chain = lump(load_string("vertical_3km"))
    fixed = natural_frequencies(chain, "fixed", 3)
    free = natural_frequencies(chain, "free", 3)
    assert free[0] > fixed[0] > 0 and np.all(np.diff(free) > 0)
    # a heavy top drive is almost a clamp: the first mode moves by a few percent only
    assert free[0] / fixed[0] - 1 < 0.1


def test_lumping_conserves_the_string_inertia_and_places_nodes():
    spec = load_string("vertical_3km")
    chain = lump(spec)
    total = spec.top_drive_inertia + sum(s.density * s.polar_moment * s.length
                                         for s in spec.sections)
    assert chain.inertia.sum() == pytest.approx(total, rel=1e-12)
    assert chain.elements == 300 and chain.node_depth[-1] == pytest.approx(3000.0)
    assert np.all(np.diff(chain.node_depth) <= spec.element_length + 1e-9)


@pytest.mark.parametrize("ratio", [0.01, 0.02, 0.05])
def test_fluid_damping_gives_the_first_mode_its_ratio_and_higher_modes_less(ratio):
    spec = dataclasses.replace(load_string("vertical_3km"), damping_ratio=ratio,
                               element_length=50.0)
    chain = lump(spec)
    # the damped eigenvalues of the clamped-top chain: lambda = -zeta w +- i w sqrt(1 - zeta^2)
    j, c = chain.inertia[1:], chain.ground_damping[1:]
    k = np.diag(np.r_[chain.link_stiffness[:-1] + chain.link_stiffness[1:],
                      chain.link_stiffness[-1]])
    k -= np.diag(chain.link_stiffness[1:], 1) + np.diag(chain.link_stiffness[1:], -1)
    n = len(j)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-k / j[:, None], -np.diag(c / j)]])
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    zeta = -lam.real / np.abs(lam)
    omega = np.abs(lam)
    assert zeta[0] == pytest.approx(ratio, rel=1e-6)
    # mass-proportional: zeta_k = zeta_1 omega_1 / omega_k (mud drag, not stiff for the step)
    np.testing.assert_allclose(zeta[1:4], ratio * omega[0] / omega[1:4], rtol=1e-6)
    assert np.all(chain.link_damping == 0.0)
    assert chain.ground_damping[0] - chain.fluid_damping[0] == pytest.approx(
        spec.top_drive_damping)


def test_shipped_strings_load():
    assert {"vertical_3km", "well_a"} <= set(available_strings())
    well = load_string("well_a")
    assert well.length == pytest.approx(2500.0) and well.sections[1].kind == "collar"


@pytest.mark.parametrize("change,match", [
    (lambda d: d.pop("bit"), "missing key 'bit'"),
    (lambda d: d["sections"][0].update(inner_diameter=0.2),
     r"sections\[0\].inner_diameter .* must be below"),
    (lambda d: d["sections"][0].update(length=-1.0), r"sections\[0\].length must be"),
    (lambda d: d["sections"][0].update(kind="casing"), r"sections\[0\].kind must be one of"),
    (lambda d: d["sections"][0].update(colour="red"), r"sections\[0\]: unknown key"),
    (lambda d: d.update(damping={"ratio": 1.5}),
     r"damping.ratio = 1.5 - is outside the plausible range \[0, 0.99\]"),
    (lambda d: d.update(sections=[]), "sections must be a non-empty list"),
    (lambda d: d["top_drive"].update(inertia="heavy"),
     "top_drive.inertia must be a finite number"),
    (lambda d: d.update(bit_rock={"mu": 0.3}), "bit_rock: unknown key"),
])
def test_bad_specs_name_the_key(change, match):
    d = {"name": "t", "top_drive": {"inertia": 2900.0}, "sections": [{**PIPE, "length": 100.0}],
         "bit": {"radius": 0.108}, "element_length": 10.0}
    change(d)
    with pytest.raises(StringSpecError, match=match):
        spec_from_dict(d)


def test_yaml_exponents_without_a_dot_are_numbers(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("name: s\ntop_drive: {inertia: 2900}\nsections:\n  - {kind: drill_pipe, length: "
                 "1000, outer_diameter: 0.127, inner_diameter: 0.1086, shear_modulus: "
                 "79.3e9}\nbit: {radius: 0.108}\nelement_length: 10\n")
    assert load_string(f).sections[0].shear_modulus == 79.3e9


# -- field strings as presets ---------------------------------------------------------------------
def test_a_string_is_a_preset_with_its_chain_derived():
    from drill_plant.parameters import available_presets, load_parameters
    from drill_plant.model import DrillStringModel
    assert {"liu", "vertical_3km", "well_a"} <= set(available_presets())
    p = load_parameters("vertical_3km", weight_on_bit=80e3)
    chain = lump(load_string("vertical_3km"))
    assert p.string == "vertical_3km" and p.n_pipes == len(chain.inertia) - 3
    assert p.table_inertia == pytest.approx(chain.inertia[0]) and p.weight_on_bit == 80e3
    m = DrillStringModel.from_parameters(p)
    np.testing.assert_allclose(m.inertia, chain.inertia)
    np.testing.assert_allclose(m.link_stiffness, chain.link_stiffness)
    assert m.reaction_torque(np.r_[np.zeros(m.n_bodies - 1), -1.0], np.zeros(m.n_bodies)) == \
        pytest.approx(chain.link_stiffness[-1])
    # a parameter set written out and read back (scenario -> plant) is the same string
    again = type(p).from_dict(p.to_dict())
    assert again == p


def test_string_presets_refuse_chain_overrides_and_name_the_field():
    from drill_plant.parameters import ParameterError, load_parameters
    with pytest.raises(ParameterError, match=r"table_inertia.*pipe geometry"):
        load_parameters("well_a", table_inertia=3000.0)
    p = load_parameters("well_a")
    with pytest.raises(ParameterError, match=r"collar_bit_stiffness = 1\.0 does not match"):
        p.replace(collar_bit_stiffness=1.0)
    with pytest.raises(ParameterError, match="unknown string"):
        p.replace(string="nosuch")


def test_element_length_changes_the_lumping(tmp_path):
    from drill_plant.parameters import load_parameters
    coarse = load_parameters("vertical_3km", element_length=50.0)
    assert coarse.n_pipes == 60 - 3 + 1 and coarse.element_length == 50.0


def test_tension_lifts_a_build_and_presses_a_drop():
    """In a build the tension pulls the pipe towards the high side against its weight; in a drop it
    adds."""
    from drill_plant.torque_drag import soft_string_loads
    depth = np.linspace(0.0, 1000.0, 101)
    w = np.full(100, 300.0)
    build = soft_string_loads(depth, lambda d: np.radians(30.0 + 0.03 * np.asarray(d)), w, 0.0)
    drop = soft_string_loads(depth, lambda d: np.radians(60.0 - 0.03 * np.asarray(d)), w, 0.0)
    hold = soft_string_loads(depth, lambda d: np.full_like(np.asarray(d, dtype=float),
                                                           math.radians(45.0)), w, 0.0)
    inclination = np.radians(30.0 + 0.03 * (depth[1:] - 5.0))
    assert build.tension[0] == pytest.approx(np.sum(300.0 * 10.0 * np.cos(inclination))
                                             - 0.5 * 300.0 * 10.0 * math.cos(math.radians(30.15)),
                                             rel=1e-9)
    np.testing.assert_allclose(hold.normal_force, 300.0 * math.sin(math.radians(45.0)), rtol=1e-12)
    kappa = math.radians(0.03)
    np.testing.assert_allclose(build.normal_force, np.abs(build.tension * kappa - 300.0 * np.sin(
        np.radians(30.0 + 0.03 * (depth[:-1] + 5.0)))), rtol=1e-12)
    np.testing.assert_allclose(drop.normal_force, drop.tension * kappa + 300.0 * np.sin(
        np.radians(60.0 - 0.03 * (depth[:-1] + 5.0))), rtol=1e-12)
    # WOB puts the bottom in compression: less tension, so more normal force in the build
    loaded = soft_string_loads(depth, lambda d: np.radians(30.0 + 0.03 * np.asarray(d)), w, 50e3)
    np.testing.assert_allclose(loaded.tension, build.tension - 50e3, rtol=1e-12)


@pytest.mark.parametrize("bad, message", [
    ([[0.0, 0.0], [10.0, 200.0]], r"survey\[1\]\[1\]"),
    ([[0.0, 0.0], [0.0, 10.0]], "must increase"),
    ("vertical", "survey must be a list"),
])
def test_bad_surveys_name_the_station(bad, message):
    data = {"name": "x", "top_drive": {"inertia": 1.0}, "bit": {"radius": 0.1},
            "element_length": 10.0, "sections": [{**PIPE, "length": 100.0}], "survey": bad}
    with pytest.raises(StringSpecError, match=message):
        spec_from_dict(data)


def test_a_new_element_length_lumps_the_string_again_and_keeps_the_rest():
    from drill_plant.parameters import load_parameters
    p = load_parameters("well_a", weight_on_bit=80e3)
    coarse = p.replace(element_length=50.0)
    assert coarse.n_pipes == lump(load_string("well_a").with_element_length(50.0)).elements + 1 - 3
    assert coarse.weight_on_bit == 80e3 and coarse.string == "well_a"
    back = coarse.replace(element_length=10.0)  # the file's own length
    assert back.to_dict() == {**p.to_dict(), "element_length": 10.0}


@pytest.mark.parametrize("change, match", [
    (lambda d: d["sections"][0].update(outer_diameter=5.0, inner_diameter=4.276),
     r"sections\[0\].outer_diameter = 5 m is outside the plausible range \[0.02, 1\] m"),
    (lambda d: d["sections"][0].update(inner_diameter=0.1265),
     r"sections\[0\] wall thickness = 0.00025 m is outside the plausible range \[0.002, 0.5\] m"),
    (lambda d: d["sections"][0].update(shear_modulus=1.0), r"shear_modulus = 1 Pa is outside"),
    (lambda d: d["sections"][0].update(density=100.0), r"density = 100 kg/m\^3 is outside"),
    (lambda d: d["sections"][0].update(tool_joint_factor=1e12),
     r"tool_joint_factor = 1e\+12 - is outside"),
    (lambda d: d["bit"].update(radius=1000.0), r"bit.radius = 1000 m is outside"),
    (lambda d: d.update(element_length=1e-6), r"element_length = 1e-06 m is outside"),
    (lambda d: d.update(element_length=1.0, sections=[{**PIPE, "length": 5000.0}]),
     r"element_length 1 m makes 5000 elements of a 5000 m string; at most 2000"),
    (lambda d: d.update(bit_rock={"friction_decay_rate": 3.0}),
     r"friction_decay_rate = 3 - is outside .* \[0.01, 1\]"),
    (lambda d: d.update(bit_rock={"weight_on_bit": 1e300}),
     r"weight_on_bit = 1e\+300 N is outside"),
    (lambda d: d.update(survey=[[0.0, 0.0], [50.0, 10.0]]),
     r"survey ends at 50 m measured depth, above the bit at 100 m: it must reach the bit"),
    (lambda d: d.update(side_friction={"mud_density": 2400.0},
                        sections=[{**PIPE, "length": 100.0, "density": 2300.0}]),
                        r"mud_density 2400 kg/m\^3 is not below the density of sections\[0\]"),
])
def test_implausible_inputs_are_refused_with_their_unit(change, match):
    d = {"name": "t", "top_drive": {"inertia": 2900.0}, "sections": [{**PIPE, "length": 100.0}],
         "bit": {"radius": 0.108}, "element_length": 10.0}
    change(d)
    with pytest.raises(StringSpecError, match=match):
        spec_from_dict(d)


def test_string_files_read_numbers_as_every_yaml_file_does(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("name: t\ntop_drive: {inertia: 2900.0}\nbit: {radius: 0.108}\nelement_length: "
                 "10.0\nsections:\n  - {kind: drill_pipe, length: 100.0, outer_diameter: 0.127, "
                 "inner_diameter: 0.1086, shear_modulus: 79.3e9, density: 7850.0}\n")
    assert load_string(f).sections[0].shear_modulus == 79.3e9


def test_the_documented_ranges_are_the_validated_ones():
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[4] / "docs" / "string_files.md").read_text()
    rows = {}
    for line in doc.splitlines():
        cells = [c.strip().strip("`") for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0] in PLAUSIBLE:
            rows[cells[0]] = (float(cells[1]), float(cells[2]), cells[3])
    assert rows == PLAUSIBLE


def test_damping_as_a_rate_is_alpha_directly():
    """``damping.rate`` (DrillPyze's k_t) damps every node to ground with rate x its pipe inertia;
    giving both a ratio and a rate is refused."""
    base = {"name": "x", "top_drive": {"inertia": 500.0}, "bit": {"radius": 0.1},
            "element_length": 10.0, "sections": [{**PIPE, "length": 100.0}]}
    chain = lump(spec_from_dict({**base, "damping": {"rate": 0.1}}))
    bare = lump(spec_from_dict(base))
    pipe_inertia = bare.inertia.copy()
    pipe_inertia[0] -= 500.0
    np.testing.assert_allclose(chain.fluid_damping, 0.1 * pipe_inertia, rtol=1e-12)
    with pytest.raises(StringSpecError, match="ratio or rate"):
        spec_from_dict({**base, "damping": {"rate": 0.1, "ratio": 0.02}})
    with pytest.raises(StringSpecError, match=r"damping.rate = 50 1/s is outside"):
        spec_from_dict({**base, "damping": {"rate": 50.0}})


def test_wall_friction_turns_kinetic_over_the_peers_speed_by_default():
    from drill_plant.strings import SideFriction
    assert SideFriction().stribeck_speed == 1.0
    assert load_string("drillpyze_well_a").side_friction.stribeck_speed == 1.0
