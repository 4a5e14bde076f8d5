"""Where a lockstep step's wall time goes, by the plant's own clock.

A lockstep step is the plant's work and the controller's one after the other. The plant sees
two parts of it: the **answer time**, from its write of a state to its first look at the command
that answers it (the state's delivery, the controller's wake and work, the command's delivery,
the plant's own wake), and its **own work**, from that look to its write of the next state
(the command judged, the period integrated, the state packed and written). The two add up to
the step; neither needs a profiler, so neither is inflated by one (docs/benchmarks.md).

Durations go into a histogram of logarithmic bins (:class:`LogHistogram`): its memory is fixed
however long the run, its quantiles are within half a bin (1 %) of the exact ones.

Nothing here reads a clock: the caller passes ``now`` (monotonic wall seconds).
"""
from __future__ import annotations

import bisect
import itertools
import math
import re


class LogHistogram:
    """Counts of positive durations in logarithmic bins, for quantiles in fixed memory.

    Parameters
    ----------
    low, high : float
        Range of the bins [s]; a duration outside it counts in the first or last bin.
    ratio : float
        Width of a bin, as the ratio of its upper to its lower edge.
    """

    def __init__(self, low: float = 1e-7, high: float = 100.0, ratio: float = 1.02) -> None:
        self.low, self._log_ratio = float(low), math.log(ratio)
        # a list: two counts a step, each a plain int increment (a numpy element costs more)
        self.counts = [0] * (int(math.ceil(math.log(high / low) / self._log_ratio)) + 1)
        self.count = 0
        self.total = 0.0
        self.min, self.max = math.inf, 0.0

    def add(self, duration: float) -> None:
        """Count one duration [s] (a non-positive one counts in the first bin)."""
        i = int(math.log(duration / self.low) / self._log_ratio) if duration > self.low else 0
        self.counts[min(i, len(self.counts) - 1)] += 1
        self.count += 1
        self.total += duration
        self.min, self.max = min(self.min, duration), max(self.max, duration)

    def quantile(self, q: float) -> float:
        """The ``q`` quantile [s]: the geometric middle of its bin, within the smallest and the
        largest duration counted; NaN with no counts."""
        if not self.count:
            return math.nan
        i = bisect.bisect_left(list(itertools.accumulate(self.counts)), q * self.count)
        if i >= len(self.counts) - 1:  # the last bin holds everything past the range
            return self.max
        return min(max(self.low * math.exp((i + 0.5) * self._log_ratio), self.min), self.max)


class StepTiming:
    """The answer time and the own work of each answered lockstep step (module docstring)."""

    def __init__(self) -> None:
        self.answer = LogHistogram()
        self.own = LogHistogram()
        self._written: float | None = None
        self._answered: float | None = None

    def state_written(self, now: float) -> None:
        """A state was written at ``now`` [s]; the step since the last answer ends here."""
        if self._answered is not None:
            self.own.add(now - self._answered)
        self._written, self._answered = now, None

    def answer_seen(self, now: float) -> None:
        """The plant first looked at the answer to the state out at ``now`` [s]."""
        if self._written is not None:
            self.answer.add(now - self._written)
            self._written, self._answered = None, now

    def summary(self) -> dict[str, float]:
        """Answered steps, and the median, 99th percentile and mean of each part [us]."""
        out: dict[str, float] = {"answered_steps": self.answer.count}
        for name, h in (("answer", self.answer), ("own", self.own)):
            out.update({f"{name}_p50_us": round(h.quantile(0.5) * 1e6, 1),
                        f"{name}_p99_us": round(h.quantile(0.99) * 1e6, 1),
                        f"{name}_mean_us": round(h.total / h.count * 1e6, 1) if h.count
                        else math.nan})
        return out

    def describe(self) -> str:
        """One line: the answer time and the plant's own work per step (median, p99, mean)."""
        s = self.summary()
        if not s["answered_steps"]:
            return "no step answered"
        return (f"per answered step: the answer {s['answer_p50_us']:.0f} us after the state "
                f"(p99 {s['answer_p99_us']:.0f}, mean {s['answer_mean_us']:.0f}), the plant's own "
                f"work {s['own_p50_us']:.0f} us (p99 {s['own_p99_us']:.0f}, mean "
                f"{s['own_mean_us']:.0f})")


#: :meth:`StepTiming.describe` as it reads in a log
_DESCRIBED = re.compile(r"the answer ([\d.]+) us after the state \(p99 ([\d.]+), mean ([\d.]+)\), "
                        r"the plant's own work ([\d.]+) us \(p99 ([\d.]+), mean ([\d.]+)\)")


def parse_described(text: str) -> dict[str, float]:
    """The figures of the first :meth:`StepTiming.describe` line in ``text`` (a plant's log) [us]:
    ``answer_p50``, ``answer_p99``, ``answer_mean``, ``own_p50``, ``own_p99``, ``own_mean``;
    empty if there is none."""
    found = _DESCRIBED.search(text)
    if not found:
        return {}
    keys = ("answer_p50", "answer_p99", "answer_mean", "own_p50", "own_p99", "own_mean")
    return dict(zip(keys, map(float, found.groups())))
