"""Node parameters of the surface sensors and the telemetry link, shared by every node that needs
them.

The plant reads its surface sensors with ``sensors.*``; the telemetry node runs its link with
``telemetry.*``; the observer is given both (a rig knows its sensors' and its link's data
sheets). One declaration here, so the three nodes and a scenario name them alike::

    -p sensors.speed_noise:=0.005 -p telemetry.mode:=mud_pulse -p telemetry.bit_rate:=12.0

A ``telemetry.*`` number left at -1 takes the mode's default (:class:`~.telemetry.Telemetry`:
mud pulse 3 bit/s over 3,000 m; wired pipe 57,600 bit/s, 10 ms).
"""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from .node_main import ConfigurationError, Param
from .sensors import SurfaceSensors
from .telemetry import MODES as LINK_MODES, Telemetry

_SENSOR_UNITS = ({"speed_noise": "rad/s", "angle_noise": "rad", "torque_noise": "N*m",
                  "speed_quantum": "rad/s", "angle_quantum": "rad", "torque_quantum": "N*m",
                  "speed_bias": "rad/s", "torque_bias": "N*m"})

#: ``sensors.*``: the surface sensors (drill_plant.sensors.SurfaceSensors), at its defaults
SENSOR_PARAMETERS = {
    f"sensors.{f.name}": Param(f.default, f"surface sensors: {f.name.replace('_', ' ')}"
                               + (f" [{_SENSOR_UNITS[f.name]}]" if f.name in _SENSOR_UNITS
                                  else " (noise seed)"), minimum=0 if f.name != "speed_bias"
                                  and f.name != "torque_bias" else None)
    for f in dataclasses.fields(SurfaceSensors)}

_LINK_SETTINGS = {"bit_rate": "[bit/s]", "overhead_bits": "(sync, parity, other quantities) [bit]",
                  "bit_speed_bits": "(bits of the bit speed in a frame)",
                  "bit_speed_max": "(top of its range) [rad/s]",
                  "depth": "(measured depth of the downhole tool) [m]",
                  "signal_speed": "(pulse speed in mud, or the wire's) [m/s]",
                  "decode_delay": "[s]", "bit_error_rate": "(probability a bit is received wrong)",
                  "seed": "(bit-error seed)"}
_INTEGER_SETTINGS = {"overhead_bits", "bit_speed_bits", "seed"}

#: ``telemetry.*``: the downhole link (drill_plant.telemetry.Telemetry); -1: the mode's default
TELEMETRY_PARAMETERS = {
    "telemetry.mode": Param("none", f"downhole telemetry: one of {list(LINK_MODES)}"),
    **{f"telemetry.{name}": Param(-1 if name in _INTEGER_SETTINGS else -1.0,
                                  f"telemetry {name.replace('_', ' ')} {unit}; -1: the mode's "
                                  "default", minimum=-1) for name, unit in _LINK_SETTINGS.items()},
}


def sensors_from(values: Mapping[str, Any]) -> SurfaceSensors:
    """The sensors of declared ``sensors.*`` values; ConfigurationError naming the parameter."""
    try:
        return SurfaceSensors(**{k.split(".", 1)[1]: v for k, v in values.items()
                                 if k.startswith("sensors.")})
    except ValueError as exc:
        raise ConfigurationError(f"parameter {exc}") from None


def telemetry_from(values: Mapping[str, Any]) -> Telemetry:
    """The link of declared ``telemetry.*`` values (-1: the mode's default); ConfigurationError
    naming it."""
    mode = values["telemetry.mode"]
    if mode not in LINK_MODES:
        raise ConfigurationError(
            f"parameter telemetry.mode must be one of {list(LINK_MODES)}, got {mode!r}")
    changes = {k.split(".", 1)[1]: v for k, v in values.items()
               if k.startswith("telemetry.") and k != "telemetry.mode" and v != -1}
    try:
        return Telemetry.of(mode, **changes)
    except ValueError as exc:
        raise ConfigurationError(f"parameter {exc}") from None


def sensing_arguments(sensors: Mapping[str, Any] | None = None,
                      telemetry: Mapping[str, Any] | None = None,
                      mode: str | None = None) -> dict[str, Any]:
    """``name -> value`` parameters for a node from a scenario's ``sensing`` mapping parts."""
    out: dict[str, Any] = {}
    for key, value in (sensors or {}).items():
        out[f"sensors.{key}"] = value
    if mode is not None:
        out["telemetry.mode"] = mode
    for key, value in (telemetry or {}).items():
        out[f"telemetry.{key}"] = value
    return out
