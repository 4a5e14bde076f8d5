"""Model inputs of each law from the string it drives (drill_controller.model_inputs)."""
import math

import pytest

from drill_controller.base import ConfigError
from drill_controller.industrial import LIU_PIPE_IMPEDANCE
from drill_controller.model_inputs import model_inputs, string_quantities, with_model_inputs
from drill_controller.registry import make_law
from drill_plant.parameters import load_parameters


def test_on_the_paper_string_the_rule_gives_table_1():
    liu = load_parameters("liu")
    est = model_inputs("smc3", liu)["estimates"]
    assert (est["table_inertia"], est["pipe_stiffness"], est["pipe_damping"],
            est["table_viscous_damping"]) == \
        (910.0, 700.0, 150.0, 410.0)
    assert est["bound_table_inertia"] == pytest.approx(0.2 * 910.0)
    assert model_inputs("z_torque", liu)["impedance"] == pytest.approx(LIU_PIPE_IMPEDANCE)


def test_on_a_field_string_z_is_the_pipe_impedance_and_f1_the_clamped_mode():
    from drill_plant.strings import load_string, lump
    from drill_plant.torsional_modes import natural_frequencies
    p = load_parameters("vertical_3km")
    q = string_quantities(p)
    pipe = load_string("vertical_3km").sections[0]
    # sqrt(k_e J_e) = I_p sqrt(G rho)
    assert q["impedance"] == pytest.approx(pipe.impedance, rel=1e-9)
    assert q["first_frequency"] == pytest.approx(
        natural_frequencies(lump(load_string("vertical_3km")), "fixed", 1)[0])
    soft = model_inputs("soft_torque", p)
    assert soft["top_drive_inertia"] == pytest.approx(p.table_inertia)
    stiff = model_inputs("stiff_pi", p, estimate_error=0.1)
    assert stiff["proportional_gain"] == pytest.approx(50 * 1.1 * pipe.impedance)


def test_explicit_parameters_win_over_derived_ones():
    p = load_parameters("well_a")
    params = with_model_inputs("smc3",
                               {"target_speed": 6.0, "estimates": {"table_inertia": 1234.0}}, p)
    law = make_law("smc3", params)
    assert law.target_speed == 6.0 and law.estimates.table_inertia == 1234.0
    assert law.estimates.pipe_stiffness == pytest.approx(string_quantities(p)["pipe_stiffness"])
    assert model_inputs("constant", p) == {}


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_bad_estimate_errors_are_refused(bad):
    with pytest.raises(ConfigError, match="estimate_error"):
        model_inputs("smc3", load_parameters("liu"), bad)
