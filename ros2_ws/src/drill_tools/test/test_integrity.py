"""Unit tests of drill_tools.integrity: what counts as a complete record."""
import pytest

from drill_tools.integrity import RecordIntegrity

GID_A, GID_B = b"a" * 16, b"b" * 16


def complete_run(n=10, answer=True):
    r = RecordIntegrity()
    for k in range(n):
        r.publication("/drill/state", GID_A, k + 1)
        r.state(k, "smc3", 0)
        if answer:
            r.publication("/drill/torque_cmd", GID_B, k + 1)
            r.command(k, "smc3")
    r.run_status(2, n - 1, n, "duration reached")
    return r


def test_a_complete_run_is_complete():
    v = complete_run().verdict(every_state_answered=True)
    assert (v["complete"] and v["problems"] == [] and v["states_expected"] == 10
            and v["states_recorded"] == 10)


@pytest.mark.parametrize("gap_at", [1, 5, 9])
def test_a_publication_gap_is_counted_per_writer(gap_at):
    r = RecordIntegrity()
    seqs = [s for s in range(1, 11) if s != gap_at + 1]
    lost = [r.publication("/clock", GID_A, s) for s in seqs]
    # a lost last message shows only in the tail check
    assert sum(lost) == (1 if gap_at < 9 else 0)
    assert r.publication("/clock", GID_B, 1) == 0  # another writer starts its own count


def test_missing_tail_and_head_are_problems():
    r = RecordIntegrity()
    for k in range(3, 8):
        r.state(k, "smc3", 0)
        r.command(k, "smc3")
    r.run_status(2, 9, 10, "done")
    v = r.verdict()
    assert not v["complete"] and v["tail_missing"] == 2
    assert any("joined late" in p for p in v["problems"]) and any("last 2 states" in p
                                                                  for p in v["problems"])


def test_state_gap_is_a_problem():
    r = complete_run()
    r.state(12, "smc3", 0)
    assert r.verdict()["state_gaps"] == 2 and not r.verdict()["complete"]


def test_a_missing_answer_counts_only_in_lockstep_and_not_after_a_timeout():
    r = RecordIntegrity()
    for k in range(5):
        r.state(k, "smc3", 1 if k == 3 else 0)  # state 3 says: the answer to 2 timed out
        if k not in (2, 4):
            r.command(k, "smc3")
    r.run_status(2, 4, 5, "duration reached (last state unanswered)")
    assert r.verdict(every_state_answered=True)["complete"]
    r2 = complete_run(answer=False)
    assert r2.verdict(every_state_answered=False)["complete"]
    assert r2.verdict(every_state_answered=False)["states_unanswered"] == 10
    assert not r2.verdict(every_state_answered=True)["complete"]


def test_an_answer_recorded_before_its_state_counts():
    r = RecordIntegrity()
    r.command(0, "smc3")
    r.state(0, "smc3", 0)
    r.run_status(2, 0, 1, "done")
    assert r.verdict(every_state_answered=True)["complete"]


def test_run_finished_only_with_a_final_status():
    r = RecordIntegrity()
    assert not r.run_finished
    r.run_status(1, 0, 10, "")
    assert not r.run_finished
    r.run_status(3, 4, 10, "integration diverged")
    assert r.run_finished and r.verdict()["run_state"] == "failed"


def test_answered_through_follows_a_complete_run():
    assert complete_run(n=10).answered_through == 9
    assert complete_run(n=10, answer=False).answered_through == -1


def test_answered_through_waits_for_the_incoming_controller_not_the_newest_answer():
    # after a switch at state 3 the recorder has the outgoing controller's answers and the states,
    # but not yet the incoming one's (its writer matched late): the newest answer says 2, the
    # frontier says 2; once smc3's answers arrive (its durable history), the frontier jumps
    r = RecordIntegrity()
    for k in range(6):
        r.state(k, "constant" if k < 3 else "smc3", 0)
        if k < 3:
            r.command(k, "constant")
    r.command(5, "constant")  # a non-active controller's answer counts for nothing
    assert r.answered_through == 2 and r.last_command == 5
    for k in (4, 3, 5):
        r.command(k, "smc3")
    assert r.answered_through == 5


@pytest.mark.parametrize("timed_out", [0, 2, 4])
def test_answered_through_passes_a_flagged_timeout_once_the_next_state_says_so(timed_out):
    r = RecordIntegrity()
    for k in range(6):
        r.state(k, "smc3", 1 if k == timed_out + 1 else 0)
        if k != timed_out:
            r.command(k, "smc3")
        if k == timed_out:
            assert r.answered_through == k - 1  # not yet known to be a timeout
    assert r.answered_through == 5


def test_answered_through_stops_at_a_missing_state():
    r = RecordIntegrity()
    for k in (0, 1, 3, 4):
        r.state(k, "smc3", 0)
        r.command(k, "smc3")
    assert r.answered_through == 1
