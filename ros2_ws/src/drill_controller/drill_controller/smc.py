"""The paper's sliding-mode controllers (Section 3, Eqs. (29)-(33)) and the baseline.

All share the surface of Eq. (29), integrated from the activation instant::

    s = (x1 - Omega_d) + lambda * int (x1 - Omega_d) dt + lambda * int (x1 - x_b) dt

and the equivalent control of Eq. (30) from the estimated parameters::

    u_eq = (c_p + c_rt) x1 - c_p x3 + k_p x2 - J_t lambda (x1 - Omega_d) - J_t lambda (x1 - x_b)

(x1 table speed, x2 = phi_t - phi_1, x3 first-pipe speed, x_b bit speed; hats
omitted). They differ in the switching control u_sw. The reaching gain of Eq. (13) is
sigma = M_cp |x1 - x3| + M_crt |x1| + M_kp |x2| + M_jt lambda |x1 - Omega_d|
+ M_jt lambda |x1 - x_b| + eta.

The arithmetic is the compiled kernel of each law (``drill_plant/_control_laws.h``), the
one a controller node and the batched closed loop both run; these classes hold and
validate the parameters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .base import ConfigError, ControlLaw, check_gain


@dataclass
class Estimates:
    """Estimated parameters and uncertainty bounds (Table 2).

    Attributes
    ----------
    table_inertia : float
        J_t-hat [kg m^2].
    pipe_stiffness : float
        k_p-hat [N m/rad].
    pipe_damping : float
        c_p-hat [N m s/rad].
    table_viscous_damping : float
        c_rt-hat [N m s/rad].
    bound_table_inertia, bound_pipe_stiffness, bound_pipe_damping, bound_table_viscous_damping :
    float
        M_jt, M_kp, M_cp, M_crt: bounds on |estimate - true value|.
    """

    table_inertia: float = 800.0
    pipe_stiffness: float = 630.0
    pipe_damping: float = 120.0
    table_viscous_damping: float = 350.0
    bound_table_inertia: float = 150.0
    bound_pipe_stiffness: float = 100.0
    bound_pipe_damping: float = 40.0
    bound_table_viscous_damping: float = 70.0

    def __post_init__(self) -> None:
        for name, v in vars(self).items():
            if isinstance(v, bool) or not isinstance(v, (int,
                                                         float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"estimates.{name} must be a finite number >= 0, got {v!r}")
        if self.table_inertia <= 0:
            raise ConfigError(f"estimates.table_inertia must be > 0, got {self.table_inertia!r}")


@dataclass
class SlidingModeBase(ControlLaw):
    """Surface (29) and equivalent control (30); subclasses give u_sw.

    Attributes
    ----------
    target_speed : float
        Omega_d [rad/s].
    surface_gain : float
        lambda [1/s].
    estimates : Estimates
    """

    target_speed: float = 3.0
    surface_gain: float = 0.3
    estimates: Estimates = field(default_factory=Estimates)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gain("surface_gain", self.surface_gain)
        if not math.isfinite(self.target_speed):
            raise ConfigError(f"target_speed must be finite, got {self.target_speed!r}")

    def _kernel_parameters(self) -> list[float]:
        e = self.estimates
        return [self.target_speed, self.surface_gain, e.table_inertia, e.pipe_stiffness,
                e.pipe_damping, e.table_viscous_damping, e.bound_table_inertia,
                e.bound_pipe_stiffness, e.bound_pipe_damping, e.bound_table_viscous_damping,
                *self._switching_parameters()]

    def _switching_parameters(self) -> list[float]:
        raise NotImplementedError

    @property
    def surface_integrals(self) -> tuple[float, float]:
        """(int (x1 - Omega_d) dt, int (x1 - x_b) dt) since the activation [rad]."""
        return float(self._state[2]), float(self._state[3])


@dataclass
class SMC1(SlidingModeBase):
    """SMC-I: u_sw = -sigma sgn(s), Eq. (31). Chatters at any sample period."""

    name: str = "smc1"
    KERNEL = 1
    eta: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gain("eta", self.eta)

    def _switching_parameters(self) -> list[float]:
        return [self.eta]


@dataclass
class SMC2(SlidingModeBase):
    """SMC-II: u_sw = -sigma s / (|s| + delta) - kappa s, Eq. (32)."""

    name: str = "smc2"
    KERNEL = 2
    eta: float = 1.0
    delta: float = 0.1
    kappa: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gain("eta", self.eta)
        check_gain("delta", self.delta)
        check_gain("kappa", self.kappa, allow_zero=True)

    def _switching_parameters(self) -> list[float]:
        return [self.eta, self.delta, self.kappa]


TABLE_TERMS = ("speed", "angle")


@dataclass
class SMC3(SlidingModeBase):
    """SMC-III, Eq. (33): every bound term fades with exp(-delta2 * int |term| dt).

    ``table_term="speed"`` uses M_crt |x1| (Eq. (24), the default);
    ``"angle"`` the literal M_crt |phi_t| of Eq. (33) (see docs).
    """

    name: str = "smc3"
    KERNEL = 3
    delta1: float = 1e-2
    delta2: float = 1e-5
    kappa: float = 1.0
    table_term: str = "speed"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gain("delta1", self.delta1)
        check_gain("delta2", self.delta2, allow_zero=True)
        check_gain("kappa", self.kappa, allow_zero=True)
        if self.table_term not in TABLE_TERMS:
            raise ConfigError(f"table_term must be one of {TABLE_TERMS}, got {self.table_term!r}")

    def _switching_parameters(self) -> list[float]:
        return [self.delta1, self.delta2, self.kappa, float(TABLE_TERMS.index(self.table_term))]


@dataclass
class Baseline(SlidingModeBase):
    """Reconstruction of the sliding-mode controller of the paper's ref. [5].

    Labelled reconstruction (the exact law of Navarro-Lopez & Liceaga-Castro
    2009 is not available to us): the same surface and equivalent control,
    with a fixed switching gain W that is not derived from the uncertainty
    bounds: u_sw = -W s / (|s| + delta).
    """

    name: str = "baseline"
    KERNEL = 4
    switching_gain: float = 300.0
    delta: float = 0.1

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gain("switching_gain", self.switching_gain, allow_zero=True)
        check_gain("delta", self.delta)

    def _switching_parameters(self) -> list[float]:
        return [self.switching_gain, self.delta]
