"""The two-sample statistics of a comparison: one per-trial number, two samples of it.

Pure functions over arrays. :func:`metric_values` reduces a (trials, episodes) array of
returns to one number per trial (:data:`METRICS`); :func:`compare_samples` tests two such
samples (two-sided Mann-Whitney U) and gives bootstrap intervals of their medians and of the
difference, and beside them the field's reliable statistics (IQMs and the probability of
improvement with stratified-bootstrap intervals, :mod:`flexhdp.comparison.reliable`);
:func:`holm` corrects the p-values of all tests of a comparison together;
:func:`min_attainable_p` and :func:`min_trials` say how many trials a test needs to be able to
reject at all; :func:`identical_trials` counts the trials whose returns are equal to the last
bit. Why this test, this correction and these intervals: :mod:`flexhdp.comparison`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexhdp.comparison.reliable import probability_of_improvement, stratified_bootstrap

# scipy.stats is imported where it is used: it takes a second, and the command line's parser
# reads this module's defaults.

__all__ = [
    "CORRECTION",
    "DEFAULT_ALPHA",
    "DEFAULT_CONFIDENCE",
    "DEFAULT_RESAMPLES",
    "LAST_EPISODES",
    "MEASURED_COLUMNS",
    "METRICS",
    "TEST",
    "Interval",
    "SampleComparison",
    "compare_samples",
    "holm",
    "identical_trials",
    "metric_values",
    "min_attainable_p",
    "min_trials",
]

#: Episodes averaged for the ``last10`` metric (the report's "last 10 episodes").
LAST_EPISODES = 10
#: The per-trial numbers compared, with their descriptions.
METRICS = {
    "final": "final-episode return",
    "last10": f"mean return of the last {LAST_EPISODES} episodes",
    # compared only where both directories measured it after every trial's final episode
    "greedy": "greedy return after the final episode",
    # the held-out evaluation's (docs/generalisation.md), likewise only where both measured it
    "held_out": "held-out mean return after the final episode",
    "held_out_worst": "worst held-out start's return after the final episode",
}
#: The ``curves.csv`` column of each metric measured after the final episode only where a
#: study measured it (the others are computed from the training returns).
MEASURED_COLUMNS = {
    "greedy": "greedy_return",
    "held_out": "held_out_mean",
    "held_out_worst": "held_out_worst",
}
#: Family-wise level of the verdict.
DEFAULT_ALPHA = 0.01
#: Level of the bootstrap intervals.
DEFAULT_CONFIDENCE = 0.95
#: Bootstrap resamples per interval.
DEFAULT_RESAMPLES = 9999
#: The multiple-comparison correction applied over all tests of a comparison.
CORRECTION = "holm"
#: The test of each agent and metric (:func:`compare_samples`).
TEST = "two-sided Mann-Whitney U"


@dataclass(frozen=True)
class Interval:
    """A point estimate with a confidence interval.

    Attributes
    ----------
    estimate, low, high : float
    """

    estimate: float
    low: float
    high: float


@dataclass(frozen=True)
class SampleComparison:
    """Two samples of one per-trial number compared by :func:`compare_samples`.

    Attributes
    ----------
    n_a, n_b : int
        Sample sizes.
    median_a, median_b : Interval
        The medians with their bootstrap intervals.
    difference : Interval
        ``median(a) - median(b)`` with its bootstrap interval.
    statistic : float
        Mann-Whitney U of sample ``a``.
    p_value : float
        Two-sided p-value of the Mann-Whitney test, uncorrected.
    prob_a_greater : float
        ``U / (n_a n_b)``: the probability that a value of ``a`` exceeds one of ``b``, ties
        counted half (0.5 when the samples do not differ in location).
    confidence : float
        Level of the intervals.
    iqm_a, iqm_b : Interval
        The interquartile means with their stratified-bootstrap intervals
        (:mod:`flexhdp.comparison.reliable`, the field's reliable statistics).
    prob_improvement : Interval
        ``prob_a_greater`` with its stratified-bootstrap interval (both samples resampled).
    """

    n_a: int
    n_b: int
    median_a: Interval
    median_b: Interval
    difference: Interval
    statistic: float
    p_value: float
    prob_a_greater: float
    confidence: float
    iqm_a: Interval
    iqm_b: Interval
    prob_improvement: Interval


def metric_values(returns: np.ndarray, metric: str) -> np.ndarray:
    """One number per trial from a (n_trials, n_episodes) array of returns.

    Parameters
    ----------
    returns : ndarray, shape (n_trials, n_episodes)
    metric : {"final", "last10", "greedy", "held_out", "held_out_worst"}
        The final episode's return, or the mean of the last :data:`LAST_EPISODES` (all of
        them when there are fewer); the others are "final" of their column
        (:data:`MEASURED_COLUMNS`).

    Returns
    -------
    ndarray, shape (n_trials,)
    """
    r = np.asarray(returns, dtype=np.float64)
    if r.ndim != 2 or r.shape[1] == 0:
        raise ValueError(
            "The 'returns' parameter of metric_values must be a (n_trials, n_episodes) array "
            f"with at least one episode. Got shape {r.shape} instead."
        )
    if metric == "final" or metric in MEASURED_COLUMNS:
        return r[:, -1].copy()
    if metric == "last10":
        return r[:, -min(LAST_EPISODES, r.shape[1]) :].mean(axis=1)
    raise ValueError(
        f"The 'metric' parameter of metric_values must be one of {list(METRICS)}. "
        f"Got {metric!r} instead."
    )


def _median(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.median(x, axis=axis)


def _median_difference(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.median(x, axis=axis) - np.median(y, axis=axis)


def _bootstrap(
    samples: tuple[np.ndarray, ...], statistic: Any, confidence: float, n_resamples: int, seed: int
) -> Interval:
    # Deferred: scipy.stats takes seconds to import and the CLI imports this package at start.
    from scipy import stats

    estimate = float(statistic(*samples, axis=-1))
    res = stats.bootstrap(
        samples,
        statistic,
        n_resamples=n_resamples,
        batch=max(1, min(n_resamples, 2_000_000 // max(len(s) for s in samples))),
        vectorized=True,
        confidence_level=confidence,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    ci = res.confidence_interval
    return Interval(estimate, float(ci.low), float(ci.high))


def compare_samples(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    *,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = 0,
) -> SampleComparison:
    """Mann-Whitney U test, bootstrap intervals of the medians, IQMs and P(a > b) of two samples.

    Parameters
    ----------
    a, b : array_like, shape (n_a,), (n_b,)
        Finite values, at least 2 each.
    confidence : float
        Level of the percentile bootstrap intervals, in (0, 1).
    n_resamples : int
        Bootstrap resamples per interval.
    seed : int
        Seed of the bootstrap's generator; every interval starts from ``seed``, so the result
        does not depend on the order of the calls.

    Returns
    -------
    SampleComparison

    Notes
    -----
    See :mod:`flexhdp.comparison` for why this test and these intervals.
    """
    # Deferred: scipy.stats takes seconds to import and the CLI imports this package at start.
    from scipy import stats

    x = np.asarray(a, dtype=np.float64).ravel()
    y = np.asarray(b, dtype=np.float64).ravel()
    for name, v in (("a", x), ("b", y)):
        if v.size < 2 or not np.all(np.isfinite(v)):
            raise ValueError(
                f"The '{name}' parameter of compare_samples must hold at least 2 finite values. "
                f"Got {v.size} value(s), {int(np.sum(~np.isfinite(v)))} not finite."
            )
    if not 0.0 < confidence < 1.0:
        raise ValueError(
            "The 'confidence' parameter of compare_samples must be in (0, 1). "
            f"Got {confidence!r} instead."
        )
    test = stats.mannwhitneyu(x, y, alternative="two-sided", method="auto")
    u = float(test.statistic)
    return SampleComparison(
        n_a=int(x.size),
        n_b=int(y.size),
        median_a=_bootstrap((x,), _median, confidence, n_resamples, seed),
        median_b=_bootstrap((y,), _median, confidence, n_resamples, seed),
        difference=_bootstrap((x, y), _median_difference, confidence, n_resamples, seed),
        statistic=u,
        p_value=float(test.pvalue),
        prob_a_greater=u / (x.size * y.size),
        confidence=float(confidence),
        iqm_a=_reliable(
            stratified_bootstrap(x, confidence=confidence, n_resamples=n_resamples, seed=seed)
        ),
        iqm_b=_reliable(
            stratified_bootstrap(y, confidence=confidence, n_resamples=n_resamples, seed=seed)
        ),
        prob_improvement=_reliable(
            probability_of_improvement(
                x, y, confidence=confidence, n_resamples=n_resamples, seed=seed
            )
        ),
    )


def _reliable(e: Any) -> Interval:
    return Interval(e.estimate, e.low, e.high)


def holm(p_values: Sequence[float] | np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Holm's step-down correction of a family of p-values.

    Parameters
    ----------
    p_values : array_like, shape (k,)
    alpha : float
        Family-wise error rate, in (0, 1).

    Returns
    -------
    adjusted : ndarray, shape (k,)
        Holm-adjusted p-values, ``max_{j <= i} min(1, (k - j) p_(j))`` in sorted order, mapped
        back to the input order.
    reject : ndarray of bool, shape (k,)
        ``adjusted <= alpha``: the hypotheses rejected at family-wise level ``alpha``.
    """
    p = np.asarray(p_values, dtype=np.float64).ravel()
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"The 'alpha' parameter of holm must be in (0, 1). Got {alpha!r} instead.")
    k = p.size
    order = np.argsort(p, kind="stable")
    scaled = np.minimum(1.0, (k - np.arange(k)) * p[order])
    adjusted = np.empty(k)
    adjusted[order] = np.maximum.accumulate(scaled) if k else scaled
    return adjusted, adjusted <= alpha


