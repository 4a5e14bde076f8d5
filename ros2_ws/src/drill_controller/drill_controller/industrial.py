"""Speed controllers that rigs run: stiff PI, SoftTorque-style tuned PI, Z-Torque.

All act on the table-speed error e = Omega_set - omega_t (Z-Torque on a
corrected error), output clamped to [min_torque, max_torque] (default
[0, 50 kN m]: a top drive does not brake and has a rating), integral with conditional
anti-windup. On activation the integral is set so that the first output
equals the torque acting at that instant (bumpless transfer).

Z is the drill-pipe characteristic impedance sqrt(k J) of one pipe segment
[N m s/rad]; J_TD the top-drive (rotary-table) inertia [kg m^2].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .base import Command, ConfigError, ControlLaw, Measurement, TorqueLimits, check_gain

#: sqrt(k_p J_1) of Table 1 [N m s/rad]
LIU_PIPE_IMPEDANCE = math.sqrt(700.0 * 2800.0)


def _lowpass(prev: float, value: float, dt: float, tau: float) -> float:
    """Exact discrete first-order low-pass step."""
    if tau <= 0 or dt <= 0:
        return value if dt > 0 or tau <= 0 else prev
    a = 1.0 - math.exp(-dt / tau)
    return prev + a * (value - prev)


@dataclass
class SpeedPI(ControlLaw):
    """T = Kp e + Ki int e dt on the table speed.

    Attributes
    ----------
    target_speed : float [rad/s]
    proportional_gain : float [N m s/rad]
    integral_gain : float [N m/rad]
    """

    name: str = "speed_pi"
    target_speed: float = 3.0
    proportional_gain: float = 50.0 * LIU_PIPE_IMPEDANCE
    integral_gain: float = 5.0 * 800.0
    limits: TorqueLimits = field(default_factory=lambda: TorqueLimits(min_torque=0.0, max_torque=50e3))

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gain("proportional_gain", self.proportional_gain, allow_zero=True)
        check_gain("integral_gain", self.integral_gain)
        if not math.isfinite(self.target_speed):
            raise ConfigError(f"target_speed must be finite, got {self.target_speed!r}")
        self._integral = 0.0
        self._was_saturated = False

    def speed_error(self, m: Measurement, dt: float) -> float:
        return self.target_speed - m.table_speed

    def _reset(self, m: Measurement) -> None:
        self._was_saturated = False
        self._filters_reset(m)
        e = self.speed_error(m, 0.0)
        self._integral = (self._last_torque - self.proportional_gain * e) / self.integral_gain

    def _filters_reset(self, m: Measurement) -> None:
        pass

    def _compute(self, m: Measurement, dt: float) -> Command:
        e = self.speed_error(m, dt)
        if not self._was_saturated:
            self._integral += dt * e
        p_part, i_part = self.proportional_gain * e, self.integral_gain * self._integral
        return Command(p_part + i_part, 0.0, p_part, i_part)

    def _saturated(self, saturated: bool) -> None:
        self._was_saturated = saturated


@dataclass
class StiffPI(SpeedPI):
    """Stiff speed PI: Kp = 50 Z, Ki = 5 J_TD (drives the table at constant speed)."""

    name: str = "stiff_pi"


@dataclass
class SoftTorque(SpeedPI):
    """SoftTorque/SoftSpeed-style tuned PI: Kp = 4 Z, Ki = (2 pi f)^2 (J_TD - I_c).

    The top drive is made to absorb torsional waves near the tuning frequency
    f (set it to the string's stick-slip frequency). Optional inertia
    compensation adds I_c d(omega_t)/dt (filtered).

    Attributes
    ----------
    tuning_frequency : float [Hz]
    top_drive_inertia : float [kg m^2]
    inertia_compensation : float I_c [kg m^2]
    acceleration_filter : float [s]
    """

    name: str = "soft_torque"
    impedance: float = LIU_PIPE_IMPEDANCE
    tuning_frequency: float = 0.2
    top_drive_inertia: float = 800.0
    inertia_compensation: float = 0.0
    acceleration_filter: float = 0.005
    proportional_gain: float = float("nan")
    integral_gain: float = float("nan")

    def __post_init__(self) -> None:
        check_gain("impedance", self.impedance)
        check_gain("tuning_frequency", self.tuning_frequency)
        check_gain("top_drive_inertia", self.top_drive_inertia)
        check_gain("inertia_compensation", self.inertia_compensation, allow_zero=True)
        if self.inertia_compensation >= self.top_drive_inertia:
            raise ConfigError("inertia_compensation must be below top_drive_inertia")
        if math.isnan(self.proportional_gain):
            self.proportional_gain = 4.0 * self.impedance
        if math.isnan(self.integral_gain):
            self.integral_gain = (2 * math.pi * self.tuning_frequency) ** 2 * (
                self.top_drive_inertia - self.inertia_compensation)
        super().__post_init__()
        self._prev_speed = 0.0
        self._accel = 0.0

    def _filters_reset(self, m: Measurement) -> None:
        self._prev_speed, self._accel = m.table_speed, 0.0

    def _compute(self, m: Measurement, dt: float) -> Command:
        cmd = super()._compute(m, dt)
        if dt > 0:
            raw = (m.table_speed - self._prev_speed) / dt
            self._accel = _lowpass(self._accel, raw, dt, self.acceleration_filter)
        self._prev_speed = m.table_speed
        comp = self.inertia_compensation * self._accel
        return Command(cmd.torque + comp, 0.0, cmd.equivalent + comp, cmd.switching)


@dataclass
class ZTorque(SpeedPI):
    """Z-Torque: the PI acts on e = Omega_set - omega_f - 0.25 tau_hat / Z.

    tau_hat = (motor torque - J_TD * filtered acceleration) is the estimated
    pipe torque at the surface, high-passed (``torque_highpass``) so only the
    torsional wave, not the mean drilling torque, feeds back, and low-passed
    (``torque_lowpass``). omega_f is the encoder speed low-passed
    (``encoder_filter``); the command passes a drive lag (``drive_filter``).

    The acceleration feedback needs a fast loop: with the stiff gains it is
    unstable at a 10 ms control period and stable at 1 ms (docs/controllers.md).
    """

    name: str = "z_torque"
    impedance: float = LIU_PIPE_IMPEDANCE
    top_drive_inertia: float = 800.0
    wave_gain: float = 0.25
    encoder_filter: float = 0.002
    drive_filter: float = 0.005
    acceleration_filter: float = 0.005
    torque_lowpass: float = 0.005
    torque_highpass: float = 20.0

    def __post_init__(self) -> None:
        for name in ("impedance", "top_drive_inertia"):
            check_gain(name, getattr(self, name))
        for name in ("wave_gain", "encoder_filter", "drive_filter", "acceleration_filter",
                     "torque_lowpass", "torque_highpass"):
            check_gain(name, getattr(self, name), allow_zero=True)
        super().__post_init__()
        self._filters_reset(None)

    def _filters_reset(self, m: Measurement | None) -> None:
        w = m.table_speed if m is not None else 0.0
        u = self._last_torque or 0.0
        self._speed_f = w
        self._prev_speed_f = w
        self._accel_f = 0.0
        self._torque_lp = 0.0
        self._torque_mean = u

    def speed_error(self, m: Measurement, dt: float) -> float:
        if dt > 0:
            self._speed_f = _lowpass(self._speed_f, m.table_speed, dt, self.encoder_filter)
            raw_acc = (self._speed_f - self._prev_speed_f) / dt
            self._accel_f = _lowpass(self._accel_f, raw_acc, dt, self.acceleration_filter)
            self._prev_speed_f = self._speed_f
            # the motor torque is what was last applied (after the limits), not the raw PI output
            pipe_torque = self._last_torque - self.top_drive_inertia * self._accel_f
            self._torque_mean = _lowpass(self._torque_mean, pipe_torque, dt, self.torque_highpass)
            self._torque_lp = _lowpass(self._torque_lp, pipe_torque - self._torque_mean, dt,
                                       self.torque_lowpass)
        return (self.target_speed - self._speed_f
                - self.wave_gain * self._torque_lp / self.impedance)

    def _compute(self, m: Measurement, dt: float) -> Command:
        cmd = super()._compute(m, dt)
        drive = _lowpass(self._last_torque, cmd.torque, dt, self.drive_filter)
        return Command(drive, 0.0, cmd.equivalent, cmd.switching)
