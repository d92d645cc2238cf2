"""Few-seed statistics: IQM, stratified bootstrap, probability of improvement, collapse."""

from __future__ import annotations

import numpy as np
import pytest

from secli.results import stats


def test_iqm_is_the_mean_of_the_middle_half() -> None:
    assert stats.iqm([1, 2, 3, 4, 100, -100, 5, 6]) == pytest.approx(3.5)  # 2..5 kept
    assert stats.iqm([1.0, 2.0, 3.0, 4.0]) == pytest.approx(2.5)
    # n = 3: the middle value weighs 1, each end value 1/4 (0.75 to 2.25 of the ranked line)
    assert stats.iqm([0.0, 1.0, 10.0]) == pytest.approx((0.25 * 0 + 1 + 0.25 * 10) / 1.5)
    assert stats.iqm([7.0]) == 7.0
    rows = np.array([[1.0, 2.0, 3.0, 4.0], [0.0, 0.0, 4.0, 4.0]])
    np.testing.assert_allclose(stats.iqm(rows), [2.5, 2.0])  # row-wise, as the bootstrap uses


def test_bootstrap_interval_covers_and_is_reproducible() -> None:
    x = [1.0, 2.0, 3.0, 4.0, 5.0]
    ci = stats.bootstrap_ci([x], stats.median)
    assert ci.point == 3.0 and 1.0 <= ci.lo < 3.0 < ci.hi <= 5.0
    assert ci == stats.bootstrap_ci([x], stats.median)
    assert stats.bootstrap_ci([[2.0, 2.0]], stats.iqm) == stats.Interval(2.0, 2.0, 2.0)


def test_bootstrap_is_stratified() -> None:
    """Each stratum keeps its size: the difference of means of two constant strata is exact."""
    ci = stats.bootstrap_ci([[1.0] * 3, [5.0] * 7], lambda a, b: b.mean(-1) - a.mean(-1))
    assert (ci.point, ci.lo, ci.hi) == (4.0, 4.0, 4.0)
    sizes = []

    def record_sizes(a, b):
        sizes.append((a.shape[-1], b.shape[-1]))
        return a.mean(-1) * 0

    stats.bootstrap_ci([[1.0, 2.0], [1.0, 2.0, 3.0]], record_sizes)
    assert set(sizes) == {(2, 3)}


def test_probability_of_improvement() -> None:
    assert stats.probability_of_improvement([2, 3], [0, 1]) == 1.0
    assert stats.probability_of_improvement([0, 1], [2, 3]) == 0.0
    assert stats.probability_of_improvement([1, 1], [1, 1]) == 0.5  # ties count half
    assert stats.probability_of_improvement([1, 3], [2]) == 0.5
    rows = stats.probability_of_improvement(np.array([[2, 3], [0, 1]]), np.array([[0, 1], [2, 3]]))
    np.testing.assert_allclose(rows, [1.0, 0.0])
    ci = stats.improvement([([2, 3, 4], [0, 1, 5])])
    assert ci.point == pytest.approx(2 / 3) and 0.0 <= ci.lo <= ci.point <= ci.hi <= 1.0
    # over tasks: the mean of the per-task probabilities
    both = stats.improvement([([2, 3], [0, 1]), ([0, 1], [2, 3])])
    assert both.point == 0.5


def test_bootstrap_interval_coverage_is_near_nominal() -> None:
    rng = np.random.default_rng(1)
    hits = 0
    for i in range(200):
        x = rng.normal(0.0, 1.0, size=30)
        ci = stats.bootstrap_ci([x], lambda a: np.mean(a, axis=-1), samples=400, seed=i)
        hits += ci.lo <= 0.0 <= ci.hi
    assert 0.88 <= hits / 200 <= 0.99


def test_collapsed_reads_at_the_no_information_value() -> None:
    assert stats.collapsed(-0.356, -0.353)
    assert stats.collapsed(-0.30, -0.353)
    assert not stats.collapsed(0.5, -0.353)
    assert not stats.collapsed(4.68, -0.353)
