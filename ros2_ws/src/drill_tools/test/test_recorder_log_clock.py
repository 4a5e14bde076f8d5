"""Log times of the recorder's bags: on the simulated clock, the same whatever order topics are
taken in."""
import itertools

import pytest
from rosgraph_msgs.msg import Clock

from drill_tools.recorder_node import SimulatedLogClock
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
    times = {name: clock.log_time(msgs[name]) for name in order}
    assert times == {"state": k * STEP_NS, "command": k * STEP_NS, "clock+1": (k + 1) * STEP_NS}
    assert clock.newest_ns == (k + 1) * STEP_NS


def test_a_command_is_logged_at_its_own_header_stamp_not_its_states():
    clock = SimulatedLogClock()
    for k in range(10):
        clock.log_time(_state(k))
    late = _command(7)
    late.header.stamp = _stamp(3 * STEP_NS)  # a controller that stamps what it answers differently
    assert clock.log_time(late) == 3 * STEP_NS
    # an answer to a state the recorder has not seen (yet), or long forgotten: still its own stamp
    assert clock.log_time(_command(50_000)) == 50_000 * STEP_NS
    assert clock.log_time(_command(0)) == 0
    assert clock.log_time(None) == 50_000 * STEP_NS, (
        "a message without simulated time: the newest seen")
