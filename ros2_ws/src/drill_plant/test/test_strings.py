import math

import numpy as np
import pytest

from drill_plant.strings import (Section, StringSpecError, available_strings, load_string, lump,
                                 natural_frequencies, spec_from_dict, two_section_frequencies)

PIPE = {"kind": "drill_pipe", "outer_diameter": 0.127, "inner_diameter": 0.1086}
COLLAR = {"kind": "collar", "length": 200.0, "outer_diameter": 0.1715, "inner_diameter": 0.0714}


def _spec(sections, element_length=10.0, **extra):
    return spec_from_dict({"name": "t", "top_drive": {"inertia": 2900.0}, "sections": sections,
                           "bit": {"radius": 0.108}, "element_length": element_length, **extra})


def test_section_geometry_matches_published_pipe_values():
    s = Section("drill_pipe", 1000.0, 0.127, 0.1086, 79.3e9, 7850.0)
    assert s.wave_speed == pytest.approx(3178.35, abs=0.01)  # FIELD.md: 3,178 m/s at 79.3 GPa
    assert s.impedance == pytest.approx(296, abs=1.0)  # FIELD.md: Z ~ 296 N m s for 5" pipe
    assert Section("drill_pipe", 1.0, 0.127, 0.1086, 61e9, 7850.0).wave_speed == pytest.approx(2788, abs=1)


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
    errors = [abs(natural_frequencies(lump(spec.with_element_length(el)), "fixed", 2)[1] / (3 * c / 12000.0) - 1)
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
    np.testing.assert_allclose(two_section_frequencies(a, b, 2), np.array([1, 3]) * a.wave_speed / 8000.0,
                               rtol=1e-9)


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
    total = spec.top_drive_inertia + sum(s.density * s.polar_moment * s.length for s in spec.sections)
    assert chain.inertia.sum() == pytest.approx(total, rel=1e-12)
    assert chain.elements == 300 and chain.node_depth[-1] == pytest.approx(3000.0)
    assert np.all(np.diff(chain.node_depth) <= spec.element_length + 1e-9)


def test_damping_ratio_is_the_first_modes():
    spec = load_string("vertical_3km")
    chain = lump(spec)
    omega1 = 2 * math.pi * natural_frequencies(chain, "fixed", 1)[0]
    # stiffness-proportional damping: zeta_1 = beta omega_1 / 2
    beta = chain.link_damping[0] / chain.link_stiffness[0]
    assert beta * omega1 / 2 == pytest.approx(spec.damping_ratio, rel=1e-9)


def test_shipped_strings_load():
    assert {"vertical_3km", "well_a"} <= set(available_strings())
    well = load_string("well_a")
    assert well.length == pytest.approx(2500.0) and well.sections[1].kind == "collar"


@pytest.mark.parametrize("change,match", [
    (lambda d: d.pop("bit"), "missing key 'bit'"),
    (lambda d: d["sections"][0].update(inner_diameter=0.2), r"sections\[0\].inner_diameter .* must be below"),
    (lambda d: d["sections"][0].update(length=-1.0), r"sections\[0\].length must be"),
    (lambda d: d["sections"][0].update(kind="casing"), r"sections\[0\].kind must be one of"),
    (lambda d: d["sections"][0].update(colour="red"), r"sections\[0\]: unknown key"),
    (lambda d: d.update(damping={"ratio": 1.5}), "damping.ratio must be below 1"),
    (lambda d: d.update(sections=[]), "sections must be a non-empty list"),
    (lambda d: d["top_drive"].update(inertia="heavy"), "top_drive.inertia must be a finite number"),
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
    f.write_text("name: s\ntop_drive: {inertia: 2900}\nsections:\n  - {kind: drill_pipe, length: 1000, "
                 "outer_diameter: 0.127, inner_diameter: 0.1086, shear_modulus: 79.3e9}\nbit: {radius: 0.108}\n"
                 "element_length: 10\n")
    assert load_string(f).sections[0].shear_modulus == 79.3e9
