"""Integration: every attack and fault of docs/reliability.md, against the real nodes.

Each attack (drill_studies.reliability) starts the nodes as processes, attacks them
and judges what a user sees: exit codes, the bag and its integrity verdict, the
plant's counters and logs. ``ros2 run drill_studies reliability`` runs the same
functions to write the doc.
"""
import pytest

from drill_studies.reliability import ATTACKS, lossy_link, netns_unavailable, run_attack

pytestmark = pytest.mark.ros


# the 1 kHz lockstep record is also tests/test_recording.py's 1 kHz test: here only in make
# test-all
@pytest.mark.parametrize("name",
                         [pytest.param(n, marks=pytest.mark.slow) if n == "lockstep_1khz_complete"
                          else n for n in ATTACKS if n != "lossy_link"])
def test_attack_is_handled_as_required(name, tmp_path):
    outcome = run_attack(name, tmp_path)
    assert outcome.ok, (
        f"{outcome.attack}: required {outcome.expected}; observed {outcome.observed}")


# a study: six runs through a network namespace with a lossy link (make test-all)
@pytest.mark.slow
def test_lockstep_over_a_lossy_link_is_bit_identical_and_realtime_reports_its_losses(tmp_path):
    why = netns_unavailable()
    if why:
        pytest.skip(f"lossy-link study needs a network namespace and iptables: {why}")
    outcome = lossy_link(tmp_path, probabilities=(0.05,), modes=("lockstep", "realtime"))
    assert outcome.ok, outcome.observed
    lossy = [r for r in outcome.details["rows"] if r["loss"] > 0]
    assert all(r["dropped_packets"] > 0 for r in lossy), "the loss must be real"
    # the samples themselves cross the lossy loopback (no shared memory): several datagrams a step
    assert all(r["udp_datagrams"] >= 2 * r["states_expected"] for r in outcome.details["rows"])
    assert all(r["identical_to_clean"] and r["complete"] for r in lossy if r["mode"] == "lockstep")
