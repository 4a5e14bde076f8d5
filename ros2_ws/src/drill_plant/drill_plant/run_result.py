"""The result types of runs: :class:`RunResult`, one run (offline, device or read from a bag),
and :class:`BatchResult`, the records of a batch of runs of the closed loop, whose
:meth:`BatchResult.run` is a :class:`RunResult`; :class:`SpeedRecord`, the lean records of a
batch (speeds, applied torque, phase: what the atlas's metrics read). SI units; the state layout
of :mod:`drill_plant.model` (angles, velocities, then the energy terms).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .parameters import DrillStringParameters

#: bits of :attr:`RunResult.flags`
FLAG_LAW_REJECTED = 1
FLAG_DRIVE_SATURATED = 2
FLAG_EVENTS_OVERFLOW = 4
STATUS_NAMES = {0: "completed", 1: "diverged"}


@dataclass
class RunResult:
    """One run: what offline runs, device runs and bag readers return (SI units).

    Row k holds the state at ``time[k]``, the command computed from it, the torque
    applied from ``time[k]`` on, and the friction phase reached at ``time[k]``.

    Attributes
    ----------
    time : ndarray (K,) [s]
    angles, velocities : ndarray (K, N) [rad], [rad/s]; table first, bit last
    commanded_torque : ndarray (K,) [N m]
        The active law's output.
    applied_torque : ndarray (K,) [N m]
        What acted on the table (after the drive's limits, fallbacks, delays).
    bit_torque : ndarray (K,) [N m]
        T_b of Eq. (2) at the sample (:func:`drill_plant.friction.bit_torque`).
    phase : ndarray (K,) of int
    weight_on_bit : ndarray (K,) [N]
    active : ndarray (K,) of str
        Controller in charge at each sample ("" before the first activation).
    diagnostics : dict of name -> ndarray (K,)
        ``sliding_surface`` [rad/s], ``equivalent``, ``switching`` [N m].
    flags : ndarray (K,) of int
        FLAG_* bits (or drill_msgs/DrillState faults for device and bag runs).
    energy : ndarray (K, 3) or None [J]
        Table-torque work, viscous dissipation, friction work.
    status : str
        ``completed``, ``diverged`` or ``incomplete`` (a bag that lacks states).
    message : str
    control_period : float [s]
    params : DrillStringParameters or None
    """

    time: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray
    commanded_torque: np.ndarray
    applied_torque: np.ndarray
    bit_torque: np.ndarray
    phase: np.ndarray
    weight_on_bit: np.ndarray
    active: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    flags: np.ndarray | None = None
    energy: np.ndarray | None = None
    status: str = "completed"
    message: str = ""
    control_period: float = math.nan
    params: DrillStringParameters | None = None
    event_overflows: int = 0

    @property
    def table_speed(self) -> np.ndarray:
        """Rotary-table speed at each sample [rad/s]."""
        return self.velocities[:, 0]

    @property
    def bit_speed(self) -> np.ndarray:
        """Bit speed at each sample [rad/s]."""
        return self.velocities[:, -1]

    @property
    def torque(self) -> np.ndarray:
        """The commanded torque (the name the figures and tables use)."""
        return self.commanded_torque

    @property
    def completed(self) -> bool:
        """The run reached its end (not diverged, not stopped)."""
        return self.status == "completed"


@dataclass
class BatchResult:
    """Records of B runs (arrays with a leading batch axis); :meth:`run` gives one run.

    ``status[i]`` is 0 (completed) or 1 (diverged at ``stop_time[i]``, rows after it NaN).
    """

    time: np.ndarray
    states: np.ndarray          # (B, K, 2N + 3)
    commanded_torque: np.ndarray
    applied_torque: np.ndarray
    bit_torque: np.ndarray
    weight_on_bit: np.ndarray
    diagnostics: np.ndarray     # (B, K, 3): sliding_surface, equivalent, switching
    phase: np.ndarray
    active: np.ndarray          # (B, K) slot index, -1 before the first activation
    flags: np.ndarray
    status: np.ndarray
    stop_time: np.ndarray
    event_overflows: np.ndarray
    law_names: list[list[str]]
    control_period: float
    params: list[DrillStringParameters]

    @property
    def batch(self) -> int:
        """Number of runs B."""
        return self.states.shape[0]

    @property
    def n_bodies(self) -> int:
        """Bodies of the chain N (table, pipes, collar, bit)."""
        return (self.states.shape[2] - 3) // 2

    @property
    def table_speed(self) -> np.ndarray:
        """Rotary-table speed (B, T) [rad/s]."""
        return self.states[:, :, self.n_bodies]

    @property
    def bit_speed(self) -> np.ndarray:
        """Bit speed (B, T) [rad/s]."""
        return self.states[:, :, 2 * self.n_bodies - 1]

    def run(self, i: int) -> RunResult:
        """Run ``i`` as a :class:`RunResult` (rows up to where it stopped)."""
        nb = self.n_bodies
        rows = np.isfinite(self.states[i, :, 0])
        last = int(np.flatnonzero(rows)[-1]) + 1 if rows.any() else 0
        names = np.array([""] + list(self.law_names[i]), dtype=object)
        status = STATUS_NAMES[int(self.status[i])]
        message = "" if status == "completed" else (
            f"integration diverged at t = {self.stop_time[i]:.6g} s "
            "(state rolled back, run stopped)")
        if self.event_overflows[i]:
            message = (message + "; " if message else "") + (
                f"{int(self.event_overflows[i])} integration step(s) held more switches "
                "than located")
        s = slice(0, last)
        return RunResult(
            time=self.time[s].copy(), angles=self.states[i, s, :nb].copy(),
            velocities=self.states[i, s, nb:2 * nb].copy(),
            commanded_torque=self.commanded_torque[i, s].copy(),
            applied_torque=self.applied_torque[i, s].copy(),
            bit_torque=self.bit_torque[i, s].copy(), phase=self.phase[i, s].astype(int),
            weight_on_bit=self.weight_on_bit[i, s].copy(),
            active=names[self.active[i, s].astype(int) + 1],
            diagnostics={"sliding_surface": self.diagnostics[i, s, 0].copy(),
                         "equivalent": self.diagnostics[i, s, 1].copy(),
                         "switching": self.diagnostics[i, s, 2].copy()},
            flags=self.flags[i, s].astype(int), energy=self.states[i, s, 2 * nb:].copy(),
            status=status, message=message, control_period=self.control_period,
            params=self.params[i],
            event_overflows=int(self.event_overflows[i]))


@dataclass
class SpeedRecord:
    """Lean records of B runs of the closed loop: what the atlas's metrics read, a sixth of the
    memory of a :class:`BatchResult` on the 4-body string (SI units).

    ``status[i]`` is 0 (completed) or 1 (diverged at ``stop_time[i]``, rows after it NaN and
    phase -1), as in :class:`BatchResult`.

    Attributes
    ----------
    time : ndarray (K,) [s]
    speeds : ndarray (B, K, 2) [rad/s]
        Rotary-table speed, then bit speed.
    applied_torque : ndarray (B, K) [N m]
    phase : ndarray (B, K) of int8
    status : ndarray (B,) of int8
    stop_time : ndarray (B,) [s]
    control_period : float [s]
    """

    time: np.ndarray
    speeds: np.ndarray
    applied_torque: np.ndarray
    phase: np.ndarray
    status: np.ndarray
    stop_time: np.ndarray
    control_period: float

    @property
    def table_speed(self) -> np.ndarray:
        """Rotary-table speed (B, K) [rad/s]."""
        return self.speeds[:, :, 0]

    @property
    def bit_speed(self) -> np.ndarray:
        """Bit speed (B, K) [rad/s]."""
        return self.speeds[:, :, 1]

    def rows(self, i: int) -> slice:
        """The rows run ``i`` reached (all of them unless it diverged): the rows of
        :meth:`BatchResult.run`."""
        reached = np.isfinite(self.speeds[i, :, 0])
        return slice(0, int(np.flatnonzero(reached)[-1]) + 1 if reached.any() else 0)
