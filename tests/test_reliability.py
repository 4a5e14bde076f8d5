"""Integration: every attack and fault of docs/reliability.md, against the real nodes.

Each attack (drill_bringup.reliability) starts the nodes as processes, attacks them
and judges what a user sees: exit codes, the bag and its integrity verdict, the
plant's counters and logs. ``ros2 run drill_bringup reliability`` runs the same
functions to write the doc.
"""
import pytest

from drill_bringup.reliability import ATTACKS, run_attack

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("name", list(ATTACKS))
def test_attack_is_handled_as_required(name, tmp_path):
    outcome = run_attack(name, tmp_path)
    assert outcome.ok, f"{outcome.attack}: required {outcome.expected}; observed {outcome.observed}"
