"""Realtime pacing of the plant: one step per wall period, never a burst, overruns reported.

A realtime plant takes its steps on a grid of wall times ``anchor + m * wall_period``
(``wall_period`` = control period / real-time factor). A tick of the node's timer asks
:meth:`RealtimePacer.tick` whether a step is due; the pacer answers with at most one step
per grid slot, and never writes a state less than a quarter wall period after the last
(:meth:`RealtimePacer.wrote`), whatever the ticks' timing.

When the plant falls behind (a GC pause, a busy machine, SIGSTOP) so far that a whole slot
passes without its step (a step three quarters of a period late belongs to the next slot), it
does not catch up: simulated time falls behind the wall clock by the missed periods, and the
step is an *overrun*, as a real-time target's scheduler reports a task that missed its deadline.
The pacer counts overruns, the periods they lost and the longest lag; the plant node flags the
state after an overrun (``FAULT_OVERRUN``), logs a warning and, with the ``fail`` policy, ends the
run once more than ``max_overruns`` have happened.

Nothing here reads a clock: the caller passes ``now`` (monotonic wall seconds), so the
pacing is tested on a fake clock.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

OVERRUN_POLICIES = ("warn", "fail")
#: least wall time between two written states, in wall periods
MIN_SPACING = 0.25


@dataclass(frozen=True)
class Tick:
    """What the pacer decided at one timer tick.

    Attributes
    ----------
    step : bool
        A step is due now.
    overrun : bool
        The step is late: one or more grid slots passed without a step.
    lag : float
        How late the step is against the slot it should have been taken in [s] (0 on time).
    missed : int
        Grid slots without a step before this one (simulated time fell behind by this many
        periods).
    """

    step: bool
    overrun: bool = False
    lag: float = 0.0
    missed: int = 0


_IDLE = Tick(step=False)


class RealtimePacer:
    """Wall-clock deadlines of a realtime plant.

    Parameters
    ----------
    wall_period : float
        Wall time between two steps [s]: control period / real-time factor.
    """

    def __init__(self, wall_period: float) -> None:
        if not (math.isfinite(wall_period) and wall_period > 0):
            raise ValueError(f"wall_period must be a finite number > 0, got {wall_period!r}")
        self.wall_period = float(wall_period)
        self.anchor: float | None = None
        self._slot = 0
        self._last_write = -math.inf
        #: overruns so far, the grid slots they lost, and the longest lag [s]
        self.overruns = 0
        self.missed_periods = 0
        self.max_lag = 0.0

    def start(self, now: float) -> None:
        """Put slot 0 at ``now`` (the state just published); the next step is due one period
        later."""
        self.anchor = float(now)
        self._slot, self._last_write = 0, float(now)

    @property
    def started(self) -> bool:
        """The first step has been taken (the pacer has its anchor)."""
        return self.anchor is not None

    def due(self) -> float:
        """Wall time the next step is due [s]."""
        if self.anchor is None:
            raise RuntimeError("pacer not started")
        return self.anchor + (self._slot + 1) * self.wall_period

    def tick(self, now: float) -> Tick:
        """Whether to take a step at ``now`` [s]; at most one step per grid slot."""
        if self.anchor is None:
            return _IDLE
        # the slot a tick belongs to: a tick up to a quarter period early (float rounding; an rcl
        # timer is never early) or up to three quarters late is its own slot's
        slot = math.floor((now - self.anchor) / self.wall_period + 0.25)
        if slot <= self._slot or now - self._last_write < MIN_SPACING * self.wall_period:
            return _IDLE
        expected = self._slot + 1
        lag = now - (self.anchor + expected * self.wall_period)
        missed = slot - expected
        self._slot, self._last_write = slot, now
        if missed == 0:
            return Tick(step=True, lag=max(lag, 0.0))
        self.overruns += 1
        self.missed_periods += missed
        self.max_lag = max(self.max_lag, lag)
        return Tick(step=True, overrun=True, lag=lag, missed=missed)

    def wrote(self, now: float) -> None:
        """The state of the last step was written at ``now`` [s]: the next is written a quarter
        period after it at the earliest, whatever happened between the decision and the write."""
        self._last_write = max(self._last_write, float(now))

    def describe(self, tick: Tick, sim_time: float, control_period: float) -> str:
        """The log line of an overrun at simulated time ``sim_time`` [s]."""
        return (f"overrun at t = {sim_time:.3f} s: step {tick.lag * 1e3:.1f} ms late, "
                f"{tick.missed} period(s) missed (simulated time is "
                f"{self.missed_periods * control_period:.3f} s behind the wall clock; "
                f"{self.overruns} overrun(s))")

    def counters(self) -> dict[str, float]:
        """The run-status counters of the pacing: ``overruns``, ``overrun_periods``,
        ``overrun_max_lag`` [s]."""
        return {"overruns": self.overruns, "overrun_periods": self.missed_periods,
                "overrun_max_lag": round(self.max_lag, 6)}


#: longest a plant's own stalls may delay the judgement of one state [s, wall]: a freeze of up
#: to this long never blames the controller; a dead one is found at most this late
FORGIVE_AT_MOST = 0.5


class AnswerDeadline:
    """Realtime watchdog on the wall clock: the states the active controller has yet to answer.

    A controller is late when its oldest unanswered state has been out longer than ``deadline``
    wall seconds (``command_timeout`` on the wall clock plus half a period of timer jitter, which
    is not the controller's), the plant's own stalls left out: after an overrun the states out
    are judged from the end of the stall, but never from later than ``forgive_at_most`` after
    they were sent, so a plant that overruns step after step still finds a dead controller.
    """

    def __init__(self, deadline: float, most: int = 4096,
                 forgive_at_most: float = FORGIVE_AT_MOST) -> None:
        self.deadline = float(deadline)
        self.forgive_at_most = float(forgive_at_most)
        #: (sequence, written at [s], judged from [s])
        self._out: deque[tuple[int, float, float]] = deque(maxlen=most)

    def sent(self, sequence: int, now: float) -> None:
        """State ``sequence`` was written at ``now`` [s]."""
        self._out.append((sequence, now, now))

    def clear(self) -> None:
        """A switch: the incoming controller answers from the boundary on."""
        self._out.clear()

    def forgive(self, now: float) -> None:
        """The plant itself stalled until ``now`` [s] (an overrun): it could not receive meanwhile
        (nor, just after, read what arrived), so every state still out is judged from ``now`` on,
        at most ``forgive_at_most`` after it was sent."""
        self._out = deque(((k, t, min(max(judged, now), t + self.forgive_at_most)) for k, t,
                           judged in self._out), maxlen=self._out.maxlen)

    def late(self, answered: int, now: float) -> bool:
        """Every state up to ``answered`` is answered; is the oldest other one overdue at
        ``now``?"""
        while self._out and self._out[0][0] <= answered:
            self._out.popleft()
        return bool(self._out) and now - self._out[0][2] > self.deadline + 1e-9


class AnswerWait:
    """The wait for the answer to the state out: lockstep timeouts and identical resends.

    A lockstep plant waits ``timeout`` wall seconds for the answer, then steps with the
    fallback (``"timeout"``), and fails the run after ``max_timeouts`` consecutive ones
    (``"fail"``; 0: never). Meanwhile it sends the state again, identical, every ``resend``
    seconds (``"resend"``; 0: never): a lost exchange need not become a timeout. A realtime
    plant waiting for the answer to state 0 resends every 0.2 s (or ``resend``) and never
    times out here.
    """

    def __init__(self, timeout: float, resend: float, max_timeouts: int) -> None:
        self.timeout, self.resend, self.max_timeouts = float(
            timeout), float(resend), int(max_timeouts)
        self.awaiting = False
        self.since = 0.0
        self.resends = 0
        self.consecutive_timeouts = 0

    def sent(self, now: float) -> None:
        """A new state is out at ``now`` [s]; its answer is awaited."""
        self.awaiting, self.since, self.resends = True, float(now), 0

    def done(self, timed_out: bool) -> None:
        """The step is taken: answered, or with the fallback after a timeout."""
        self.awaiting = False
        if not timed_out:
            self.consecutive_timeouts = 0

    def decide(self, now: float, lockstep: bool, first_answer: bool) -> str | None:
        """``"fail"``, ``"timeout"``, ``"resend"`` or None at ``now`` [s] (``first_answer``: a
        realtime plant waiting for the answer to state 0)."""
        if not (self.awaiting and (lockstep or first_answer)):
            return None
        waited = now - self.since
        if lockstep and waited > self.timeout:
            self.consecutive_timeouts += 1
            if self.max_timeouts and self.consecutive_timeouts >= self.max_timeouts:
                self.awaiting = False
                return "fail"
            return "timeout"
        if (self.resend or first_answer) and waited > (self.resend or 0.2) * (self.resends + 1):
            self.resends += 1
            return "resend"
        return None
