"""The plant node's ROS-free parts: configuration, recorder gate, command guard, answer deadline,
switching."""
from types import SimpleNamespace as NS

import pytest

from drill_plant.command_guard import (CommandGuard, filtered_from_start, needs_filter,
                                        premature)
from drill_plant.node_main import ConfigurationError
from drill_plant.pacing import AnswerDeadline
from drill_plant.plant_config import PARAMETERS, build_runtime, validate
from drill_plant.recorder_gate import RecorderGate
from drill_plant.requests import switch_refusal


def _defaults(**change):
    return {**{k: p.default for k, p in PARAMETERS.items()}, **change}


def test_the_default_configuration_builds_the_papers_plant():
    p = _defaults()
    validate(p)
    rt = build_runtime(p)
    assert rt.control_period == 0.01 and rt.active_controller == "constant"
    assert (rt.model.n_bodies == rt.params.n_pipes + 3
            and rt.weight_on_bit == rt.params.weight_on_bit == 30e3)


@pytest.mark.parametrize("change, match", [
    ({"clock_mode": "fast"}, "clock_mode must be realtime or lockstep"),
    ({"publish_rate": float("nan")}, "publish_rate must be a finite number > 0"),
    ({"initial_controller": "1bad"}, "initial_controller must be a node name"),
    ({"overrun_policy": "panic"}, "overrun_policy must be one of"),
    ({"command_filter": "never"}, "command_filter must be one of auto, always"),
])
def test_validate_names_the_parameter(change, match):
    with pytest.raises(ConfigurationError, match=match):
        validate(_defaults(**change))


@pytest.mark.parametrize("change, match", [
    ({"step": 0.02}, "must not exceed the control period"),
    ({"initial_weight_on_bit": 1e300}, "above max_weight_on_bit"),
])
def test_build_runtime_refuses_contradictions(change, match):
    with pytest.raises(ConfigurationError, match=match):
        build_runtime(_defaults(**change))


def _status(last_state, answered_through, last_command=None, name="rec"):
    return NS(recorder=name, last_state_sequence=last_state,
              answered_through_sequence=answered_through, last_command_sequence=answered_through
              if last_command is None else last_command)


def test_recorder_gate_holds_a_lockstep_plant_within_its_window():
    gate = RecorderGate("rec", window=4, lockstep=True, now=0.0)
    assert (not gate.behind(0)
            and gate.behind(1)), "state 0 goes out; then the recorder must be heard"
    assert not gate.update(_status(10, 10, name="other"), 1.0) and gate.status is None
    assert gate.update(_status(3, 2), 2.0) and gate.progress_wall == 2.0
    assert not gate.behind(7) and gate.behind(8)  # 8 - 3 > 4
    gate.update(_status(3, 2), 5.0)
    assert gate.progress_wall == 2.0, "the same status again is no progress"
    assert gate.has(3, answered=False) and not gate.has(3, answered=True)
    assert RecorderGate("", 4, True, 0.0).behind(100) is False


def test_realtime_gate_counts_the_newest_answer():
    gate = RecorderGate("rec", window=4, lockstep=False, now=0.0)
    gate.update(_status(9, 2, last_command=9), 1.0)
    assert gate.answered() == 9 and gate.has(9, answered=True)


def test_command_guard_looks_a_sender_up_once_and_notes_each_impostor_once():
    calls = []

    def publishers():
        calls.append(1)
        return [(b"A" * 16, "smc3"), (b"B" * 16, "_NODE_NAME_UNKNOWN_")]
    guard = CommandGuard(publishers)
    assert guard.sender(b"A" * 16 + b"xxxx") == "smc3" and guard.sender(b"A" * 16) == "smc3"
    assert len(calls) == 1
    assert (guard.sender(b"B" * 16) is None
            and len(calls) == 2), "an unnamed endpoint is looked up again"
    assert guard.sender(None) is None
    assert guard.first_impostor("smc3", "spoofer") and not guard.first_impostor("smc3", "spoofer")
    assert guard.first_impostor("smc3", None)


@pytest.mark.parametrize("answers, stamp, received, expected", [
    (5, 50, 200, False),   # the newest state, its stamp, received after it was published
    (5, 40, 200, True),    # another state's stamp
    (5, 50, 90, True),     # received before the state was out
    (5, 50, None, False),  # no reception time: the stamp decides
    (4, 40, 90, False),    # an older state: the sequence check's business
])
def test_premature_answers(answers, stamp, received, expected):
    assert premature(answers, 5, stamp, 50, received, 100) is expected


