"""The clauses of docs/controller_contract.md as checks on what a controller answered (no ROS).

``ros2 run drill_bringup conformance NODE_NAME`` (:mod:`drill_bringup.conformance`) plays the
plant: it sends the states of :func:`plan` to the running controller, keeps what it sent
(:class:`Sent`) and what came back (:class:`Answer`), and :func:`judge` turns that record into
one :class:`Clause` per clause of the contract. The states are a recorded stick-slip
trajectory of the paper's string under a constant 3,300 N m (they do not respond to the
commands): the check is of the interface, not of the law's performance.

The runs of the plan, in order (each starts a new run: sequence and time from 0):

* ``join`` (lockstep, not judged): three states, the first resent until it is answered;
* ``first`` (lockstep): 50 states naming the controller;
* ``switch`` (lockstep): 10 states naming another controller, 30 naming it, 10 naming the other,
  the same 30 again (same measurements, later stamps);
* ``again`` (lockstep): the ``first`` run once more, to the bit;
* ``non_finite`` (lockstep): 10 finite states, 10 with NaN or inf measurements, 10 finite;
* ``rt100``, ``rt1k`` (paced at 100 Hz and 1 kHz, whatever the answers): 200 and 2,000 states.

A lockstep state is sent when the previous one was answered (or after ``LOCKSTEP_TIMEOUT``),
and the answers to it are those that arrive before the next state is sent: the check waits
``DUPLICATE_WINDOW`` after the first answer, so a second answer is seen in the same window.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the name the check's states give the controller that is not the one under test
OTHER = "conformance_other"
#: the plant's default watchdog, in control periods; the deadline adds half a period
COMMAND_TIMEOUT_PERIODS = 3
#: share of paced states that may be answered late or not at all (this host's own scheduling
#: is in the measured latency)
LATE_SHARE = 0.01
#: wall time a lockstep state waits for its answer [s] (the plant's lockstep_timeout)
LOCKSTEP_TIMEOUT = 1.0
#: wall time watched for a second answer after the first [s]
DUPLICATE_WINDOW = 0.02
#: wall time a state naming another controller is watched for an answer [s]
INACTIVE_WINDOW = 0.01
#: relative tolerance on torques that must repeat (switch back, new run)
REPEAT_TOLERANCE = 1e-6
LOCKSTEP_PERIOD_NS = 10_000_000
#: the states of the non_finite run that carry NaN (odd) or inf (even) measurements
NON_FINITE = range(10, 20)
RUNS = ("join", "first", "switch", "again", "non_finite", "rt100", "rt1k")
PACED = {"rt100": 0.01, "rt1k": 0.001}


@dataclass(frozen=True)
class StateSpec:
    """One state of the plan (what the check publishes on ``/drill/state``).

    Attributes
    ----------
    run : str
        One of ``RUNS``.
    segment : str
        Part of the run: ``on``, ``away``, ``back`` (``switch``), ``bad`` (``non_finite``), or
        ``""``.
    sequence : int
    stamp_ns : int
        Simulated time [ns].
    active : str
        The controller the state names.
    angles, velocities : tuple of float
        [rad], [rad/s], table first, bit last.
    bit_torque, weight_on_bit, applied_torque : float
        [N m], [N], [N m].
    phase : int
    """

    run: str
    segment: str
    sequence: int
    stamp_ns: int
    active: str
    angles: tuple
    velocities: tuple
    bit_torque: float
    weight_on_bit: float
    applied_torque: float
    phase: int

    @property
    def finite(self) -> bool:
        """Every angle and velocity of the state is finite."""
        return all(math.isfinite(v) for v in (*self.angles, *self.velocities))


@dataclass(frozen=True)
class Sent:
    """A state as sent: its index in the plan and the wall time of the send [s, monotonic]."""

    index: int
    wall: float


@dataclass(frozen=True)
class Answer:
    """A TorqueCommand as received.

    Attributes
    ----------
    wall : float
        Monotonic wall time of reception [s].
    after : int
        Plan index of the newest state sent at reception (-1: none yet).
    sequence, stamp_ns : int
        ``state_sequence`` and the header's stamp [ns].
    controller : str
    torque : float
        [N m].
    input_rejected : bool
    sender : str or None
        Node of the publisher (None: not in the graph).
    """

    wall: float
    after: int
    sequence: int
    stamp_ns: int
    controller: str
    torque: float
    input_rejected: bool
    sender: str | None


@dataclass(frozen=True)
class Clause:
    """One clause's verdict and what the check saw."""

    name: str
    passed: bool
    saw: str

    def line(self) -> str:
        """The clause's report line: PASS or FAIL, its name, what the check saw."""
        return f"{'PASS' if self.passed else 'FAIL'} {self.name:<19} {self.saw}"


