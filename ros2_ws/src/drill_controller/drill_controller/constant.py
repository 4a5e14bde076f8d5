"""Open-loop constant torque (the regime before the paper's switch-on at 33 s)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from .base import ConfigError, ControlLaw


@dataclass
class ConstantTorque(ControlLaw):
    """u = torque [N m]."""

    name: str = "constant"
    torque: float = 3300.0
    KERNEL = 0
    READS = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        if not math.isfinite(self.torque):
            raise ConfigError(f"torque must be finite, got {self.torque!r}")

    def _kernel_parameters(self) -> list[float]:
        return [self.torque]