def test_answer_deadline_judges_the_oldest_unanswered_state():
    d = AnswerDeadline(0.03)
    d.sent(0, 0.00)
    d.sent(1, 0.01)
    assert not d.late(-1, 0.03) and d.late(-1, 0.031)
    assert not d.late(0, 0.031) and d.late(0, 0.041), "answered through 0: state 1 is the oldest"
    d.forgive(0.3)  # the plant stalled until t = 0.3 s: what is out is judged from then
    assert not d.late(0, 0.33) and d.late(0, 0.331)
    # a stall past forgive_at_most (0.5 s): state 1 is judged from 0.51 at the latest
    d.forgive(2.0)
    assert d.late(0, 2.0) and not d.late(1, 2.0)
    d.clear()
    assert not d.late(-1, 10.0)


def test_a_dead_controller_is_found_under_overrun_after_overrun():
    """Every step 25 ms apart at 10 ms periods (each an overrun): forgiven at most 0.5 s, then
    found."""
    d = AnswerDeadline(0.035)
    now, found = 0.0, None
    d.sent(0, now)  # the controller never answers
    for step in range(1, 100):
        now += 0.025
        d.forgive(now)
        if d.late(-1, now):
            found = now
            break
        d.sent(step, now)
    assert found is not None and 0.5 < found <= 0.5 + 0.035 + 0.025, found


@pytest.mark.parametrize("kw, match", [
    ({"deactivate": "smc1"}, "'smc1' is not active"),
    ({"activate": ""}, "nothing to activate"),
    ({"activate": "2x"}, "activate_controller must be a node name"),
    ({"activate_at": float("nan")}, "activate_at must be a finite number"),
    ({"running": lambda n: False}, "is not running"),
    ({"namesakes": lambda n: 2}, "2 nodes are named 'smc1'"),
    ({"matching": lambda n: "states reach 1 of 2 readers"}, "not running with the plant yet"),
    ({"strict": False, "matching": lambda n: "states reach 1 of 2 readers"}, None),
    ({"strict": False, "running": lambda n: False, "deactivate": "x"}, None),
    ({}, None),
])
def test_switch_refusal_follows_switch_controller(kw, match):
    args = {"activate": "smc1", "deactivate": "", "active": "smc3", "strict": True,
            "activate_at": 0.0, "running": lambda n: True, "namesakes": lambda n: 1, **kw}
    reason = switch_refusal(**args)
    assert (reason is None) if match is None else (match in reason), reason


def test_answer_wait_resends_times_out_and_fails_after_the_limit():
    from drill_plant.pacing import AnswerWait
    w = AnswerWait(timeout=1.0, resend=0.2, max_timeouts=2)
    assert w.decide(5.0, lockstep=True, first_answer=False) is None, "nothing out"
    w.sent(0.0)
    assert w.decide(0.1, True, False) is None
    assert w.decide(0.25, True, False) == "resend" and w.decide(0.3, True, False) is None
    assert w.decide(0.45, True, False) == "resend" and w.resends == 2
    assert w.decide(1.01, True, False) == "timeout"
    w.done(timed_out=True)
    w.sent(1.01)
    assert w.resends == 0 and w.decide(2.02, True, False) == "fail" and not w.awaiting
    w = AnswerWait(timeout=1.0, resend=0.0, max_timeouts=0)
    w.sent(0.0)
    assert w.decide(0.5, True, False) is None, "resend 0: never"
    assert w.decide(0.25, False, True) == "resend", "realtime state 0 is sent again every 0.2 s"
    assert w.decide(99.0, False, True) == "resend" and w.decide(99.0, False, False) is None
    for _ in range(5):
        assert w.decide(1e3, True, False) == "timeout", "max_timeouts 0: never fails"
    w.done(timed_out=False)
    assert w.consecutive_timeouts == 0


def test_log_lines_of_the_parts():
    from drill_plant.pacing import RealtimePacer
    from drill_plant.plant_config import describe
    p = _defaults()
    assert describe(
        p, build_runtime(p)).startswith("plant liu n=1 (4 bodies, step 0.01 s) WOB=30000 N")
    pacer = RealtimePacer(0.01)
    pacer.start(0.0)
    tick = pacer.tick(0.35)
    assert tick.overrun and pacer.describe(
        tick, 1.0, 0.01).startswith("overrun at t = 1.000 s: step 340.0 ms late")
    gate = RecorderGate("rec", 4, True, 0.0)
    assert (gate.describe() == "recorder 'rec': it has states to -1, every answer to -1, matches "
                               "0 command publisher(s)")


def test_a_realtime_plant_filters_from_the_start_a_lockstep_one_once_it_needs_to():
    assert filtered_from_start("auto", lockstep=False) and filtered_from_start("always", True)
    assert not filtered_from_start("auto", lockstep=True)
    assert not needs_filter(1) and not needs_filter(0, "smc3", ("smc3", "pi"))
    assert needs_filter(2), "a second command writer"
    assert needs_filter(1, "flooder", ("smc3",)), "a command of a controller not allowed"
