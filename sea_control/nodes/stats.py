"""Cheap fixed-bin histograms for the 1 kHz loop's latency and timing traces.

Recording a sample is one list-free array increment (no allocation, no lock);
percentiles come from the cumulative bin counts, so a 2 Hz diagnostics report
costs a few tens of microseconds instead of sorting a minute of samples.
"""

from __future__ import annotations

from array import array

import numpy as np

__all__ = ["Histogram"]


class Histogram:
    """Non-negative durations in nanoseconds, binned at ``bin_ns`` up to ``limit_ns``.

    Values past the limit land in the last bin; the exact maximum and the sum
    are tracked separately.
    """

    def __init__(self, bin_ns: int = 2_000, limit_ns: int = 50_000_000) -> None:
        self.bin_ns = bin_ns
        self.nbins = limit_ns // bin_ns + 1
        self.reset()

    def reset(self) -> None:
        self.counts = array("q", bytes(8 * self.nbins))
        self.n = 0
        self.max_ns = 0
        self.sum_ns = 0

    def add(self, value_ns: int) -> None:
        """Record one duration (negative values count as 0)."""
        if value_ns < 0:
            value_ns = 0
        i = value_ns // self.bin_ns
        self.counts[i if i < self.nbins else self.nbins - 1] += 1
        self.n += 1
        self.sum_ns += value_ns
        if value_ns > self.max_ns:
            self.max_ns = value_ns

    def _top(self) -> int:
        """Bins up to the maximum's (those above it are empty)."""
        return min(self.max_ns // self.bin_ns, self.nbins - 1) + 1

    def _cumulative(self) -> np.ndarray:
        """Cumulative counts of the bins up to the maximum's."""
        return np.cumsum(np.frombuffer(self.counts, dtype=np.int64, count=self._top()))

    def _at(self, cumulative: np.ndarray, q: float) -> float:
        i = int(np.searchsorted(cumulative, q / 100.0 * self.n, side="left"))
        return float(min((i + 1) * self.bin_ns, self.max_ns))

    def percentile(self, q: float) -> float:
        """Upper edge of the bin holding the q-th percentile [ns] (NaN when empty)."""
        if self.n == 0:
            return float("nan")
        return self._at(self._cumulative(), q)

    def fraction_below(self, value_ns: int) -> float:
        """Fraction of samples below ``value_ns`` (to bin resolution; NaN when empty)."""
        if self.n == 0:
            return float("nan")
        i = min(value_ns // self.bin_ns, self._top())
        return float(np.frombuffer(self.counts, dtype=np.int64, count=i).sum()) / self.n

    def summary_us(self) -> dict[str, float]:
        """``{"p50": .., "p99": .., "max": .., "mean": ..}`` in microseconds.

        One cumulative sum over the bins up to the maximum serves both percentiles: over all 50,001
        bins, three summaries took 3.2 ms at 2 Hz in the controller's executor, long enough for a
        state to be replaced unseen (docs/performance.md, "Where the missing answers go").
        """
        if self.n == 0:
            nan = float("nan")
            return {"p50": nan, "p99": nan, "max": self.max_ns / 1e3, "mean": nan}
        cumulative = self._cumulative()
        return {
            "p50": self._at(cumulative, 50) / 1e3,
            "p99": self._at(cumulative, 99) / 1e3,
            "max": self.max_ns / 1e3,
            "mean": self.sum_ns / self.n / 1e3,
        }
