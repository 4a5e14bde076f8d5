"""The plant as a sampled device: what the plant node runs, without ROS.

One control cycle at t_k::

    apply_due_events()  -> switches and WOB changes scheduled at or before t_k
    measurement()       -> state k as the sensors report it (noise, quantisation)
    ... the active controller answers with a command (submit_command) ...
    advance()           -> integrate [t_k, t_k+1) with the torque in force

The torque in force passes the watchdog (fallback when the active controller
is silent), the actuator delay, the rate limit and the saturation, in that
order. Nothing here produces or accepts a non-finite number.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from .friction import PHASE_SLIP, PHASE_STICK
from .closed_loop import period_index
from .integrator import HybridIntegrator, HybridState, integration_step
from .model import DrillStringModel
from .parameters import DrillStringParameters
from .requests import MAX_WEIGHT_ON_BIT, event_time_error, weight_on_bit_error

FAULT_COMMAND_TIMEOUT = 1
FAULT_COMMAND_REJECTED = 2
FAULT_TORQUE_SATURATED = 4
FAULT_WOB_REJECTED = 8
FAULT_COMMAND_SPOOFED = 16
FAULT_COMMAND_SEQUENCE = 32
FAULT_OVERRUN = 64
FAULT_FOREIGN_CLOCK = 128
FALLBACKS = ("hold", "zero", "constant")


@dataclass
class Realism:
    """What a real rig adds (all off by default).

    Attributes
    ----------
    actuator_delay : float
        Dead time between a command and its effect [s] (rounded up to control periods).
    max_torque, min_torque : float
        Drive saturation [N m].
    torque_rate_limit : float
        Largest |du/dt| of the drive [N m/s].
    speed_noise, angle_noise : float
        Standard deviation of Gaussian sensor noise [rad/s], [rad].
    noise_seed : int
    speed_quantum, angle_quantum : float
        Sensor resolution [rad/s], [rad] (0: none).
    """

    actuator_delay: float = 0.0
    max_torque: float = math.inf
    min_torque: float = -math.inf
    torque_rate_limit: float = math.inf
    speed_noise: float = 0.0
    angle_noise: float = 0.0
    noise_seed: int = 0
    speed_quantum: float = 0.0
    angle_quantum: float = 0.0

    def __post_init__(self) -> None:
        for name in ("actuator_delay", "speed_noise", "angle_noise", "speed_quantum",
                     "angle_quantum"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not self.torque_rate_limit > 0:
            raise ValueError(f"torque_rate_limit must be > 0, got {self.torque_rate_limit!r}")
        if (math.isnan(self.max_torque) or math.isnan(self.min_torque)
            or self.min_torque > self.max_torque):
            raise ValueError(
                f"need min_torque <= max_torque, got {self.min_torque!r}, {self.max_torque!r}")


@dataclass
class Watchdog:
    """Fallback when the active controller is silent.

    Attributes
    ----------
    command_timeout : float
        Longest simulated time without a valid command [s].
    fallback : str
        ``hold`` the last torque, ``zero``, or a ``constant`` torque.
    fallback_torque : float [N m]
    """

    command_timeout: float = 0.03
    fallback: str = "hold"
    fallback_torque: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.command_timeout) and self.command_timeout > 0):
            raise ValueError(f"command_timeout must be > 0, got {self.command_timeout!r}")
        if self.fallback not in FALLBACKS:
            raise ValueError(f"fallback must be one of {FALLBACKS}, got {self.fallback!r}")
        if not math.isfinite(self.fallback_torque):
            raise ValueError(f"fallback_torque must be finite, got {self.fallback_torque!r}")


@dataclass(order=True)
class _Event:
    index: int  # the control period it acts at (closed_loop.period_index)
    order: int
    kind: str = field(compare=False)
    value: object = field(compare=False)


class PlantRuntime:
    """The drill-string as a device sampled every ``control_period``.

    Parameters
    ----------
    params : DrillStringParameters
    control_period : float [s]
    step : float
        Largest integration step [s].
    realism : Realism
    watchdog : Watchdog
    max_weight_on_bit : float [N]
    active_controller : str
    initial_torque : float [N m]
    """

    @staticmethod
    def check_step(params: DrillStringParameters, step: float | None,
                   control_period: float) -> float:
        """The step a runtime would integrate with; ValueError beyond the string's stability
        limit."""
        return integration_step(DrillStringModel.from_parameters(params), step, control_period)

    def __init__(self, params: DrillStringParameters, control_period: float, step: float | None,
                 realism: Realism | None = None, watchdog: Watchdog | None = None,
                 max_weight_on_bit: float = MAX_WEIGHT_ON_BIT, active_controller: str = "constant",
                 initial_torque: float = 0.0) -> None:
        if not (math.isfinite(control_period) and control_period > 0):
            raise ValueError(f"control_period must be > 0, got {control_period!r}")
        self.params = params
        self.model = DrillStringModel.from_parameters(params)
        self.integrator = HybridIntegrator(self.model,
                                           integration_step(self.model, step, control_period))
        self.control_period = float(control_period)
        self.realism = realism or Realism()
        self.watchdog = watchdog or Watchdog(command_timeout=3 * control_period)
        self.max_weight_on_bit = float(max_weight_on_bit)
        self.state = HybridState.from_state(self.model.initial_state())
        self.k = 0
        self.weight_on_bit = params.weight_on_bit
        self.active_controller = active_controller
        self.commanded_torque = float(initial_torque)
        self.applied_torque = float(initial_torque)
        #: the torque of the last advance (applied_torque unless that advance diverged)
        self.torque_attempted = float(initial_torque)
        self.last_command_time = 0.0
        self.phase = PHASE_STICK if self.state.stuck[0] else PHASE_SLIP
        self._bit_torque = self._friction_now()
        self.faults = 0
        self.in_fallback = False
        self.counters = {"commands": 0, "commands_rejected": 0, "commands_ignored": 0,
                         "commands_spoofed": 0, "commands_duplicate": 0, "commands_future": 0,
                         "commands_late": 0, "wob_rejected": 0, "timeouts": 0, "fallback_steps": 0,
                         "saturated_steps": 0, "switches": 0, "states_resent": 0,
                         "event_overflows": 0, "overruns": 0, "overrun_periods": 0,
                         "overrun_max_lag": 0.0}
        #: sequence number of the state the last accepted command answered (-1: none)
        self.last_answered = -1
        self._events: list[_Event] = []
        self._order = 0
        self._delay_line: list[tuple[float, float]] = []
        self._rng = np.random.default_rng(self.realism.noise_seed)

    @property
    def time(self) -> float:
        """Simulated time t_k [s]."""
        return self.k * self.control_period

    # -- requests -----------------------------------------------------------
    def validate_wob(self, value: float) -> str | None:
        """Reason to reject a weight on bit, or None
        (:func:`drill_plant.requests.weight_on_bit_error`)."""
        return weight_on_bit_error(value, self.max_weight_on_bit)

    def request_wob(self, value: float, at_time: float | None = None) -> str | None:
        """Schedule a WOB change (None: at the next step); return the rejection reason or None."""
        reason = self.validate_wob(value)
        if reason is None and at_time is not None:
            reason = event_time_error("at_time", at_time)
        if reason is not None:
            self.counters["wob_rejected"] += 1
            self.faults |= FAULT_WOB_REJECTED
            return reason
        self._schedule(self.time if at_time is None else at_time, "wob", float(value))
        return None

    def request_switch(self, controller: str, at_time: float | None = None) -> float:
        """Schedule the active controller to change; return the switch time [s].

        Raises
        ------
        ValueError
            ``at_time`` is not a finite time (:func:`drill_plant.requests.event_time_error`).
        """
        reason = None if at_time is None else event_time_error("activate_at", at_time)
        if reason is not None:
            raise ValueError(reason)
        # state k is out already: the earliest boundary is t_k+1
        earliest = self.time + self.control_period
        t = earliest if at_time is None or at_time < earliest else at_time
        k = period_index(t, self.control_period)
        self._schedule(k * self.control_period, "switch", controller)
        return k * self.control_period

    def scheduled_controllers(self) -> list[str]:
        """Controllers that scheduled switches will activate, in time order."""
        return [ev.value for ev in self._events if ev.kind == "switch"]

    def _schedule(self, t: float, kind: str, value: object) -> None:
        self._order += 1
        bisect.insort(self._events, _Event(max(period_index(t, self.control_period), self.k),
                                           self._order, kind, value))

    def reject_spoofed(self, controller: str, sender: str) -> str:
        """Count a command whose publisher's node is not the controller it names; return the
        reason."""
        self.counters["commands_spoofed"] += 1
        self.faults |= FAULT_COMMAND_SPOOFED
        return f"command naming {controller!r} published by node {sender!r}"

    def reject_premature(self, state_sequence: int) -> str:
        """Count an answer sent before the state it answers was published; return the reason."""
        self.counters["commands_future"] += 1
        self.faults |= FAULT_COMMAND_SEQUENCE
        return f"answer to state {state_sequence} sent before that state was published"

    def submit_command(self, torque: float, controller: str, stamp: float,
                       state_sequence: int | None = None, exact: bool = False) -> str | None:
        """Offer a command; return why it was not taken, or None.

        Parameters
        ----------
        torque : float [N m]
        controller : str
            Name the command gives; only the active controller's commands count.
        stamp : float
            Simulated time of the state it answers [s].
        state_sequence : int, optional
            Sequence number of the state it answers. At most one answer per state, never
            to a state not yet published; ``exact`` (lockstep) takes only answers to state k.
        """
        if controller != self.active_controller:
            self.counters["commands_ignored"] += 1
            return f"command from inactive controller {controller!r}"
        if state_sequence is not None:
            if state_sequence > self.k:
                self.counters["commands_future"] += 1
                self.faults |= FAULT_COMMAND_SEQUENCE
                return (
                    f"answer to state {state_sequence}, not yet published (state {self.k} is out)")
            if state_sequence <= self.last_answered:
                if state_sequence == self.last_answered:
                    self.counters["commands_duplicate"] += 1
                    self.faults |= FAULT_COMMAND_SEQUENCE
                    return f"second answer to state {state_sequence} from {controller!r}"
                self.counters["commands_late"] += 1
                return (f"answer to state {state_sequence} after state {self.last_answered} was "
                        "answered")
            if exact and state_sequence != self.k:
                self.counters["commands_late"] += 1
                return f"answer to state {state_sequence} arrived after the step to {self.k}"
        if not isinstance(torque, (int, float)) or not math.isfinite(torque):
            self.counters["commands_rejected"] += 1
            self.faults |= FAULT_COMMAND_REJECTED
            return f"non-finite torque {torque!r} from {controller!r}"
        self.counters["commands"] += 1
        if state_sequence is not None:
            self.last_answered = state_sequence
        self.commanded_torque = float(torque)
        self.last_command_time = self.time
        t_eff = (stamp if math.isfinite(stamp) else self.time) + self.realism.actuator_delay
        self._delay_line.append((t_eff, self.commanded_torque))
        return None

    # -- cycle --------------------------------------------------------------
    def apply_due_events(self) -> list[tuple[str, object]]:
        """Apply scheduled switches and WOB changes due at t_k; return what was applied."""
        applied = []
        while self._events and self._events[0].index <= self.k:
            ev = self._events.pop(0)
            if ev.kind == "wob":
                self.weight_on_bit = ev.value
                self._bit_torque = self._friction_now()
            elif ev.kind == "switch" and ev.value != self.active_controller:
                self.active_controller = ev.value
                self.counters["switches"] += 1
                # the incoming controller must answer from this boundary on
                self.last_command_time = self.time
            applied.append((ev.kind, ev.value))
        return applied

    def torque_in_force(self, timed_out: bool = False, silent: bool | None = None) -> float:
        """Torque for [t_k, t_k+1): watchdog, delay, rate limit, saturation.

        Parameters
        ----------
        timed_out : bool
            The wait for this step's command ended without one (lockstep).
        silent : bool, optional
            The caller's verdict on the active controller (a realtime plant judges it by wall
            time); None: silent after ``command_timeout`` of simulated time without a command.
        """
        wd, rl = self.watchdog, self.realism
        if silent is None:
            silent = self.time - self.last_command_time > wd.command_timeout + 1e-9
        silent = timed_out or silent
        if silent:
            if not self.in_fallback:
                self.counters["timeouts"] += 1
            self.counters["fallback_steps"] += 1
            self.in_fallback = True
            self.faults |= FAULT_COMMAND_TIMEOUT
            target = {"hold": self.commanded_torque, "zero": 0.0,
                      "constant": wd.fallback_torque}[wd.fallback]
            self._delay_line.clear()
        else:
            self.in_fallback = False
            target = self.commanded_torque
            due = [u for t, u in self._delay_line if t <= self.time + 1e-9]
            if due:
                target = due[-1]
                self._delay_line = [(t, u) for t, u in self._delay_line if t > self.time + 1e-9]
            elif rl.actuator_delay > 0:
                target = self.applied_torque
        u = target
        if math.isfinite(rl.torque_rate_limit):
            d = rl.torque_rate_limit * self.control_period
            u = min(max(u, self.applied_torque - d), self.applied_torque + d)
        u = min(max(u, rl.min_torque), rl.max_torque)
        if u != target:
            self.faults |= FAULT_TORQUE_SATURATED
            self.counters["saturated_steps"] += 1
        return u

    def advance(self, timed_out: bool = False, silent: bool | None = None) -> None:
        """Integrate one control period with the torque in force; k -> k+1.

        ``timed_out`` and ``silent`` are the watchdog's inputs (:meth:`torque_in_force`).

        Raises
        ------
        FloatingPointError
            The state stopped being finite; state, modes and time are rolled back to t_k.
        """
        u = self.torque_in_force(timed_out, silent)
        self.torque_attempted = u
        st = self.state
        before = (st.x.copy(), st.stuck.copy(), st.direction.copy(), st.time.copy())
        overflows = self.integrator.event_overflows
        phase, t_b = self.integrator.advance_single(st, self.control_period, u, self.weight_on_bit)
        if not math.isfinite(float(st.x.sum())):
            # never publish a non-finite state: keep the last good one, at its time
            st.x, st.stuck, st.direction, st.time = before
            raise FloatingPointError(
                f"integration diverged at t = {self.time:.3f} s with u = {u:g} N m")
        self.counters["event_overflows"] += self.integrator.event_overflows - overflows
        self.applied_torque = u
        self.phase = phase
        self._bit_torque = t_b
        self.k += 1

    def true_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The true angles [rad] and velocities [rad/s] of the chain, copies."""
        nb = self.model.n_bodies
        x = self.state.x[0]
        return x[:nb].copy(), x[nb:2 * nb].copy()

    def _friction_now(self) -> float:
        return float(self.integrator.bit_torque(self.state, np.array([self.weight_on_bit]))[0])

    def bit_torque(self) -> float:
        """T_b of Eq. (2) at t_k [N m]: what the integrator reported (the one friction
        definition)."""
        return self._bit_torque

    def measurement(self) -> tuple[np.ndarray, np.ndarray]:
        """Angles and velocities as the sensors report them."""
        angles, velocities = self.true_state()
        rl = self.realism
        if rl.angle_noise > 0:
            angles = angles + self._rng.normal(0.0, rl.angle_noise, angles.shape)
        if rl.speed_noise > 0:
            velocities = velocities + self._rng.normal(0.0, rl.speed_noise, velocities.shape)
        if rl.angle_quantum > 0:
            angles = np.round(angles / rl.angle_quantum) * rl.angle_quantum
        if rl.speed_quantum > 0:
            velocities = np.round(velocities / rl.speed_quantum) * rl.speed_quantum
        return angles, velocities

    def take_faults(self) -> int:
        """Faults since the last call (every step in fallback sets the timeout fault again)."""
        f, self.faults = self.faults, 0
        return f
