"""Interface shared by every control law: sampled-data, reset on activation, limits.

A law sees a :class:`Measurement` at each control instant and returns a
:class:`Command`. Integrals inside laws run from the activation instant and
use the measurement timestamps, never the wall clock.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Callable, ClassVar

import numpy as np

from drill_plant.closed_loop import LAW_PARAM_SIZE, LAW_STATE_SIZE, require_core


@dataclass(frozen=True)
class Measurement:
    """What a controller receives from the rig's sensors (SI units).

    Attributes
    ----------
    time : float
        Measurement time [s] (simulated time).
    angles : ndarray (N,)
        Absolute angles [rad], table first, bit last.
    velocities : ndarray (N,)
        Angular velocities [rad/s], same order.
    applied_torque : float
        Torque acting on the table at that instant [N m] (for bumpless start).
    """

    time: float
    angles: np.ndarray
    velocities: np.ndarray
    applied_torque: float = 0.0

    def __post_init__(self) -> None:
        # laws read these scalars many times per update: convert once, as Python floats
        # (numpy calls on arrays this small cost microseconds each)
        ang = self.angles.tolist() if isinstance(self.angles, np.ndarray) else list(self.angles)
        vel = self.velocities.tolist() if isinstance(self.velocities,
                                                     np.ndarray) else list(self.velocities)
        shape_ok = len(vel) >= 3 and len(ang) == len(vel)
        finite = shape_ok and math.isfinite(self.time) and all(map(math.isfinite, ang)) \
            and all(map(math.isfinite, vel))
        scalars = (float(vel[0]), float(ang[0] - ang[1]), float(vel[1]),
                   float(vel[-1])) if shape_ok \
            else (math.nan,) * 4
        object.__setattr__(self, "_scalars", scalars)
        object.__setattr__(self, "_finite", finite)

    @property
    def table_speed(self) -> float:
        """x1 = dphi_t/dt [rad/s]."""
        return self._scalars[0]

    @property
    def table_twist(self) -> float:
        """x2 = phi_t - phi_1 [rad]."""
        return self._scalars[1]

    @property
    def pipe_speed(self) -> float:
        """x3 = dphi_1/dt, first pipe [rad/s]."""
        return self._scalars[2]

    @property
    def bit_speed(self) -> float:
        """x_{2n+5} = dphi_b/dt [rad/s]."""
        return self._scalars[3]

    def is_finite(self) -> bool:
        """Every value finite, at least 3 bodies, as many angles as velocities."""
        return self._finite


@dataclass(frozen=True)
class Command:
    """A torque command and the law's diagnostics.

    Attributes
    ----------
    torque : float
        Commanded table torque u [N m], after the law's limits.
    sliding_surface : float
        s of Eq. (6) [rad/s] (0 for laws without one).
    equivalent : float
        u_eq [N m] (PI laws: proportional part).
    switching : float
        u_sw [N m] (PI laws: integral part).
    input_rejected : bool
        The measurement was not finite; the last torque is held.
    """

    torque: float
    sliding_surface: float = 0.0
    equivalent: float = 0.0
    switching: float = 0.0
    input_rejected: bool = False

    def diagnostics(self) -> dict[str, float]:
        """The sliding-mode terms of the last command: s, the equivalent and the switching torque
        [N m]."""
        return {"sliding_surface": self.sliding_surface, "equivalent": self.equivalent,
                "switching": self.switching}


#: what a measurement holds: x1, x2 = phi_t - phi_1, x3, the bit speed, the table angle, the drive
#: torque
MEASURED = ("table_speed", "table_twist", "pipe_speed", "bit_speed", "table_angle", "drive_torque")


class ConfigError(ValueError):
    """Invalid controller configuration; the message names the parameter."""


def check_gain(name: str, v: float, allow_zero: bool = False) -> None:
    """Raise ConfigError unless ``v`` is a finite number > 0 (>= 0 with ``allow_zero``)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 \
            or (v == 0 and not allow_zero):
        raise ConfigError(
            f"{name} must be a finite number {'>=' if allow_zero else '>'} 0, got {v!r}")