@dataclass
class Record:
    """What one check sent and received."""

    states: list[StateSpec]
    sent: dict[int, Sent] = field(default_factory=dict)
    answers: list[Answer] = field(default_factory=list)

    def indices(self, run: str, segment: str | None = None) -> list[int]:
        """Indices of the states of ``run`` (and of its ``segment``), in plan order."""
        return [i for i, s in enumerate(self.states) if s.run == run
                and (segment is None or s.segment == segment)]

    def window(self, i: int) -> list[Answer]:
        """The answers that arrived while state ``i`` was the newest sent."""
        return [a for a in self.answers if a.after == i]


def trajectory(period: float):
    """The states' source: the paper's string (preset ``liu``) under a constant 3,300 N m,
    sampled at ``period`` from 20 s on (stick-slip)."""
    from drill_plant.parameters import load_parameters
    from drill_plant.simulate import simulate
    run = simulate(load_parameters("liu"), 3300.0, 40.0, control_period=period)
    start = int(round(20.0 / period))
    return run, start


def plan(name: str) -> list[StateSpec]:
    """Every state the check sends to the controller ``name``, in order (see the module
    docstring)."""
    slow, s0 = trajectory(0.01)
    fast, f0 = trajectory(0.001)
    states: list[StateSpec] = []

    def run(run_name: str, parts: list[tuple[str, str, list[int]]], source=slow,
            period_ns=LOCKSTEP_PERIOD_NS, bad: set[int] | None = None) -> None:
        k = 0
        for segment, active, rows in parts:
            for r in rows:
                angles, velocities = tuple(source.angles[r]), tuple(source.velocities[r])
                if bad is not None and k in bad:
                    value = math.nan if k % 2 else math.inf
                    angles, velocities = (value,) * len(angles), (value,) * len(velocities)
                states.append(StateSpec(run_name, segment, k, k * period_ns, active, angles,
                                        velocities, float(source.bit_torque[r]),
                                        float(source.weight_on_bit[r]),
                                        float(source.applied_torque[r]), int(source.phase[r])))
                k += 1

    rows = lambda start, n: list(range(s0 + start, s0 + start + n))  # noqa: E731
    run("join", [("", name, rows(0, 3))])
    run("first", [("", name, rows(0, 50))])
    run("switch", [("away", OTHER, rows(100, 10)), ("on", name, rows(110, 30)),
                   ("away", OTHER, rows(140, 10)), ("back", name, rows(110, 30))])
    run("again", [("", name, rows(0, 50))])
    run("non_finite", [("", name, rows(200, 30))], bad=set(NON_FINITE))
    run("rt100", [("", name, rows(300, 200))])
    run("rt1k", [("", name, list(range(f0, f0 + 2000)))], source=fast, period_ns=1_000_000)
    for i, s in enumerate(states):
        if s.run == "non_finite" and s.sequence in NON_FINITE:
            states[i] = StateSpec(**{**s.__dict__, "segment": "bad"})
    return states


def _ranges(seqs: list[int], most: int = 4) -> str:
    """``3, 7-9, 12`` for sorted sequence numbers (the first ``most`` ranges)."""
    out: list[str] = []
    for s in seqs:
        if out and out[-1][1] == s - 1:
            out[-1][1] = s
        else:
            out.append([s, s])
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in out[:most])
    return text + (", ..." if len(out) > most else "")


LOCKSTEP_JUDGED = ("first", "switch", "again")


def _own(rec: Record, name: str, runs=LOCKSTEP_JUDGED) -> list[int]:
    return [i for i, s in enumerate(rec.states) if s.run in runs and s.active == name and s.finite]


def answers_once(rec: Record, name: str) -> Clause:
    """Clause ``answers_once``: every state for this controller answered by exactly one command."""
    own = _own(rec, name)
    counts = {i: len(rec.window(i)) for i in own}
    none = [i for i, c in counts.items() if c == 0]
    many = [i for i, c in counts.items() if c > 1]
    seq = lambda idx: _ranges([rec.states[i].sequence for i in idx])  # noqa: E731
    if not none and not many:
        return Clause("answers_once", True,
                      f"each of {len(own)} states answered by exactly one command")
    saw = []
    if many:
        saw.append(f"{len(many)} states answered more than once (up to {max(counts.values())} "
                   f"commands; {rec.states[many[0]].run} states {seq(many)})")
    if none:
        saw.append(f"{len(none)} states unanswered ({rec.states[none[0]].run} states {seq(none)})")
    return Clause("answers_once", False, "; ".join(saw))