def min_attainable_p(n_a: int, n_b: int) -> float:
    """Smallest p-value the two-sided Mann-Whitney test can give with these sample sizes.

    It is the p-value of two samples without ties that do not overlap, computed the way
    :func:`compare_samples` computes it (``2 / C(n_a + n_b, n_a)`` where the test is exact).
    """
    # Deferred: scipy.stats takes seconds to import and the CLI imports this package at start.
    from scipy import stats

    x = np.arange(n_a, dtype=np.float64)
    y = np.arange(n_b, dtype=np.float64) + n_a
    return float(stats.mannwhitneyu(x, y, alternative="two-sided", method="auto").pvalue)


def min_trials(alpha: float, n_tests: int) -> int:
    """Fewest trials per directory with which a test can reject at Holm's strictest level.

    Holm's first step compares the smallest p-value with ``alpha / n_tests``; with fewer
    trials than this no difference, however large, could be found.
    """
    n = 2
    while min_attainable_p(n, n) > alpha / n_tests:
        n += 1
    return n


def identical_trials(
    trials_a: np.ndarray, returns_a: np.ndarray, trials_b: np.ndarray, returns_b: np.ndarray
) -> tuple[int, int]:
    """How many trials present on both sides have bit-identical returns.

    Parameters
    ----------
    trials_a, trials_b : ndarray of int, shape (n,), (m,)
        Trial indices of the rows of ``returns_a`` and ``returns_b``.
    returns_a, returns_b : ndarray, shape (n, e_a), (m, e_b)

    Returns
    -------
    n_common : int
        Trials present on both sides.
    n_identical : int
        Of these, the trials with the same episodes and every return of the same IEEE-754 bit
        pattern (so ``0.0`` and ``-0.0`` differ, and NaN equals a NaN of the same bits).
    """
    ra = np.ascontiguousarray(returns_a, dtype=np.float64)
    rb = np.ascontiguousarray(returns_b, dtype=np.float64)
    rows_b = {int(t): i for i, t in enumerate(trials_b)}
    common = [(i, rows_b[int(t)]) for i, t in enumerate(trials_a) if int(t) in rows_b]
    if ra.shape[1] != rb.shape[1]:
        return len(common), 0
    bits_a, bits_b = ra.view(np.uint64), rb.view(np.uint64)
    same = sum(bool(np.array_equal(bits_a[i], bits_b[j])) for i, j in common)
    return len(common), same
