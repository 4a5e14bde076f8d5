"""The one progress bar of the long commands (bifurcation, atlas, ...): done, rate, time left.

Drawn on a terminal only: in a CI log (stderr not a TTY) it stays quiet.
"""
from __future__ import annotations

import math
import sys
import time


class Progress:
    """A one-line progress bar: ``label [####....] done/total unit, rate/s, m:ss left``.

    Parameters
    ----------
    label : str
    total : float
        What "done" counts up to (1.0: fractions).
    unit : str
        Name of what is counted ("" for fractions: shown in %).
    done : float
        Already done (a resumed job).
    enabled : bool, optional
        Default: ``stream.isatty()``.
    """

    def __init__(self, label: str, total: float = 1.0, unit: str = "", done: float = 0.0,
                 stream=None, width: int = 30, enabled: bool | None = None) -> None:
        self.label, self.total, self.unit, self.width = label, float(total), unit, width
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = (hasattr(self.stream, "isatty")
                        and self.stream.isatty()) if enabled is None else enabled
        self.done, self._start_done, self._t0, self._last = float(
            done), float(done), time.monotonic(), -math.inf

    def __call__(self, fraction: float) -> None:
        """Set the fraction done (0..1)."""
        self.set(fraction * self.total)

    def advance(self, n: float = 1.0) -> None:
        """Count ``n`` more units done."""
        self.set(self.done + n)

    def set(self, done: float) -> None:
        """Set the units done to ``done`` and redraw the line when due."""
        self.done = min(float(done), self.total)
        if not self.enabled:
            return
        now = time.monotonic()
        finished = self.done >= self.total
        if now - self._last < 0.2 and not finished:
            return
        self._last = now
        frac = self.done / self.total if self.total else 1.0
        filled = int(self.width * frac)
        rate = (self.done - self._start_done) / max(now - self._t0, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = f"{int(left // 60)}:{int(left % 60):02d} left" if math.isfinite(left) else "? left"
        count = (f"{self.done:.0f}/{self.total:.0f} {self.unit}, {rate:.1f} {self.unit}/s"
                 if self.unit else f"{100 * frac:3.0f}%")
        self.stream.write(
            f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {count}, {eta} ")
        if finished:
            self.stream.write("\n")
        self.stream.flush()
