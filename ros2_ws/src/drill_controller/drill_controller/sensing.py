"""What a controller is given: the truth, or what a rig's sensors, telemetry and an observer make
of it.

A :class:`Sensing` names the source of a law's measurement:

* ``truth``: the simulated state, every body at the control rate (the paper's assumption);
* ``surface``: the surface sensors as read (table angle and speed, drive torque), every other
  body from the observer on them alone;
* ``mud_pulse``, ``wired_pipe``: the same, the observer also on the telemetry frames.

:class:`SensingChain` is one run of it: each control instant, the true state goes through the
sensors and the link, the observer estimates, and the law gets a
:class:`~drill_controller.base.Measurement` of the table as read and the rest as estimated (the
industrial laws, which use the table speed and the drive torque, so run on surface values). It
keeps the estimates beside the truth for the study's error figures.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from drill_plant.parameters import DrillStringParameters
from drill_plant.sensors import SurfaceReading, SurfaceSensors
from drill_plant.telemetry import Frame, Telemetry, TelemetryLink

from .base import Measurement
from .observer import Estimate, ObserverSettings, StringObserver

MODES = ("truth", "surface", "mud_pulse", "wired_pipe")


@dataclass(frozen=True)
class Sensing:
    """A sensing mode and its parts (see the module docstring)."""

    mode: str = "truth"
    sensors: SurfaceSensors = SurfaceSensors()
    telemetry: Telemetry | None = None
    observer: ObserverSettings = ObserverSettings()

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"sensing mode must be one of {MODES}, got {self.mode!r}")

    @classmethod
    def of(cls, mode: str, **telemetry) -> "Sensing":
        """A mode at its defaults; ``telemetry`` changes the link's (``bit_rate=12.0``)."""
        if mode in ("mud_pulse", "wired_pipe"):
            return cls(mode, telemetry=Telemetry.of(mode, **telemetry))
        if telemetry:
            raise ValueError(
                f"sensing mode {mode!r} has no telemetry to set ({sorted(telemetry)})")
        return cls(mode)

    @classmethod
    def from_dict(cls, data: dict) -> "Sensing":
        """A scenario's ``sensing:`` mapping: ``{mode, sensors: {...}, telemetry: {...}, observer:
        {...}}`` (each part's names as in :class:`SurfaceSensors`, :meth:`Telemetry.of`,
        :class:`ObserverSettings`).

        Raises
        ------
        ValueError
            One line naming what is wrong.
        """
        if not isinstance(data, dict) or set(data) - {"mode", "sensors", "telemetry", "observer"}:
            raise ValueError(f"sensing takes mode, sensors, telemetry, observer; got {data!r}")
        parts = {}
        for key in ("sensors", "telemetry", "observer"):
            parts[key] = data.get(key) or {}
            if not isinstance(parts[key], dict):
                raise ValueError(f"sensing.{key} must map setting -> value, got {parts[key]!r}")
        try:
            base = cls.of(str(data.get("mode", "truth")), **parts["telemetry"])
            return dataclasses.replace(base, sensors=SurfaceSensors(**parts["sensors"]),
                                       observer=ObserverSettings(**parts["observer"]))
        except TypeError as exc:
            raise ValueError(f"sensing: {exc}") from None

    def link(self) -> Telemetry:
        """The telemetry link of these settings (``none`` when there is no downhole tool)."""
        return self.telemetry if self.telemetry is not None else Telemetry(mode="none")


def known_model(nominal: DrillStringParameters):
    """The string a controller may know: the nominal one with the Table-2 estimates of J_t, k_p,
    c_p, c_rt (``drill_controller.smc.Estimates``), never the true plant."""
    from drill_plant.model import DrillStringModel

    from .smc import Estimates
    est = Estimates()
    known = nominal.replace(table_inertia=est.table_inertia, pipe_stiffness=est.pipe_stiffness,
                            pipe_damping=est.pipe_damping,
                            table_viscous_damping=est.table_viscous_damping)
    return DrillStringModel.from_parameters(known)


@dataclass
class SensingChain:
    """Sensors, link and observer of one run, on the model ``known``."""

    sensing: Sensing
    known: DrillStringParameters
    control_period: float
    log: dict = field(default_factory=lambda: {k: []
                                               for k in ("time", "bit_speed", "bit_speed_estimate",
                                                                    "bit_speed_std", "frames")})

    def __post_init__(self) -> None:
        link = self.sensing.link()
        self._link = TelemetryLink(link)
        settings = self.sensing.observer
        if link.mode != "none":
            settings = dataclasses.replace(settings,
                                           history=max(settings.history, link.latency + 5.0))
        variance = {f.name: f.quantum() ** 2 / 12.0
                    for f in link.fields} if link.mode != "none" else {}
        self._observer = None if self.sensing.mode == "truth" else StringObserver(
            known_model(self.known), self.control_period, self.sensing.sensors, variance, settings)

    @property
    def observer(self) -> StringObserver | None:
        """The chain's observer (None when the law reads the truth or the surface alone)."""
        return self._observer

    def estimate(self, k: int, t: float, reading: SurfaceReading,
                 frames: list[Frame]) -> tuple[Measurement, Estimate]:
        """What the law is given at control instant ``k`` (time ``t``) from the surface ``reading``
        and the telemetry ``frames`` that arrived since the last instant, and the observer's
        estimate: what is measured is given as measured (the table), the rest as estimated. The
        observer node calls this with what it receives; :meth:`measurement` with what the chain
        itself reads."""
        e = self._observer.step(k, reading, frames)
        angles, velocities = e.angles.copy(), e.velocities.copy()
        angles[0], velocities[0] = reading.table_angle, reading.table_speed
        return Measurement(t, angles, velocities, reading.drive_torque), e

    def measurement(self, k: int, true: Measurement) -> Measurement:
        """The law's measurement at control instant ``k`` from the true one."""
        if self._observer is None:
            est = true
        else:
            reading = self.sensing.sensors.read(
                k, float(true.angles[0]), float(true.velocities[0]), float(true.applied_torque))
            frames = self._link.step(true.time, {"bit_speed": float(true.velocities[-1])})
            est, e = self.estimate(k, true.time, reading, frames)
            self.log["bit_speed_std"].append(e.bit_speed_std)
            self.log["frames"].append(len(frames))
        self.log["time"].append(true.time)
        self.log["bit_speed"].append(float(true.velocities[-1]))
        self.log["bit_speed_estimate"].append(float(est.velocities[-1]))
        return est

    def arrays(self) -> dict[str, np.ndarray]:
        """The chain's log (estimates, errors, frames per step) as arrays."""
        return {k: np.asarray(v) for k, v in self.log.items()}
