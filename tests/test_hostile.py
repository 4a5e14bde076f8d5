"""Every hostile input of the study (drill_studies.hostile) is refused as docs/hostile_input.md
says."""
import pytest

from drill_studies.hostile import CASES, run_all

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """Every case's outcome, two cases at a time (each is one short process refusing its input)."""
    return run_all(CASES, tmp_path_factory.mktemp("hostile"), workers=2)


@pytest.mark.parametrize("index", range(len(CASES)), ids=[f"{c.area}: {c.attack}" for c in CASES])
def test_a_hostile_input_is_refused_in_one_line(index, outcomes):
    outcome = outcomes[index]
    assert outcome.case is CASES[index]
    assert outcome.held, f"{outcome.problems}: {outcome.output[-1500:]}"
