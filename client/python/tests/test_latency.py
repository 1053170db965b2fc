"""``sgp.latency``: nearest-rank percentiles (the definition the Rust side's
reports use for its sorted samples) and the summaries built from them."""

from __future__ import annotations

import pytest

from sgp.latency import format_summary_us, percentile, summary_us


def test_nearest_rank_percentiles_of_a_known_list() -> None:
    values = list(range(1, 101))  # 1..100: the p-th percentile is p itself
    assert [percentile(values, p) for p in (1, 50, 90, 99, 100)] == [1, 50, 90, 99, 100]
    # Between ranks: the next one up (rank ceil(p n / 100)), never an interpolation.
    assert percentile(values, 50.5) == 51
    assert percentile(values, 99.9) == 100
    assert percentile(values, 0.001) == 1
    # Ten values: p50 is the 5th, p99.9 the 10th.
    ten = [10 * k for k in range(1, 11)]
    assert (percentile(ten, 50), percentile(ten, 51), percentile(ten, 99.9)) == (50, 60, 100)
    assert percentile([7.5], 99.9) == 7.5


def test_bad_percentiles_and_no_values_are_refused() -> None:
    for p in (0.0, -1.0, 100.5, float("nan")):
        with pytest.raises(ValueError, match="not in"):
            percentile([1, 2, 3], p)
    with pytest.raises(ValueError, match="no values"):
        percentile([], 50)


def test_the_summary_is_in_microseconds_from_unsorted_nanoseconds() -> None:
    ns = [5_000, 1_000, 3_000, 2_000, 4_000, 9_000, 8_000, 7_000, 6_000, 10_000]
    assert summary_us(ns) == {"p50": 5.0, "p90": 9.0, "p99": 10.0, "p99.9": 10.0, "max": 10.0}
    assert format_summary_us(ns) == "p50 5.0  p90 9.0  p99 10.0  p99.9 10.0  max 10.0"
