"""How often an exactly right model passes the calibration's bar at a given number of people."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.calibration import ceiling


def test_an_exact_model_passes_almost_always_with_many_people_and_less_often_with_few() -> None:
    values = np.random.default_rng(1).normal(0.4, 0.1, size=400)
    many = ceiling.pass_probability("teleop_return/teleop_state", values, 400, 2000, np.random.default_rng(0),
                                    "normal")
    assert many > 0.97

    def people(n: int) -> np.ndarray:  # n values with mean 0.4 and sd 0.1 exactly: only n differs
        v = values[:n]
        return 0.4 + 0.1 * (v - v.mean()) / v.std(ddof=1)

    by_n = [ceiling.pass_probability("teleop_return/teleop_state", people(n), 8, 4000, np.random.default_rng(0),
                                     "normal") for n in (2, 5, 50)]
    assert by_n[0] < by_n[1] < by_n[2], by_n
    assert by_n[0] < 0.75  # two people's sd is too rough a ruler for a factor of 2


def test_people_who_agree_exactly_are_always_matched_by_a_model_that_draws_their_values() -> None:
    capped = np.full(4, 50.0)  # every person taught to the cap
    assert ceiling.pass_probability("episodes/tips", capped, 8, 500, np.random.default_rng(0)) == 1.0


def test_the_probability_is_seeded_and_the_source_is_checked() -> None:
    ratings = np.array([2.0, 7.0, 5.0])
    first, again = (ceiling.pass_probability("tlx/tips/effort", ratings, 6, 1000, np.random.default_rng(5))
                    for _ in range(2))
    assert first == again
    with pytest.raises(ValueError, match="resampled, normal"):
        ceiling.pass_probability("tlx/tips/effort", ratings, 6, 10, np.random.default_rng(0), "bootstrap")
    with pytest.raises(ValueError, match="at least one"):
        ceiling.pass_probability("tlx/tips/effort", ratings[:0], 6, 10, np.random.default_rng(0))


def test_the_count_of_targets_passed_has_the_right_distribution() -> None:
    probs = [0.9, 0.5, 0.2, 1.0]
    dist = ceiling.count_distribution(probs)
    assert dist.sum() == pytest.approx(1.0)
    assert float(np.dot(np.arange(len(dist)), dist)) == pytest.approx(sum(probs))
    assert dist[4] == pytest.approx(0.9 * 0.5 * 0.2)
    assert dist[0] == 0.0  # one target always passes
    assert ceiling.count_range([1.0] * 5) == (5, 5)
    low, high = ceiling.count_range([0.5] * 100)
    assert 40 <= low < 50 < high <= 60


def test_the_table_covers_the_targets_named_with_their_simulated_sets() -> None:
    values = pd.DataFrame({"task": ["cartpole"] * 5 + ["reacher"] * 2,
                           "target": ["tlx/tips/mental"] * 3 + ["episodes/tips"] * 2 + ["tlx/tips/mental"] * 2,
                           "participant": [1, 2, 3, 1, 2, 9, 10], "value": [3, 5, 4, 8, 12, 6, 6]})
    table = ceiling.ceiling_table(values, {("cartpole", "tlx/tips/mental"): 8, ("reacher", "tlx/tips/mental"): 6},
                                  draws=200)
    assert list(zip(table["task"], table["target"], table["n_people"], table["n_sim"], strict=True)) == [
        ("cartpole", "tlx/tips/mental", 3, 8), ("reacher", "tlx/tips/mental", 2, 6)]
    assert table["resampled"].between(0, 1).all() and table["normal"].between(0, 1).all()
    assert table.loc[1, "resampled"] == 1.0  # two people who gave the same rating
