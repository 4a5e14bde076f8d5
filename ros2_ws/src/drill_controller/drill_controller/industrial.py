"""Speed controllers that rigs run: stiff PI, SoftTorque-style tuned PI, Z-Torque.

All act on the table-speed error e = Omega_set - omega_t (Z-Torque on a
corrected error), output clamped to [min_torque, max_torque] (default
[0, 50 kN m]: a top drive does not brake and has a rating), integral with conditional
anti-windup. On activation the integral is set so that the first output
equals the torque acting at that instant (bumpless transfer).

The arithmetic is the compiled kernel of each law (``drill_plant/_control_laws.h``), the
one a controller node and the batched closed loop both run; these classes hold and
validate the parameters.

Z is the drill-pipe characteristic impedance sqrt(k J) of one pipe segment
[N m s/rad]; J_TD the top-drive (rotary-table) inertia [kg m^2].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .base import ConfigError, ControlLaw, TorqueLimits, check_gain

#: sqrt(k_p J_1) of Table 1 [N m s/rad]
LIU_PIPE_IMPEDANCE = math.sqrt(700.0 * 2800.0)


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
    KERNEL = 5
    READS = ("table_speed",)
    target_speed: float = 3.0
    proportional_gain: float = 50.0 * LIU_PIPE_IMPEDANCE
    integral_gain: float = 5.0 * 800.0
    limits: TorqueLimits = field(default_factory=lambda: TorqueLimits(min_torque=0.0,
                                                                      max_torque=50e3))

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gain("proportional_gain", self.proportional_gain, allow_zero=True)
        check_gain("integral_gain", self.integral_gain)
        if not math.isfinite(self.target_speed):
            raise ConfigError(f"target_speed must be finite, got {self.target_speed!r}")

    def _kernel_parameters(self) -> list[float]:
        return [self.target_speed, self.proportional_gain, self.integral_gain]

    @property
    def integral(self) -> float:
        """int e dt of the PI [rad] (set at activation for a bumpless start)."""
        return float(self._state[2])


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
    KERNEL = 6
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

    def _kernel_parameters(self) -> list[float]:
        return [*super()._kernel_parameters(), self.inertia_compensation, self.acceleration_filter]


#: Z-Torque's pipe-torque sources: a torque sub on the top pipe, or the drive's estimate
PIPE_TORQUE_SOURCES = ("drive_estimate", "torque_sub")


@dataclass
class ZTorque(SpeedPI):
    """Z-Torque: a stiff speed PI on e = Omega_set - omega_f - wave_gain tau_bp / Z.

    The top drive is made to look like a matched impedance to the torsional waves coming
    up the string (Aarsnes, di Meglio & Shor 2018, eqs. 14-15; Dwars 2015): the speed
    reference is lowered by the band-passed top-pipe torque over the pipe impedance Z.
    omega_f is the encoder speed low-passed (``encoder_filter``); tau_bp is the pipe torque
    high-passed (``torque_highpass``: only the wave, not the mean drilling torque) and
    low-passed (``torque_lowpass``). Two forms a rig can run (``pipe_torque``):

    * ``torque_sub``: the torque measured on the top pipe, k_1 (phi_t - phi_1) with the
      sub calibrated to the top link (``torque_sub_stiffness`` [N m/rad]);
    * ``drive_estimate``: drive torque minus J_TD times the top drive's acceleration, both
      over the same control period and through the same filter, so the drive's own
      command cancels out of the estimate (it is the pipe torque when J_TD is right).

    Defaults are the published tuning (DrillPyze ``controllers.z_torque``, after Aarsnes et
    al. 2018): Kp = 100 Z and Ki = 5 J_TD (a stiff inner loop, which the impedance feedback
    needs), wave gain 1 (feedback 1/Z), 1 ms encoder and low-pass filters, 10 s high-pass,
    no drive lag. NORCE's TopdriveController uses wave gain 0.25, high-pass 20 s, low-pass
    5 ms, encoder 2 ms (docs/controllers.md). ``proportional_gain`` / ``integral_gain``
    left unset follow Z and J_TD.
    """

    name: str = "z_torque"
    KERNEL = 7

    def reads(self) -> tuple[str, ...]:
        """What Z-Torque reads: the table speed and the pipe torque (twist with a torque sub, else
        the drive torque)."""
        return ("table_speed", "table_twist") if self.pipe_torque == "torque_sub" else (
            "table_speed", "drive_torque")
    DESIGN_PERIOD = 0.001  # its 1 ms encoder and torque filters must be resolved
    impedance: float = LIU_PIPE_IMPEDANCE
    top_drive_inertia: float = 800.0
    wave_gain: float = 1.0
    encoder_filter: float = 0.001
    drive_filter: float = 0.0
    torque_lowpass: float = 0.001
    torque_highpass: float = 10.0
    pipe_torque: str = "drive_estimate"
    torque_sub_stiffness: float = 700.0
    proportional_gain: float = float("nan")
    integral_gain: float = float("nan")

    def __post_init__(self) -> None:
        for name in ("impedance", "top_drive_inertia", "torque_sub_stiffness"):
            check_gain(name, getattr(self, name))
        for name in ("wave_gain", "encoder_filter", "drive_filter", "torque_lowpass",
                     "torque_highpass"):
            check_gain(name, getattr(self, name), allow_zero=True)
        if self.pipe_torque not in PIPE_TORQUE_SOURCES:
            raise ConfigError(
                f"pipe_torque must be one of {PIPE_TORQUE_SOURCES}, got {self.pipe_torque!r}")
        if math.isnan(self.proportional_gain):
            self.proportional_gain = 100.0 * self.impedance
        if math.isnan(self.integral_gain):
            self.integral_gain = 5.0 * self.top_drive_inertia
        super().__post_init__()

    def _kernel_parameters(self) -> list[float]:
        return [*super()._kernel_parameters(), self.impedance, self.top_drive_inertia,
                self.wave_gain, self.encoder_filter, self.drive_filter,
                float(self.pipe_torque == "torque_sub"), self.torque_lowpass, self.torque_highpass,
                self.torque_sub_stiffness]