def sequence_and_stamp(rec: Record, name: str) -> Clause:
    """Clause ``sequence_and_stamp``: each answer names its state's sequence and copies its stamp.
    """
    own = _own(rec, name, LOCKSTEP_JUDGED + ("non_finite",))
    wrong = []
    for i in own:
        w = rec.window(i)
        if w and (w[0].sequence, w[0].stamp_ns) != (rec.states[i].sequence,
                                                    rec.states[i].stamp_ns):
            wrong.append((i, w[0]))
    index = {(s.run, s.sequence, s.stamp_ns): i for i, s in enumerate(rec.states)}
    unknown = [a for a in rec.answers if a.after < 0
               or index.get((rec.states[a.after].run, a.sequence, a.stamp_ns),
                            a.after + 1) > a.after]
    named = [a for a in rec.answers if a.controller != name]
    if not wrong and not unknown and not named:
        return Clause("sequence_and_stamp", True, f"{len(own)} first answers carry their state's "
                                                  f"sequence and stamp and the name {name!r}")
    saw = []
    if wrong:
        i, a = wrong[0]
        s = rec.states[i]
        saw.append(f"{len(wrong)} answers name another state (state {s.sequence} at {s.stamp_ns} "
                   f"ns answered as state {a.sequence} at {a.stamp_ns} ns)")
    if unknown:
        saw.append(f"{len(unknown)} commands answer no state sent")
    if named:
        saw.append(f"{len(named)} commands name {named[0].controller!r}")
    return Clause("sequence_and_stamp", False, "; ".join(saw))


def from_its_node(rec: Record, name: str) -> Clause:
    """Clause ``publisher``: every command comes from the node of the name it carries."""
    senders = sorted({str(a.sender) for a in rec.answers})
    if senders == [name]:
        return Clause("publisher", True, f"all {len(rec.answers)} commands from the node {name!r}")
    if not rec.answers:
        return Clause("publisher", False, "no command received")
    return Clause("publisher", False,
                  f"commands from nodes {senders} (None: a publisher not in the graph)")


def torque_finite(rec: Record, name: str) -> Clause:
    """Clause ``torque_finite``: every answer is a finite torque, not flagged rejected."""
    bad = [(i, w[0]) for i in _own(rec, name) if (w := rec.window(i))
           and not (math.isfinite(w[0].torque) and not w[0].input_rejected)]
    if not bad:
        return Clause("torque_finite", True,
                      "finite torque, input_rejected false, for every finite state")
    i, a = bad[0]
    return Clause("torque_finite", False, f"{len(bad)} answers to finite states are non-finite or "
                                          f"rejected (state {rec.states[i].sequence}: torque "
                                          f"{a.torque}, input_rejected {a.input_rejected})")


def inactive(rec: Record, name: str) -> Clause:
    """Clause ``inactive``: no answer to a state that names another controller."""
    away = rec.indices("switch", "away")
    heard = [i for i in away if rec.window(i)]
    if not heard:
        return Clause("inactive", True, f"no command while {len(away)} states named {OTHER!r}")
    return Clause("inactive", False, f"{sum(len(rec.window(i)) for i in heard)} commands while "
                                     f"states named {OTHER!r} (states "
                                     f"{_ranges([rec.states[i].sequence for i in heard])})")


def activation(rec: Record, name: str) -> Clause:
    """Clause ``activation``: the first state after each activation is answered."""
    firsts = [rec.indices("switch", seg)[0] for seg in ("on", "back")]
    missed = [rec.states[i].sequence for i in firsts if not rec.window(i)]
    if not missed:
        return Clause("activation", True,
                      "the state that activates it is answered, at first and after a switch "
                                          "back (states " + ", ".join(str(rec.states[i].sequence)
                                                                      for i in firsts) + ")")
    return Clause("activation", False,
                  f"activating state(s) {missed} of the switch run not answered")


def _torques(rec: Record, idx: list[int]) -> list[float]:
    return [w[0].torque if (w := rec.window(i)) else math.nan for i in idx]


