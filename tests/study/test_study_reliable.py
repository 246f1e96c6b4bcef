"""The reliable statistics (flexhdp.comparison.reliable): known answers and coverage.

IQM, probability of improvement and performance profiles are checked on hand-made samples
whose answers are exact by construction; the intervals by their coverage of a known population
value over many seeds (a property, not the last bits of one bootstrap); and, where ``rliable``
is installed, against it.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.comparison.reliable import (
    iqm,
    performance_profile,
    probability_of_improvement,
    stratified_bootstrap,
)
from flexhdp.comparison.statistics import compare_samples


def test_iqm_of_hand_made_samples() -> None:
    # 8 runs: 2 cut from each end, the mean of 3, 4, 5, 6
    assert iqm(np.arange(1.0, 9.0)) == 4.5
    # the outliers are cut, whatever their size
    assert iqm([-1e9, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1e9]) == 3.5
    # 10 runs: int(2.5) = 2 cut from each end, the mean of the middle 6
    assert iqm(np.arange(10.0)) == 4.5
    # the runs of several tasks are pooled
    assert iqm([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]]) == 4.5


def test_iqm_is_scipys_trimmed_mean() -> None:
    from scipy.stats import trim_mean

    x = np.random.default_rng(5).standard_cauchy(37)
    assert iqm(x) == pytest.approx(trim_mean(x, 0.25), rel=1e-12)


def test_probability_of_improvement_of_hand_made_samples() -> None:
    assert probability_of_improvement([1.0, 2.0], [1.5]).estimate == 0.5
    assert probability_of_improvement([2.0, 3.0], [1.0, 0.0]).estimate == 1.0
    assert probability_of_improvement([1.0, 1.0], [1.0]).estimate == 0.5  # ties count half
    # tasks are averaged: 0.5 on the first, 1 on the second
    assert probability_of_improvement([[1.0, 1.0], [3.0, 4.0]], [[1.0], [0.0]]).estimate == 0.75
    # a sample that always wins has a degenerate interval at 1
    e = probability_of_improvement([5.0, 6.0, 7.0], [1.0, 2.0], n_resamples=200)
    assert (e.estimate, e.low, e.high) == (1.0, 1.0, 1.0)


def test_probability_of_improvement_is_mann_whitneys_u() -> None:
    from scipy.stats import mannwhitneyu

    rng = np.random.default_rng(3)
    x, y = rng.normal(size=20).round(1), rng.normal(0.5, size=13).round(1)
    u = mannwhitneyu(x, y).statistic / (x.size * y.size)
    assert probability_of_improvement(x, y, n_resamples=10).estimate == pytest.approx(u)


def test_performance_profile_of_a_hand_made_sample() -> None:
    p = performance_profile([1.0, 2.0, 3.0, 4.0], [0.0, 2.5, 4.0], n_resamples=100)
    np.testing.assert_array_equal(p.share, [1.0, 0.5, 0.0])  # strictly above tau
    assert np.all(p.low <= p.share) and np.all(p.share <= p.high)
    assert p.low[0] == p.high[0] == 1.0 and p.low[2] == p.high[2] == 0.0


def test_iqm_interval_covers_the_population_value() -> None:
    # The IQM of N(mu, 1) is mu (symmetry). Over 150 samples of 32 runs each, the 95 %
    # interval should hold mu in about 95 % of them; the percentile bootstrap undercovers a
    # little on small samples, hence the band.
    mu, hits, n = 3.0, 0, 150
    for seed in range(n):
        x = np.random.default_rng(seed).normal(mu, 1.0, size=32)
        e = stratified_bootstrap(x, n_resamples=1000, seed=seed)
        hits += e.low <= mu <= e.high
    assert 0.86 <= hits / n <= 0.99


def test_probability_of_improvement_interval_covers_the_population_value() -> None:
    # X ~ N(d, 1), Y ~ N(0, 1): P(X > Y) = Phi(d / sqrt(2)).
    from scipy.stats import norm

    d, hits, n = 0.5, 0, 120
    truth = float(norm.cdf(d / np.sqrt(2.0)))
    for seed in range(n):
        rng = np.random.default_rng(seed)
        e = probability_of_improvement(
            rng.normal(d, 1.0, 24), rng.normal(0.0, 1.0, 16), n_resamples=1000, seed=seed
        )
        hits += e.low <= truth <= e.high
    assert 0.86 <= hits / n <= 0.99


def test_stratified_bootstrap_resamples_within_each_task() -> None:
    # Two tasks of constant runs: every resample holds the same runs of each task, so the
    # pooled IQM cannot move. A pooled (unstratified) bootstrap would move it.
    e = stratified_bootstrap([[0.0] * 4, [10.0] * 4], n_resamples=300)
    assert e.estimate == e.low == e.high == 5.0


def test_intervals_are_reproducible_and_ordered() -> None:
    x = np.random.default_rng(0).normal(size=16)
    a = stratified_bootstrap(x, n_resamples=500, seed=7)
    b = stratified_bootstrap(x, n_resamples=500, seed=7)
    assert a == b and a.low <= a.estimate <= a.high


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: iqm([]), "'scores' parameter of iqm"),
        (lambda: iqm([1.0, np.nan]), "non-finite"),
        (lambda: stratified_bootstrap([1.0, 2.0], confidence=1.5), "'confidence'"),
        (lambda: stratified_bootstrap([1.0, 2.0], n_resamples=0), "'n_resamples'"),
        (lambda: probability_of_improvement([[1.0], [2.0]], [1.0]), "as many tasks"),
        (lambda: performance_profile([1.0], []), "'taus'"),
    ],
)
def test_bad_input_names_the_parameter(call, message) -> None:
    with pytest.raises(ValueError, match=message):
        call()


def test_compare_samples_carries_the_reliable_statistics() -> None:
    x = np.arange(1.0, 9.0)
    y = x - 100.0
    s = compare_samples(x, y, n_resamples=200)
    assert s.iqm_a.estimate == 4.5 and s.iqm_b.estimate == -95.5
    assert s.prob_improvement.estimate == s.prob_a_greater == 1.0
    assert s.iqm_a.low <= 4.5 <= s.iqm_a.high


def test_against_rliable_where_installed() -> None:
    rly = pytest.importorskip("rliable.metrics")
    rng = np.random.default_rng(11)
    x, y = rng.normal(size=(16, 1)), rng.normal(0.3, size=(16, 1))
    assert iqm(x[:, 0]) == pytest.approx(float(rly.aggregate_iqm(x)), rel=1e-12)
    assert probability_of_improvement(x[:, 0], y[:, 0]).estimate == pytest.approx(
        float(rly.probability_of_improvement(x, y)), rel=1e-12
    )
