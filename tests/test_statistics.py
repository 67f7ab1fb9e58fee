"""The sweep's interval estimates and corrections (swarm_analysis.statistics), against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from swarm_analysis.statistics import a12, holm, median_interval, wilson_interval

Z = 1.959963984540054  # the 97.5 % normal quantile


def wilson_by_hand(count: int, trials: int) -> tuple[float, float]:
    rate, z2 = count / trials, Z * Z
    centre = (rate + z2 / (2 * trials)) / (1 + z2 / trials)
    half = Z / (1 + z2 / trials) * math.sqrt(rate * (1 - rate) / trials + z2 / (4 * trials * trials))
    return centre - half, centre + half


@pytest.mark.parametrize(("count", "trials"), [(29, 30), (3, 30), (500, 1000), (1, 7)])
def test_the_wilson_interval_is_the_score_interval(count, trials):
    assert wilson_interval(count, trials) == pytest.approx(wilson_by_hand(count, trials), abs=1e-12)


def test_a_zero_count_states_its_upper_bound():
    low, high = wilson_interval(0, 1000)
    assert low == 0.0 and high == pytest.approx(Z * Z / (1000 + Z * Z)) and 0.0038 < high < 0.0039  # <= 0.38 %
    assert wilson_interval(30, 30)[1] == pytest.approx(1.0) and wilson_interval(0, 0) == (0.0, 1.0)


def test_the_bootstrap_interval_of_the_median_is_seeded_and_sensible():
    values = np.random.default_rng(3).normal(500.0, 20.0, 200)
    low, high = median_interval(values, seed=1)
    assert low < np.median(values) < high and high - low < 10.0  # ~ 2 x 1.96 x 1.25 x 20 / sqrt(200) = 6.9
    assert median_interval(values, seed=1) == (low, high) and median_interval(values, seed=2) != (low, high)
    assert median_interval([7.0, 7.0, 7.0]) == (7.0, 7.0) and median_interval([4.0]) == (4.0, 4.0)
    assert all(math.isnan(v) for v in median_interval([]))


def test_a12_counts_wins_and_half_ties_as_the_u_statistic_does():
    assert a12([4.0, 5.0], [1.0, 2.0]) == 1.0 and a12([1.0, 2.0], [4.0, 5.0]) == 0.0
    assert a12([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) == 0.5
    assert a12([2.0, 1.0], [1.0]) == 0.75  # one win, one tie
    rng = np.random.default_rng(0)
    x, y = rng.integers(0, 5, 17).astype(float), rng.integers(0, 5, 11).astype(float)
    assert a12(x, y) == pytest.approx(mannwhitneyu(x, y).statistic / (x.size * y.size))


def test_holm_steps_down_and_keeps_the_order():
    adjusted = holm([0.01, 0.04, 0.03, 0.005, math.nan])
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 -> running maximum 0.06
    np.testing.assert_allclose(adjusted[:4], [0.03, 0.06, 0.06, 0.02])
    assert math.isnan(adjusted[4])
    assert holm([0.6, 0.5]).tolist() == [1.0, 1.0] and holm([]).size == 0
