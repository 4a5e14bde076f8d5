"""Is a record complete? Sequence checks on what a recorder received, without ROS.

Two independent checks, both cheap per message:

- per publisher (DDS publication sequence numbers, 1, 2, 3, ... for every
  writer): a jump means messages of that writer never reached the recorder;
- per run (the plant's state sequence 0..N, its final RunStatus): states
  missing at the head (the recorder joined late), in the middle, or at the
  tail (the recorder stopped early), and states the active controller's
  answer is missing for although the plant did not time out.

The verdict is stored in the bag (metadata ``drill_integrity``) and decides
the recorder's exit code.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: RunStatus.state values (drill_msgs/RunStatus) by name, for reports
RUN_STATES = {0: "waiting", 1: "running", 2: "completed", 3: "failed", 4: "stopped"}
FINAL_RUN_STATES = (2, 3, 4)
FAULT_COMMAND_TIMEOUT = 1
FAULT_FOREIGN_CLOCK = 128


@dataclass
class RecordIntegrity:
    """Accumulates what a recorder saw; :meth:`verdict` says whether the record is complete."""

    #: (topic, publisher gid) -> last publication sequence number
    _last_publication: dict[tuple[str, bytes], int] = field(default_factory=dict)
    lost_by_topic: dict[str, int] = field(default_factory=dict)
    messages_by_topic: dict[str, int] = field(default_factory=dict)
    states: int = 0
    first_state: int | None = None
    last_state: int = -1
    state_gaps: int = 0  # states missing between first and last
    state_duplicates: int = 0
    #: states the plant flagged FAULT_FOREIGN_CLOCK: another node published /clock meanwhile
    foreign_clock_states: int = 0
    commands: int = 0
    last_command: int = -1
    #: every state up to this one is recorded with its active controller's answer (or a flagged
    #: timeout): what a lockstep plant may run ahead of, per controller, not just the newest answer
    answered_through: int = -1
    _state_frontier: int = -1  # every state up to this one is recorded
    #: state sequence -> active controller, for states whose answer is still to come
    _unanswered: dict[int, str] = field(default_factory=dict)
    #: answers that arrived before their state (two writers: no order between them at the recorder)
    _early_answers: set[tuple[int, str]] = field(default_factory=set)
    #: states after which the plant flagged a timeout (the answer may legitimately be missing)
    _timeouts: set[int] = field(default_factory=set)
    run_state: int | None = None
    run_reason: str = ""
    run_last_sequence: int | None = None
    run_expected_states: int = 0

    def publication(self, topic: str, publisher: bytes | None, sequence: int | None) -> int:
        """Note one message of ``topic``; return how many of its writer's messages were skipped."""
        self.messages_by_topic[topic] = self.messages_by_topic.get(topic, 0) + 1
        if publisher is None or sequence is None:
            return 0
        key = (topic, publisher)
        last = self._last_publication.get(key)
        self._last_publication[key] = max(sequence, last or 0)
        lost = sequence - last - 1 if last is not None and sequence > last + 1 else 0
        if lost:
            self.lost_by_topic[topic] = self.lost_by_topic.get(topic, 0) + lost
        return lost

    @property
    def messages_lost(self) -> int:
        """Messages skipped by their writers' sequence numbers, all topics."""
        return sum(self.lost_by_topic.values())

    def state(self, sequence: int, active_controller: str, faults: int) -> None:
        """Note a recorded state: its sequence (gaps, head), the controller that must answer it."""
        self.states += 1
        if self.first_state is None:
            self.first_state = sequence
        if sequence <= self.last_state:
            self.state_duplicates += 1
            return
        if self.last_state >= 0 and sequence > self.last_state + 1:
            self.state_gaps += sequence - self.last_state - 1
        self.last_state = sequence
        if sequence == self._state_frontier + 1:
            self._state_frontier = sequence
        if faults & FAULT_FOREIGN_CLOCK:
            self.foreign_clock_states += 1
        if faults & FAULT_COMMAND_TIMEOUT and sequence > 0:
            self._timeouts.add(sequence - 1)
        if (sequence, active_controller) in self._early_answers:
            self._early_answers.discard((sequence, active_controller))
        else:
            self._unanswered[sequence] = active_controller
        self._advance()

    def command(self, state_sequence: int, controller: str) -> None:
        """Note a recorded command: the state it answers, whether the active controller answered
        it."""
        self.commands += 1
        self.last_command = max(self.last_command, state_sequence)
        if self._unanswered.get(state_sequence) == controller:
            del self._unanswered[state_sequence]
            self._advance()
        elif state_sequence > self.last_state:
            self._early_answers.add((state_sequence, controller))

    def _advance(self) -> None:
        # amortised O(1): the frontier only moves forward
        k = self.answered_through + 1
        while k <= self._state_frontier and (k not in self._unanswered or k in self._timeouts):
            k += 1
        self.answered_through = k - 1

    def run_status(self, state: int, last_sequence: int, expected_states: int,
                   reason: str) -> None:
        """Note the plant's run status: its phase, last sequence, expected states and reason."""
        self.run_state, self.run_reason = state, reason
        self.run_last_sequence, self.run_expected_states = last_sequence, expected_states

    @property
    def run_finished(self) -> bool:
        """The plant reported the run completed or failed."""
        return self.run_state in FINAL_RUN_STATES

    def verdict(self, every_state_answered: bool = False) -> dict[str, Any]:
        """What is missing and why the record is (in)complete.

        Parameters
        ----------
        every_state_answered : bool
            Lockstep: every state has its active controller's answer unless the plant flagged
            a timeout, so a missing answer is a record loss. In realtime a controller may skip
            states; missing answers are then reported, not judged.
        """
        problems = []
        if self.messages_lost:
            problems.append(f"{self.messages_lost} messages lost in transit to the recorder "
                            f"(publication sequence gaps: {self.lost_by_topic})")
        if self.state_gaps:
            problems.append(f"{self.state_gaps} states missing between {self.first_state} and "
                            f"{self.last_state}")
        if self.first_state:
            problems.append(
                f"states 0..{self.first_state - 1} not recorded (the recorder joined late)")
        tail = 0
        if self.run_last_sequence is not None and self.run_state in FINAL_RUN_STATES:
            tail = max(0, self.run_last_sequence - self.last_state)
            if tail:
                problems.append(f"last {tail} states not recorded (recorded up to "
                                f"{self.last_state}, the plant published up to "
                                f"{self.run_last_sequence})")
        # an answer may be missing after a plant timeout; the newest state's answer may still be on
        # its way
        unanswered = sorted(k for k in self._unanswered if k not in self._timeouts
                            and (self.run_finished or k < self.last_state))
        if (unanswered and unanswered[-1] == self.run_last_sequence
            and "unanswered" in self.run_reason):
            unanswered.pop()  # the plant says it ended without that answer
        if unanswered and every_state_answered:
            problems.append(f"{len(unanswered)} states without their controller's answer in the "
                            f"record (first: {unanswered[:5]})")
        if self.foreign_clock_states:
            problems.append(f"{self.foreign_clock_states} states flagged FAULT_FOREIGN_CLOCK: a "
                            "node other than the plant published /clock during the run")
        expected = (self.run_last_sequence + 1 if self.run_finished
                    and self.run_last_sequence is not None else None)
        return {
            "complete": not problems,
            "problems": problems,
            "states_recorded": self.states,
            "states_expected": expected,
            "first_state": self.first_state,
            "last_state": self.last_state,
            "state_gaps": self.state_gaps,
            "state_duplicates": self.state_duplicates,
            "foreign_clock_states": self.foreign_clock_states,
            "tail_missing": tail,
            "commands_recorded": self.commands,
            "states_unanswered": len(unanswered),
            "messages_lost": self.messages_lost,
            "messages_by_topic": dict(self.messages_by_topic),
            "run_state": RUN_STATES.get(self.run_state, "unknown (no RunStatus recorded)")
            if self.run_state is not None else "unknown (no RunStatus recorded)",
            "run_reason": self.run_reason,
        }
