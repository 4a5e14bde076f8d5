"""The recorder gate, without ROS: how far a plant may run ahead of the recorder it must not
outrun.

A lockstep plant started with ``recorder:=NAME`` publishes state k only while the recorder's
last :class:`drill_msgs.msg.RecorderStatus` shows at most ``window`` states (and answers) still
to write; the run ends once the recorder has its last state (and answer). The gate also keeps
when the recorder last made progress, for the plant's ``recorder_timeout``.
"""
from __future__ import annotations

from typing import Any


class RecorderGate:
    """What the named recorder has written, from its status messages.

    Parameters
    ----------
    recorder : str
        The recorder's node name (``""``: no recorder; the gate never holds).
    window : int
        Most states a lockstep plant runs ahead of the recorder.
    lockstep : bool
        Lockstep: every answer up to a state must be written (``answered_through_sequence``);
        realtime, where a controller may skip states, the newest answer counts.
    """

    def __init__(self, recorder: str, window: int, lockstep: bool, now: float) -> None:
        self.recorder, self.window, self.lockstep = recorder, int(window), lockstep
        #: the recorder's newest status (None: not heard yet)
        self.status: Any = None
        #: wall time of the recorder's last progress [s, monotonic]
        self.progress_wall = now

    def update(self, msg: Any, now: float) -> bool:
        """Take a RecorderStatus; False if it is another recorder's."""
        if msg.recorder != self.recorder:
            return False
        old = self.status
        if old is None or (msg.last_state_sequence, self.answered(msg)) != \
                (old.last_state_sequence, self.answered(old)):
            self.progress_wall = now
        self.status = msg
        return True

    def answered(self, st: Any = None) -> int:
        """The answers the recorder has: every one up to this state (lockstep), or the newest.

        Lockstep counts every answer so that a late match of an incoming controller's writer
        holds the run within that writer's history instead of losing its first answers.
        """
        st = self.status if st is None else st
        if st is None:
            return -1
        return st.answered_through_sequence if self.lockstep else st.last_command_sequence

    def behind(self, k: int) -> bool:
        """State ``k`` would be more than the window ahead of what the recorder has written."""
        if not self.recorder or k == 0:
            return False
        st = self.status
        if st is None:
            return True
        return (k - st.last_state_sequence > self.window
                or (k - 1) - self.answered(st) > self.window)

    def has(self, k: int, answered: bool) -> bool:
        """The recorder has written state ``k`` (and, if ``answered``, every answer up to it)."""
        st = self.status
        return st is not None and st.last_state_sequence >= k and (not answered
                                                                   or self.answered(st) >= k)

    @property
    def last_state(self) -> int:
        """The last state sequence the recorder has written (-1: none yet)."""
        return self.status.last_state_sequence if self.status is not None else -1

    def describe(self) -> str:
        """What the recorder has, for a log line: states, answers, matched command publishers."""
        return (f"recorder {self.recorder!r}: it has states to {self.last_state}, every answer to "
                f"{self.answered()}, matches {getattr(self.status, 'command_publishers', 0)} "
                "command publisher(s)")
