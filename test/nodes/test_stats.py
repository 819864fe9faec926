"""``Histogram``: percentiles to bin resolution, from the bins up to the maximum."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from sea_control.nodes.stats import Histogram


def full_scan_percentile(h: Histogram, q: float) -> float:
    """The percentile over every bin, as it was computed before the scan stopped at the maximum."""
    cum = np.cumsum(np.frombuffer(h.counts, dtype=np.int64))
    i = int(np.searchsorted(cum, q / 100.0 * h.n, side="left"))
    return float(min((i + 1) * h.bin_ns, h.max_ns))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_percentiles_match_the_samples_to_one_bin_and_the_full_scan_exactly(seed) -> None:
    rng = random.Random(seed)
    h = Histogram(bin_ns=1_000, limit_ns=50_000_000)
    values = [max(0, int(rng.lognormvariate(11.0, 0.6))) for _ in range(20_000)]  # ~60 us, long tail
    for v in values:
        h.add(v)
    summary = h.summary_us()
    for q in (50, 99):
        assert summary[f"p{q}"] * 1e3 == full_scan_percentile(h, q) == h.percentile(q)
        assert abs(summary[f"p{q}"] * 1e3 - float(np.percentile(values, q))) <= h.bin_ns
    assert summary["max"] == max(values) / 1e3
    assert summary["mean"] == pytest.approx(sum(values) / len(values) / 1e3)
    assert h.fraction_below(100_000) == pytest.approx(
        sum(v < 100_000 for v in values) / len(values), abs=1e-3
    )


def test_values_past_the_limit_land_in_the_last_bin_and_the_maximum_stays_exact() -> None:
    h = Histogram(bin_ns=1_000, limit_ns=10_000)
    for v in (1_500, 50_000, -5):  # a negative duration counts as 0
        h.add(v)
    assert h.max_ns == 50_000 and h.n == 3
    assert h.percentile(99) == full_scan_percentile(h, 99) == 11_000  # the last bin's upper edge
    assert h.percentile(50) == 2_000
    assert h.fraction_below(2_000) == pytest.approx(2 / 3) and h.fraction_below(10**9) == 1.0


def test_an_empty_histogram_reports_nan() -> None:
    h = Histogram()
    summary = h.summary_us()
    assert math.isnan(summary["p50"]) and math.isnan(summary["p99"]) and math.isnan(summary["mean"])
    assert summary["max"] == 0.0 and math.isnan(h.fraction_below(1_000))
