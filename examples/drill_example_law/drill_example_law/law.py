"""A speed PI with twist-rate damping, written in Python only: an example plugin law.

u = Kp e + Ki int e dt + Kd (omega_1 - omega_t),  e = Omega_set - omega_t

The last term feeds back the rate of the top pipe's twist (first pipe speed minus table
speed), damping the torsional wave at the top. Clamped to [min_torque, max_torque] by the
shared limits; the integral starts at activation so that the first output equals the torque
acting (bumpless), and stops while the output is clamped (anti-windup).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from drill_controller.base import (Command, ConfigError, ControlLaw, Measurement, TorqueLimits,
                                   check_gain)


@dataclass
class DampedSpeedPI(ControlLaw):
    """Speed PI plus twist-rate damping (SI units).

    Attributes
    ----------
    target_speed : float [rad/s]
    proportional_gain : float [N m s/rad]
    integral_gain : float [N m/rad]
    damping_gain : float [N m s/rad]
    """

    name: str = "damped_pi"
    target_speed: float = 3.0
    proportional_gain: float = 2000.0
    integral_gain: float = 800.0
    damping_gain: float = 1500.0
    limits: TorqueLimits = field(default_factory=lambda: TorqueLimits(min_torque=0.0,
                                                                      max_torque=50e3))

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("proportional_gain", "integral_gain", "damping_gain"):
            check_gain(name, getattr(self, name), allow_zero=name != "integral_gain")
        if not math.isfinite(self.target_speed):
            raise ConfigError(f"target_speed must be finite, got {self.target_speed!r}")
        self._integral = 0.0
        self._clamped = False

    def _reset(self, m: Measurement) -> None:
        error = self.target_speed - m.table_speed
        damping = self.damping_gain * (m.pipe_speed - m.table_speed)
        self._integral = (
            (m.applied_torque - self.proportional_gain * error - damping) / self.integral_gain)
        self._clamped = False

    def _compute(self, m: Measurement, dt: float) -> Command:
        error = self.target_speed - m.table_speed
        if not self._clamped:
            self._integral += dt * error
        p_part = self.proportional_gain * error + self.damping_gain * (
            m.pipe_speed - m.table_speed)
        return Command(p_part + self.integral_gain * self._integral, equivalent=p_part,
                       switching=self.integral_gain * self._integral)

    def _saturated(self, saturated: bool) -> None:
        self._clamped = saturated
