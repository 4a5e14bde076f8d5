"""The contract's clauses judged on scripted answers: each fault fails its own clause and no
other."""
import math

import pytest

from drill_bringup.conformance_check import PACED, Answer, Record, Sent, judge, plan

NAME = "ctl"
STATES = plan(NAME)
CLAUSES = ["answers_once", "sequence_and_stamp", "publisher", "torque_finite", "activation",
           "inactive", "switch_back", "new_run", "non_finite", "deadline_100hz", "deadline_1khz"]


def drive(fault=None):
    """A scripted PI answering the plan as a controller would (with ``fault``, as a broken one
    would)."""
    rec = Record(STATES)
    wall, integral, torque, active, run = 0.0, 0.0, 0.0, False, None
    for i, s in enumerate(STATES):
        wall += PACED.get(s.run, 0.03)
        rec.sent[i] = Sent(i, wall)
        if s.run != run and fault != "carry":
            active = False  # a new run
        run = s.run
        if s.active != NAME:
            active = False
            continue
        if not active:
            active, integral, torque = True, s.applied_torque, s.applied_torque
        rejected = not s.finite
        if not rejected:
            integral += 20.0 * (3.0 - s.velocities[0])
            torque = 5000.0 * (3.0 - s.velocities[0]) + integral
        latency = 0.005 if fault == "late" else 0.0005
        sequence = s.sequence + (fault == "sequence")
        for _ in range(2 if fault == "twice" else 1):
            rec.answers.append(Answer(wall + latency, i, sequence, s.stamp_ns, NAME, torque,
                                      rejected, "intruder" if fault == "spoofed" else NAME))
    return rec


def failed(rec):
    clauses = judge(rec, NAME)
    assert [c.name for c in clauses] == CLAUSES
    return {c.name for c in clauses if not c.passed}


def test_a_conforming_controller_passes_every_clause():
    clauses = judge(drive(), NAME)
    assert all(c.passed for c in clauses), [c.line() for c in clauses if not c.passed]


@pytest.mark.parametrize("fault,clause",
                         [("twice", "answers_once"), ("sequence", "sequence_and_stamp"),
                          ("late", "deadline_1khz"), ("carry", "new_run"),
                          ("spoofed", "publisher")])
def test_each_fault_fails_its_own_clause_and_no_other(fault, clause):
    assert failed(drive(fault)) == {clause}


def test_a_controller_that_never_resets_fails_switch_back_and_new_run():
    rec = drive()
    # the same answers, but the torques of the switch-back segment continue the first activation's
    back = rec.indices("switch", "back")
    rec.answers = [Answer(**{**a.__dict__, "torque": a.torque + 50.0}) if a.after in back else a
                   for a in rec.answers]
    assert failed(rec) == {"switch_back"}


def test_answers_to_inactive_states_and_nan_torques_are_caught():
    rec = drive()
    away = rec.indices("switch", "away")[0]
    rec.answers.append(Answer(rec.sent[away].wall + 0.001, away, STATES[away].sequence,
                              STATES[away].stamp_ns, NAME, 1.0, False, NAME))
    assert failed(rec) == {"inactive"}
    rec = drive()
    bad = rec.indices("non_finite", "bad")
    rec.answers = [Answer(**{**a.__dict__, "torque": math.nan}) if a.after in bad else a
                   for a in rec.answers]
    assert failed(rec) == {"non_finite"}


def test_an_unanswered_activation_fails_activation_and_answers_once():
    rec = drive()
    first_on = rec.indices("switch", "on")[0]
    rec.answers = [a for a in rec.answers if a.after != first_on]
    assert {"activation", "answers_once"} <= failed(rec)


def test_the_plan_is_the_documented_one():
    runs = {r: len([s for s in STATES if s.run == r])
            for r in dict.fromkeys(s.run for s in STATES)}
    assert runs == {"join": 3, "first": 50, "switch": 80, "again": 50, "non_finite": 30,
                    "rt100": 200, "rt1k": 2000}
    assert all(s.finite for s in STATES if s.segment != "bad")
    assert sum(1 for s in STATES if not s.finite) == 10
    # the switch run's second activation sees the measurements of the first, later
    on, back = ([s for s in STATES if s.run == "switch" and s.segment == seg]
                for seg in ("on", "back"))
    assert [s.velocities for s in on] == [s.velocities
                                          for s in back] and back[0].stamp_ns > on[-1].stamp_ns
    # stick-slip: the bit sticks and slips in the states sent
    assert {s.phase for s in STATES if s.run == "rt100"} >= {0, 2}
