"""Synthetic bags laid out as the recorder writes them: the one builder of the tests and the
hostile-input study.

A run of ``/drill/state`` at given simulated times (log time = simulated time, as a lockstep
recording), optionally with ``/clock``, a parameter event and ``RunStatus`` records.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence


def write_state_bag(folder: str | Path, stamps: Sequence[float], *, state_type: str | None = None,
                    data: bytes | None = None, bit_speed=lambda k: float(k), clock: bool = False,
                    parameter_event_at: int | None = None,
                    run_status: Mapping[int, tuple[int, str]] | None = None,
                    expected_states: int | None = None) -> list[bytes]:
    """Write a bag of DrillState messages and return the state bytes as stored.

    Parameters
    ----------
    folder : path
        The bag folder (created).
    stamps : sequence of float
        Simulated time of each state [s]; state ``k`` has ``sequence = k``.
    state_type : str, optional
        Another type name stored for ``/drill/state`` (the bytes stay DrillState's unless
        ``data``).
    data : bytes, optional
        Bytes stored for every state instead of the serialised message.
    bit_speed : callable
        ``bit_speed(k)`` of state ``k`` [rad/s].
    clock : bool
        Also write ``/clock`` at every state.
    parameter_event_at : int, optional
        Write a ``/parameter_events`` record of node ``/smc3`` with state ``k``.
    run_status : mapping of int to (state, reason), optional
        ``RunStatus`` records written with the given states (an empty mapping: the topic, no
        record).
    expected_states : int, optional
        ``RunStatus.expected_states`` (default: the number of stamps).
    """
    from rclpy.serialization import serialize_message
    from drill_msgs.msg import DrillState, RunStatus
    from drill_plant.timebase import to_stamp
    from .bag import BagWriter
    from .recorder_node import REPLAY_QOS, TOPICS, qos_yaml
    topics = ["/drill/state"] + (["/clock"] if clock else []) + (["/parameter_events"]
                                                                 if parameter_event_at is not None
                                                                 else []) + (
        ["/drill/run_status"] if run_status is not None else [])
    run_status = dict(run_status or {})
    w = BagWriter(folder, metadata={"log_time": "simulated"})
    for topic in topics:
        w.add_topic(topic, state_type if topic == "/drill/state" and state_type
                    else TOPICS[topic][1], qos_yaml(REPLAY_QOS[topic]))
    stored = []
    for k, t in enumerate(stamps):
        m = DrillState(sequence=k, bit_speed=bit_speed(k))
        m.header.stamp = to_stamp(t)
        raw = serialize_message(m) if data is None else data
        stored.append(raw)
        log_time = round(t * 1e9)
        if clock:
            from rosgraph_msgs.msg import Clock
            w.write("/clock", serialize_message(Clock(clock=m.header.stamp)), log_time)
        w.write("/drill/state", raw, log_time)
        if k == parameter_event_at:
            from rcl_interfaces.msg import ParameterEvent
            w.write("/parameter_events", serialize_message(ParameterEvent(node="/smc3")), log_time)
        if k in run_status:
            state, reason = run_status[k]
            status = RunStatus(state=state, reason=reason, last_sequence=k,
                               expected_states=len(stamps) if expected_states is None
                               else expected_states)
            status.header.stamp = m.header.stamp
            w.write("/drill/run_status", serialize_message(status), log_time)
    w.close()
    return stored
