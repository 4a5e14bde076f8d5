"""Log times of the recorder's bags: on the simulated clock, the same whatever order topics are taken in."""
import itertools

import pytest
from rosgraph_msgs.msg import Clock

from drill_bringup.recorder_node import SimulatedLogClock
from drill_msgs.msg import DrillState, TorqueCommand
from drill_plant.timebase import to_stamp

STEP_NS = 1_000_000  # a 1 kHz run


def _stamp(ns: int):
    return to_stamp(ns * 1e-9)


def _state(k: int) -> DrillState:
    m = DrillState(sequence=k)
    m.header.stamp = _stamp(k * STEP_NS)
    return m


def _command(k: int) -> TorqueCommand:
    m = TorqueCommand(state_sequence=k)
    m.header.stamp = _stamp(k * STEP_NS)
    return m


def _clock(k: int) -> Clock:
    return Clock(clock=_stamp(k * STEP_NS))


@pytest.mark.parametrize("order", list(itertools.permutations(["clock+1", "state", "command"])))
def test_a_step_is_logged_at_its_own_time_in_any_order(order):
    # one lockstep exchange (state k, its answer) with the next step's /clock taken in any order
    clock = SimulatedLogClock()
    k = 1999
    clock.log_time(_state(k - 1))
    msgs = {"clock+1": _clock(k + 1), "state": _state(k), "command": _command(k)}
    times, newest_before = {}, {}
    for name in order:
        newest_before[name] = clock.newest_ns
        times[name] = clock.log_time(msgs[name])
    assert times["state"] == k * STEP_NS
    assert times["clock+1"] == (k + 1) * STEP_NS
    if order.index("state") < order.index("command"):
        assert times["command"] == k * STEP_NS
    else:  # an answer taken before its state: the newest time seen, never a time not yet seen
        assert times["command"] == newest_before["command"]
    assert clock.newest_ns == (k + 1) * STEP_NS


def test_an_answer_is_logged_at_the_time_of_the_state_it_answers():
    clock = SimulatedLogClock()
    for k in range(10):
        clock.log_time(_state(k))
    clock.log_time(_clock(10))
    assert clock.log_time(_command(7)) == 7 * STEP_NS
    assert clock.log_time(None) == 10 * STEP_NS, "a message without simulated time: the newest seen"


def test_an_answer_to_an_unknown_or_forgotten_state_is_logged_at_the_newest_time():
    clock = SimulatedLogClock()
    n = 2 * SimulatedLogClock.STATES_KEPT + 1
    for k in range(n):
        clock.log_time(_state(k))
    assert clock.log_time(_command(n + 5)) == (n - 1) * STEP_NS, "a state not seen (yet)"
    assert clock.log_time(_command(0)) == (n - 1) * STEP_NS, "a state older than the lookup keeps"
    assert len(clock._state_ns) <= SimulatedLogClock.STATES_KEPT + 1
