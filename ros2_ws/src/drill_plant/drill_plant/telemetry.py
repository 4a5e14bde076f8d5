"""Downhole telemetry: mud-pulse and wired drill pipe, as frames that reach the surface late (no
ROS).

A downhole tool samples its quantities at the start of a frame, sends the frame bit by bit at the
link's bit rate, and the surface has it once the last bit has travelled up the string and been
decoded::

    arrival = sample_time + frame_bits / bit_rate + depth / signal_speed + decode_delay

The defaults are inside ../shared/references/FIELD.md's ranges ("Sensing on a rig"): mud-pulse at
3 bit/s (1-12 bit/s; about 5 on average), a 100-bit frame in which the bit speed takes 10 bits
(the rest is the sync word, parity and the other downhole quantities), so the bit speed is
refreshed every 33 s (FIELD.md: about every 30-60 s), and 3,000 m of mud at 1,300 m/s plus
0.2 s of decoding, so a value is 2.5 s old when the last bit is decoded (FIELD.md: 2-3 s); wired
drill pipe at 57,600 bit/s with 10 ms latency. The paper's lumped strings have no length: the
depth is a parameter of the link, 3,000 m by default. A frame whose bits are hit by an error
(each bit with probability ``bit_error_rate``, seeded) fails its parity and is flagged lost.

A frame is sampled at the first control instant at or after its start: a link faster than the
control rate delivers at most one frame per control period.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

MODES = ("none", "mud_pulse", "wired_pipe")


@dataclass(frozen=True)
class FrameField:
    """One quantity of a frame: its name, its bits and the range they span (SI units)."""

    name: str
    bits: int
    low: float
    high: float

    def quantum(self) -> float:
        """The field's resolution over its range with its bits [field unit]."""
        return (self.high - self.low) / (2 ** self.bits - 1)

    def encode(self, value: float) -> float:
        """The value as the surface decodes it: clipped to the range, rounded to the quantum."""
        if not math.isfinite(value):
            return math.nan
        q = round((min(max(value, self.low), self.high) - self.low) / self.quantum())
        return self.low + q * self.quantum()


@dataclass(frozen=True)
class Telemetry:
    """A downhole-to-surface link.

    Parameters
    ----------
    mode : str
        ``none``, ``mud_pulse`` or ``wired_pipe``.
    bit_rate : float
        [bit/s].
    fields : tuple of FrameField
        The quantities of a frame (the bit speed among them).
    overhead_bits : int
        The frame's other bits: sync, parity, quantities no controller uses.
    depth : float
        Measured depth of the downhole tool [m].
    signal_speed : float
        [m/s]: the pressure pulse in mud, or the wired pipe's signal (latency then = depth /
        speed).
    decode_delay : float
        Surface decoding [s].
    bit_error_rate : float
        Probability that a bit is received wrong; one wrong bit loses the frame.
    seed : int
    """

    mode: str = "mud_pulse"
    bit_rate: float = 3.0
    fields: tuple = (FrameField("bit_speed", 10, 0.0, 25.0),)
    overhead_bits: int = 90
    depth: float = 3000.0
    signal_speed: float = 1300.0
    decode_delay: float = 0.2
    bit_error_rate: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"telemetry.mode must be one of {MODES}, got {self.mode!r}")
        for name in ("bit_rate", "depth", "signal_speed"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"telemetry.{name} must be a finite number > 0, got {v!r}")
        if not (math.isfinite(self.decode_delay) and self.decode_delay >= 0):
            raise ValueError(f"telemetry.decode_delay must be >= 0, got {self.decode_delay!r}")
        if not (0 <= self.bit_error_rate < 1):
            raise ValueError(
                f"telemetry.bit_error_rate must be in [0, 1), got {self.bit_error_rate!r}")
        if not any(f.name == "bit_speed" for f in self.fields):
            raise ValueError("telemetry.fields must carry bit_speed")

    @classmethod
    def wired_pipe(cls, **changes) -> "Telemetry":
        """Wired drill pipe: 57,600 bit/s, 16-bit bit speed, 10 ms over 3,000 m."""
        base = dict(mode="wired_pipe", bit_rate=57600.0,
                    fields=(FrameField("bit_speed", 16, 0.0, 25.0),), overhead_bits=48,
                    signal_speed=3000.0 / 0.01, decode_delay=0.0)
        return cls(**{**base, **changes})

    @classmethod
    def of(cls, mode: str, bit_speed_bits: int | None = None, bit_speed_max: float | None = None,
           **changes) -> "Telemetry":
        """The link ``mode`` (``none``, ``mud_pulse``, ``wired_pipe``) at its defaults with
        ``changes``; ``bit_speed_bits`` and ``bit_speed_max`` [rad/s] change the bit speed's place
        in the frame."""
        base = cls.wired_pipe() if mode == "wired_pipe" else cls(mode=mode)
        if bit_speed_bits is not None or bit_speed_max is not None:
            old = next(f for f in base.fields if f.name == "bit_speed")
            new = FrameField("bit_speed",
                             int(bit_speed_bits if bit_speed_bits is not None else old.bits),
                             old.low,
                             float(bit_speed_max if bit_speed_max is not None else old.high))
            if new.bits < 1 or new.bits > 32 or not (math.isfinite(new.high)
                                                     and new.high > new.low):
                raise ValueError("telemetry: bit_speed_bits must be 1-32 and bit_speed_max > "
                                 f"{new.low:g}, got {new.bits} and {new.high!r}")
            changes["fields"] = tuple(new if f.name == "bit_speed" else f for f in base.fields)
        unknown = sorted(set(changes) - {f for f in cls.__dataclass_fields__ if f != "mode"})
        if unknown:
            raise ValueError(f"telemetry: unknown setting(s) {unknown}")
        return dataclasses.replace(base, **changes)

    @property
    def frame_bits(self) -> int:
        """Bits of one frame: the overhead and every field."""
        return self.overhead_bits + sum(f.bits for f in self.fields)

    @property
    def frame_time(self) -> float:
        """Time to send one frame [s]: the refresh period of every quantity in it."""
        return self.frame_bits / self.bit_rate

    @property
    def latency(self) -> float:
        """From a frame's sample to its arrival at the surface [s]."""
        return self.frame_time + self.depth / self.signal_speed + self.decode_delay


