"""What the surface measures of the top drive: speed, angle and drive torque (no ROS).

A rig measures its top drive at 100 Hz or faster (../shared/references/FIELD.md, "Sensing on a
rig"): the speed and the angle from the motor's encoder, the drive torque from the motor
current (so it includes the top-drive inertia's share). :class:`SurfaceSensors` turns the true
values of one control instant into those readings: a bias, Gaussian noise and a quantum per
quantity. The noise of sample ``k`` depends on (seed, k) only, so a run is the same whatever
else is drawn, and the offline loop and a node give the same readings.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SurfaceReading:
    """The surface sensors at one instant (SI units).

    Attributes
    ----------
    table_angle : float
        [rad]
    table_speed : float
        [rad/s]
    drive_torque : float
        [N m], the torque the drive produces (the applied torque).
    """

    table_angle: float
    table_speed: float
    drive_torque: float


NOISE_BLOCK = 1024


@functools.lru_cache(maxsize=256)
def _noise_block(seed: int, block: int) -> np.ndarray:
    """The noise draws of samples ``block * NOISE_BLOCK`` onwards, as :meth:`SurfaceSensors.read`
    draws them (an atlas's batches of one seed read each block once per process)."""
    ks = range(block * NOISE_BLOCK, (block + 1) * NOISE_BLOCK)
    return np.array([np.random.default_rng([seed, k]).standard_normal(3) for k in ks])


def _quantise(value: float, quantum: float) -> float:
    return value if quantum <= 0 else quantum * round(value / quantum)


@dataclass(frozen=True)
class SurfaceSensors:
    """Top-drive speed, angle and torque as a rig's sensors give them.

    Parameters
    ----------
    speed_noise, angle_noise, torque_noise : float
        Standard deviation of the Gaussian noise [rad/s], [rad], [N m].
    speed_quantum, angle_quantum, torque_quantum : float
        Resolution of each reading (0: none) [rad/s], [rad], [N m]. The default angle quantum is
        a 4,096-count encoder.
    speed_bias, torque_bias : float
        Constant offsets [rad/s], [N m].
    seed : int
        Seed of the noise.
    """

    speed_noise: float = 0.005
    angle_noise: float = 0.0
    torque_noise: float = 50.0
    speed_quantum: float = 0.0
    angle_quantum: float = 2 * math.pi / 4096
    torque_quantum: float = 10.0
    speed_bias: float = 0.0
    torque_bias: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("speed_noise", "angle_noise", "torque_noise", "speed_quantum",
                     "angle_quantum", "torque_quantum"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"sensors.{name} must be a finite number >= 0, got {v!r}")
        for name in ("speed_bias", "torque_bias"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"sensors.{name} must be finite")

    def read(self, k: int, table_angle: float, table_speed: float,
             drive_torque: float) -> SurfaceReading:
        """The readings of control instant ``k`` from the true values."""
        n = np.random.default_rng([self.seed, k]).standard_normal(3)
        return SurfaceReading(
            _quantise(table_angle + self.angle_noise * n[0], self.angle_quantum),
            _quantise(table_speed + self.speed_bias + self.speed_noise * n[1], self.speed_quantum),
            _quantise(drive_torque + self.torque_bias + self.torque_noise * n[2],
                      self.torque_quantum))

    def noise(self, k: int) -> np.ndarray:
        """The standard normal draws (angle, speed, torque) of sample ``k``, as :meth:`read` draws
        them (from blocks kept per process: a batch reads each block once)."""
        return _noise_block(self.seed, k // NOISE_BLOCK)[k % NOISE_BLOCK]

    def parameters(self) -> np.ndarray:
        """angle, speed, torque noise; speed, torque bias; angle, speed, torque quantum (the
        compiled batch's order, ``drill_plant._hybrid_core.sensed_step``)."""
        return np.array([self.angle_noise, self.speed_noise, self.torque_noise, self.speed_bias,
                         self.torque_bias, self.angle_quantum, self.speed_quantum,
                         self.torque_quantum], dtype=float)

    def variances(self) -> tuple[float, float, float]:
        """Variance of each reading's error (noise plus uniform quantisation) [SI^2]: the
        observer's R."""
        def var(noise: float, quantum: float) -> float:
            return noise * noise + quantum * quantum / 12.0
        return (var(self.angle_noise, self.angle_quantum), var(
            self.speed_noise, self.speed_quantum), var(self.torque_noise, self.torque_quantum))
