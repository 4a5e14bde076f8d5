"""Every hostile input of the study (drill_studies.hostile) is refused as docs/hostile_input.md says."""
import pytest

from drill_studies.hostile import CASES, run_case

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("case", CASES, ids=[f"{c.area}: {c.attack}" for c in CASES])
def test_a_hostile_input_is_refused_in_one_line(case, tmp_path):
    outcome = run_case(case, tmp_path)
    assert outcome.held, f"{outcome.problems}: {outcome.output[-1500:]}"