@dataclass(frozen=True)
class Frame:
    """One decoded frame.

    Attributes
    ----------
    index : int
        Frames sent before this one in the run (0, 1, 2, ...).
    sample_time, arrival_time : float
        Simulated time it was sampled downhole and decoded at the surface [s].
    values : dict of str -> float
        The decoded quantities (NaN when lost).
    lost : bool
        True when a bit error broke its parity.
    """

    index: int
    sample_time: float
    arrival_time: float
    values: dict
    lost: bool = False


LINK_CODES = {"mud_pulse": 1, "wired_pipe": 2}


@dataclass
class TelemetryLink:
    """The link of one run: frames sampled from the true downhole values, released when they
    arrive."""

    telemetry: Telemetry
    _next: int = 0  # the next frame slot (slot i starts at i * frame_time)
    _sent: int = 0
    _in_flight: list = field(default_factory=list)
    _arrived_total: int = 0

    def step(self, t: float, downhole: dict) -> list[Frame]:
        """At control instant ``t`` with the true ``downhole`` values: the frames that arrive by
        ``t``."""
        tel = self.telemetry
        if tel.mode == "none":
            return []
        if self._next * tel.frame_time <= t + 1e-12:
            lost = False
            if tel.bit_error_rate > 0:
                p_lost = 1.0 - (1.0 - tel.bit_error_rate) ** tel.frame_bits
                lost = bool(np.random.default_rng([tel.seed, self._sent]).random() < p_lost)
            values = {f.name: math.nan if lost else f.encode(float(downhole.get(f.name, math.nan)))
                      for f in tel.fields}
            self._in_flight.append(Frame(self._sent, t, t + tel.latency, values, lost))
            self._sent += 1
            # the next frame starts after this instant (one frame per control period at most)
            self._next = max(self._next + 1, math.floor(t / tel.frame_time + 1e-9) + 1)
        arrived = [f for f in self._in_flight if f.arrival_time <= t + 1e-12]
        self._in_flight = [f for f in self._in_flight if f.arrival_time > t + 1e-12]
        self._arrived_total += len(arrived)
        return arrived

    @property
    def sent(self) -> int:
        """Frames sampled so far (the next frame's index)."""
        return self._sent

    def expected(self, t: float) -> int:
        """Frames that have arrived by control instant ``t`` on a link stepped at every instant up
        to ``t`` (the surface decoder knows the frame schedule: the observer waits for these)."""
        self.step(t, {})
        return self._arrived_total

    def reset(self) -> None:
        """A new run: no frame sent."""
        self._next, self._sent, self._in_flight, self._arrived_total = 0, 0, [], 0