@dataclass
class TorqueLimits:
    """Actuator limits a law applies to its own output.

    Attributes
    ----------
    max_torque : float
        Upper limit [N m] (inf: none).
    min_torque : float
        Lower limit [N m] (-inf: none).
    max_rate : float
        Largest |du/dt| [N m/s] (inf: none).
    """

    max_torque: float = math.inf
    min_torque: float = -math.inf
    max_rate: float = math.inf

    def __post_init__(self) -> None:
        for name in ("max_torque", "min_torque", "max_rate"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                raise ConfigError(f"{name} must be a number, got {v!r}")
        if self.min_torque > self.max_torque:
            raise ConfigError(f"min_torque ({self.min_torque}) > max_torque ({self.max_torque})")
        if self.max_rate <= 0:
            raise ConfigError(f"max_rate must be > 0, got {self.max_rate!r}")

    def apply(self, u: float, last: float | None, dt: float) -> float:
        """``u`` [N m] limited in rate against ``last`` over ``dt`` [s], then to [min, max]."""
        if last is not None and math.isfinite(self.max_rate) and dt > 0:
            step = self.max_rate * dt
            u = min(max(u, last - step), last + step)
        return min(max(u, self.min_torque), self.max_torque)


@dataclass
class ControlLaw:
    """Base class of every law: parameters here, arithmetic in one compiled kernel.

    The built-in laws set ``KERNEL`` (their id in ``drill_plant/_control_laws.h``) and
    :meth:`_kernel_parameters`; ``update`` and ``reset`` then run the kernel, the same
    code the batched closed loop (:mod:`drill_plant.closed_loop`) runs for every run of a
    batch. The shared rules, in the kernel: the first update after ``reset`` starts the
    integrals at the activation time; a non-finite measurement or result holds the last
    torque and says so; the limits are applied last.

    A law written in Python instead (``KERNEL = None``) implements :meth:`_reset` and
    :meth:`_compute`; the same rules are applied here. It runs in nodes and in
    :func:`drill_plant.simulate.simulate` through :func:`torque_source`, not in batches.
    """

    name: str = "law"
    limits: TorqueLimits = field(default_factory=TorqueLimits)
    KERNEL: ClassVar[int | None] = None
    #: the control period the law is designed for [s] (None: any); an atlas runs it there
    DESIGN_PERIOD: ClassVar[float | None] = None
    #: the measurements it uses, of :data:`MEASURED`; a node refuses an input that lacks one
    READS: ClassVar[tuple[str, ...]] = ("table_speed", "table_twist", "pipe_speed", "bit_speed")

    def reads(self) -> tuple[str, ...]:
        """What this law, as configured, reads of its measurement (docs/controllers.md,
        "Inputs")."""
        return self.READS

    def __post_init__(self) -> None:
        self._last_time: float | None = None
        self._last_torque: float | None = None
        self._state = np.full(LAW_STATE_SIZE, np.nan)

    # -- the compiled kernel ------------------------------------------------
    def kernel(self) -> tuple[int, np.ndarray]:
        """(kernel id, parameter vector): what the compiled loop needs of this law."""
        if self.KERNEL is None:
            raise ConfigError(f"{type(self).__name__} has no compiled kernel (a Python-only law)")
        p = np.zeros(LAW_PARAM_SIZE)
        values = [self.limits.max_torque, self.limits.min_torque, self.limits.max_rate,
                  *self._kernel_parameters()]
        p[:len(values)] = values
        return self.KERNEL, p

    def _kernel_parameters(self) -> list[float]:
        return []

    @property
    def kernel_state(self) -> np.ndarray:
        """The law's running state (time and torque of the last update, integrals, filters)."""
        return self._state

    @staticmethod
    def _meas(m: Measurement) -> tuple[float, ...]:
        return (m.table_speed, m.table_twist, m.pipe_speed, m.bit_speed,
                float(m.angles[0]) if len(m.angles) else math.nan)

    # -- the interface ------------------------------------------------------
    def reset(self, measurement: Measurement) -> None:
        """Activate at ``measurement.time``: integrals restart from zero there."""
        if self.KERNEL is not None:
            kind, p = self.kernel()
            require_core().law_reset(kind, p, self._state, float(measurement.time),
                                     *self._meas(measurement), float(measurement.applied_torque))
            return
        self._last_time = float(measurement.time)
        self._last_torque = (measurement.applied_torque
                             if math.isfinite(measurement.applied_torque) else 0.0)
        self._reset(measurement)

    def update(self, measurement: Measurement) -> Command:
        """Command for one control instant."""
        if self.KERNEL is not None:
            if math.isnan(self._state[0]):
                self.reset(measurement)
            kind, p = self.kernel()
            u, s, eq, sw, rejected = require_core().law_update(
                kind, p, self._state, float(measurement.time), *self._meas(measurement),
                measurement.is_finite())
            return Command(u, s, eq, sw, rejected)
        if self._last_time is None:
            self.reset(measurement)
        held = self._last_torque if self._last_torque is not None else 0.0
        if not measurement.is_finite():
            return Command(held, input_rejected=True)
        dt = max(0.0, float(measurement.time) - self._last_time)
        cmd = self._compute(measurement, dt)
        if not all(math.isfinite(v) for v in (cmd.torque, cmd.sliding_surface,
                                              cmd.equivalent, cmd.switching)):
            return Command(held, input_rejected=True)
        u = self.limits.apply(cmd.torque, self._last_torque, dt)
        self._last_time, self._last_torque = float(measurement.time), u
        self._saturated(u != cmd.torque)
        if u != cmd.torque:
            cmd = Command(u, cmd.sliding_surface, cmd.equivalent, cmd.switching)
        return cmd

    def retune(self, other: "ControlLaw") -> None:
        """Take the gains of ``other`` (same law, already validated), keeping the running state.

        The integrals and the last torque carry over, so a gain change mid-run is bumpless
        in the state and acts from the next update on.
        """
        if type(other) is not type(self):
            raise ConfigError(f"cannot retune {type(self).__name__} with {type(other).__name__}")
        for f in fields(self):
            if f.name != "name":
                setattr(self, f.name, getattr(other, f.name))

    # -- for Python-only laws ----------------------------------------------
    def _reset(self, measurement: Measurement) -> None:
        pass

    def _compute(self, m: Measurement, dt: float) -> Command:
        raise NotImplementedError

    def _saturated(self, saturated: bool) -> None:
        """Hook for anti-windup."""


def torque_source(law: ControlLaw) -> Callable[[float, np.ndarray, np.ndarray], tuple]:
    """Adapter: a law as a torque source of :func:`drill_plant.simulate.simulate`.

    The callable carries the law (``source.law``): a law with a kernel then runs inside
    the compiled loop, the same arithmetic as calling it.
    """
    def source(t: float, angles: np.ndarray, velocities: np.ndarray):
        cmd = law.update(Measurement(t, angles, velocities))
        return cmd.torque, cmd.diagnostics()
    source.law = law  # type: ignore[attr-defined]
    return source
