"""The runner benchmark's interval for its overhead ratio."""

from __future__ import annotations

import pytest

from benchmarks.runner import ratio_interval


def test_the_ratio_interval_is_a_point_when_every_set_has_the_same_overhead() -> None:
    sets = [("cartpole", 1.05 * b, b) for b in (2.0, 3.0, 4.0)] + [("reacher", 1.05 * b, b) for b in (10.0, 12.0)]
    low, high = ratio_interval(sets, 0.0, 0.0, resamples=200)
    assert low == pytest.approx(1.05) and high == pytest.approx(1.05)


def test_the_ratio_interval_widens_with_the_sets_spread_and_counts_the_extras() -> None:
    even = [("cartpole", 3.15, 3.0), ("cartpole", 3.15, 3.0), ("reacher", 10.5, 10.0), ("reacher", 10.5, 10.0)]
    spread = [("cartpole", 3.6, 3.0), ("cartpole", 2.7, 3.0), ("reacher", 11.5, 10.0), ("reacher", 9.5, 10.0)]
    low, high = ratio_interval(spread, 0.0, 0.0, resamples=500)
    assert low < 1.0 < 1.05 < high
    # extras on the runner side only move the whole interval up
    low_extra, high_extra = ratio_interval(even, 2.6, 0.0, resamples=200)
    assert low_extra == pytest.approx(high_extra) == pytest.approx((27.3 + 2.6) / 26.0)