def _repeat(name: str, rec: Record, ref: list[int], rep: list[int], what: str) -> Clause:
    a, b = np.array(_torques(rec, ref)), np.array(_torques(rec, rep))
    scale = max(1.0, float(np.nanmax(np.abs(a))) if np.isfinite(a).any() else 1.0)
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        return Clause(name, False, "states unanswered or torques non-finite: nothing to compare")
    diff = np.abs(a - b)
    if (diff <= REPEAT_TOLERANCE * scale).all():
        return Clause(name, True,
                      f"{len(rep)} torques equal {what} (largest difference {diff.max():.3g} N m)")
    j = int(np.argmax(diff > REPEAT_TOLERANCE * scale))
    return Clause(name, False, f"torque {b[j]:.6g} N m at state {rec.states[rep[j]].sequence}, "
                               f"{a[j]:.6g} N m {what} (largest difference {diff.max():.3g} N m): "
                               "state carried over")


def switch_back(rec: Record, name: str) -> Clause:
    """Clause ``switch_back``: activated again on the same measurements, the same torques."""
    return _repeat("switch_back", rec, rec.indices("switch", "on"), rec.indices("switch", "back"),
                   "at its first activation on the same measurements")


def new_run(rec: Record, name: str) -> Clause:
    """Clause ``new_run``: a new run of the same states gives the first run's torques."""
    return _repeat("new_run", rec, rec.indices("first"), rec.indices("again"),
                   "in the first run of the same states")


def non_finite(rec: Record, name: str) -> Clause:
    """Clause ``non_finite``: a NaN or inf measurement is answered, flagged ``input_rejected``."""
    idx = rec.indices("non_finite")
    problems = []
    for i in idx:
        s, w = rec.states[i], rec.window(i)
        if not w:
            problems.append(f"state {s.sequence} unanswered")
        elif not math.isfinite(w[0].torque):
            problems.append(f"state {s.sequence}: torque {w[0].torque}")
        elif w[0].input_rejected != (s.segment == "bad"):
            problems.append(f"state {s.sequence}: input_rejected {w[0].input_rejected}")
    if not problems:
        bad = len(rec.indices("non_finite", "bad"))
        return Clause("non_finite", True, f"{bad} NaN/inf states answered with a finite torque "
                                          f"and input_rejected; the {len(idx) - bad} finite "
                                          "states around them with input_rejected false")
    return Clause("non_finite", False,
                  f"{len(problems)} of {len(idx)}: " + "; ".join(problems[:3]))


def deadline(rec: Record, name: str, run: str) -> Clause:
    """Clause ``deadline_100hz`` / ``deadline_1khz``: paced states answered within the watchdog."""
    period = PACED[run]
    limit = (COMMAND_TIMEOUT_PERIODS + 0.5) * period
    idx = [i for i in rec.indices(run) if i in rec.sent]
    first: dict[int, float] = {}
    by_key = {(rec.states[i].sequence): i for i in idx}
    by_stamp = {(rec.states[i].stamp_ns): i for i in idx}
    for a in rec.answers:
        if a.after < 0 or rec.states[a.after].run != run:
            continue
        for i in (by_key.get(a.sequence), by_stamp.get(a.stamp_ns)):  # either identifies the state
            if i is not None and i <= a.after and i not in first:
                first[i] = a.wall - rec.sent[i].wall
                break
    clause = f"deadline_{'100hz' if run == 'rt100' else '1khz'}"
    if not idx:
        return Clause(clause, False, "no state sent")
    lat = np.array(sorted(first.values())) * 1e3
    late = sum(1 for i in idx if first.get(i, math.inf) > limit)
    missing = sum(1 for i in idx if i not in first)
    stats = (f"p50 {np.percentile(lat, 50):.2f} ms, p99 {np.percentile(lat, 99):.2f} ms, max "
             f"{lat.max():.2f} ms" if len(lat) else "no answer")
    saw = (f"{len(idx)} states at {1 / period:.0f} Hz: {stats}; {late} over {limit * 1e3:g} ms"
           f"{f' ({missing} unanswered)' if missing else ''}")
    return Clause(clause, late <= LATE_SHARE * len(idx), saw)


def judge(rec: Record, name: str) -> list[Clause]:
    """Every clause judged on what the driver recorded (the graph's clauses come from the
    driver)."""
    return [answers_once(rec, name), sequence_and_stamp(rec, name), from_its_node(rec, name),
            torque_finite(rec, name), activation(rec, name), inactive(rec, name),
            switch_back(rec, name), new_run(rec, name), non_finite(rec, name),
            deadline(rec, name, "rt100"), deadline(rec, name, "rt1k")]
