"""Latency percentiles for the example controller and the benchmark."""

from __future__ import annotations

import math
from typing import Sequence

#: The percentiles every sgp latency summary reports.
PERCENTILES = (50.0, 90.0, 99.0, 99.9)


def percentile(sorted_values: Sequence[float], p: float) -> float:
    """The nearest-rank ``p``-th percentile (0 < p <= 100) of sorted values."""
    if not sorted_values:
        raise ValueError("no values")
    if not 0.0 < p <= 100.0:
        raise ValueError(f"percentile {p} not in (0, 100]")
    rank = max(1, math.ceil(p / 100.0 * len(sorted_values)))
    return sorted_values[rank - 1]


def summary_us(values_ns: Sequence[int]) -> dict[str, float]:
    """p50, p90, p99, p99.9 and max of nanosecond values, in microseconds."""
    v = sorted(values_ns)
    out = {f"p{p:g}": percentile(v, p) / 1e3 for p in PERCENTILES}
    out["max"] = v[-1] / 1e3
    return out


def format_summary_us(values_ns: Sequence[int]) -> str:
    """``p50 4.8  p90 5.3  p99 9.1  p99.9 30.2  max 512.0`` (us)."""
    return "  ".join(f"{k} {v:.1f}" for k, v in summary_us(values_ns).items())
