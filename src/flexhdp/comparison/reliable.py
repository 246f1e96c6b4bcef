"""The field's reliable statistics: IQM, performance profiles, probability of improvement.

After Agarwal et al., "Deep reinforcement learning at the edge of the statistical precipice"
(NeurIPS 2021), the statistics of the ``rliable`` package, computed here with numpy:

* :func:`iqm`: the interquartile mean, the mean of the middle 50 % of the runs (scipy's
  ``trim_mean`` with 25 % cut from each end, as ``rliable.metrics.aggregate_iqm``): robust to a
  few outlying trials, which the mean is not, and using half the runs, which the median does
  not;
* :func:`stratified_bootstrap`: a percentile interval of any such statistic, resampling the
  runs of each task independently (the tasks are the strata; a study of one task is the plain
  bootstrap over its trials);
* :func:`probability_of_improvement`: P(X > Y) + P(X = Y) / 2 for a run X of one algorithm and
  a run Y of another, averaged over the tasks, with its stratified interval (both samples
  resampled);
* :func:`performance_profile`: the share of runs scoring above each threshold tau (the run-score
  distribution), with pointwise stratified intervals.

Why not ``rliable`` itself: its 1.2 release imports ``arch``, which breaks on pandas 3, so
using it would pin pandas below 3 for everyone who installs the extra; these statistics are a
few lines of numpy each (docs/baselines.md, "Reliable statistics"). ``tests/comparison``
checks them against known answers and, where ``rliable`` is installed, against it.

A score here is a return (higher is better); a study of one task passes one array, several
tasks a sequence of arrays (their runs may differ in number).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "DEFAULT_RELIABLE_RESAMPLES",
    "Estimate",
    "PerformanceProfile",
    "iqm",
    "performance_profile",
    "probability_of_improvement",
    "stratified_bootstrap",
]

#: Bootstrap resamples of the reliable statistics' intervals (rliable's ``reps`` default is
#: 2,000 for profiles and 50,000 for aggregates; 9,999 is the comparison's other intervals').
DEFAULT_RELIABLE_RESAMPLES = 9999

#: Cut from each end for the interquartile mean.
_CUT = 0.25

#: Resamples drawn at once, bounding the memory of one batch to about 2e7 values.
_BATCH_VALUES = 20_000_000

Tasks = Sequence[NDArray[np.float64]]
#: A statistic of one or more groups of tasks (one group: a sample; two: P(X > Y)).
Statistic = Callable[..., NDArray[np.float64]]


def _tasks(scores: ArrayLike | Sequence[ArrayLike], name: str, owner: str) -> Tasks:
    """``scores`` as a tuple of 1-D float arrays, one per task, each with >= 1 finite value."""
    if isinstance(scores, np.ndarray) or np.ndim(scores) == 1:  # type: ignore[arg-type]
        arrays = [np.asarray(scores, dtype=np.float64)]
    else:
        arrays = [np.asarray(s, dtype=np.float64) for s in scores]  # type: ignore[union-attr]
    if not arrays:
        raise ValueError(
            f"The {name!r} parameter of {owner} must hold at least one task. Got none instead."
        )
    for i, a in enumerate(arrays):
        if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
            raise ValueError(
                f"The {name!r} parameter of {owner} must be a 1-D array of finite scores, or one "
                f"such array per task. Got task {i} with shape {a.shape} and "
                f"{int(np.sum(~np.isfinite(a)))} non-finite value(s) instead."
            )
    return tuple(arrays)


def _trimmed(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """The interquartile mean along the last axis (scipy's ``trim_mean`` rule)."""
    n = values.shape[-1]
    cut = int(_CUT * n)
    ordered = np.sort(values, axis=-1)
    return np.asarray(ordered[..., cut : n - cut].mean(axis=-1))


def iqm(scores: ArrayLike | Sequence[ArrayLike]) -> float:
    """The interquartile mean of all runs of all tasks.

    The runs are pooled and sorted; ``int(0.25 n)`` are cut from each end and the rest
    averaged: ``scipy.stats.trim_mean(pooled, 0.25)``, which is what ``rliable`` computes.
    """
    pooled = np.concatenate(_tasks(scores, "scores", "iqm"))
    return float(_trimmed(pooled))


def _iqm_batch(tasks: Tasks) -> NDArray[np.float64]:
    return _trimmed(np.concatenate(tasks, axis=-1))


def _check_level(confidence: float, n_resamples: int, owner: str) -> None:
    if not 0.0 < confidence < 1.0:
        raise ValueError(
            f"The 'confidence' parameter of {owner} must be in (0, 1). Got {confidence!r} instead."
        )
    if int(n_resamples) < 1:
        raise ValueError(
            f"The 'n_resamples' parameter of {owner} must be a positive integer. "
            f"Got {n_resamples!r} instead."
        )


def _resampled(
    groups: Sequence[Tasks],
    statistic: Statistic,
    n_resamples: int,
    seed: int,
    values: int | None = None,
) -> NDArray[np.float64]:
    """``statistic`` of ``n_resamples`` stratified resamples: every task of every group resampled
    with replacement, independently; shape (n_resamples, ...) of the statistic's values.

    ``values``: how many values the statistic builds per resample (the runs by default), which
    bounds the resamples drawn at once."""
    rng = np.random.default_rng(seed)
    size = values if values is not None else sum(t.size for tasks in groups for t in tasks)
    batch = max(1, min(n_resamples, _BATCH_VALUES // max(1, size)))
    out: list[NDArray[np.float64]] = []
    done = 0
    while done < n_resamples:
        k = min(batch, n_resamples - done)
        drawn = [
            tuple(t[rng.integers(0, t.size, size=(k, t.size))] for t in tasks) for tasks in groups
        ]
        out.append(np.asarray(statistic(*drawn)))
        done += k
    return np.concatenate(out, axis=0)


def _percentile(
    values: NDArray[np.float64], confidence: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(values, [tail, 100.0 - tail], axis=0)
    return np.asarray(low), np.asarray(high)


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its stratified-bootstrap percentile interval."""

    estimate: float
    low: float
    high: float


def stratified_bootstrap(
    scores: ArrayLike | Sequence[ArrayLike],
    statistic: Callable[[Tasks], NDArray[np.float64]] | None = None,
    *,
    confidence: float = 0.95,
    n_resamples: int = DEFAULT_RELIABLE_RESAMPLES,
    seed: int = 0,
) -> Estimate:
    """A statistic of the scores with its stratified-bootstrap percentile interval.

    Parameters
    ----------
    scores : array_like or sequence of array_like
        One task's runs, or one array of runs per task.
    statistic : callable, optional
        ``statistic(tasks) -> ndarray (k,)`` from a tuple of (k, n_task) arrays of resampled
        runs (and, for the point estimate, of (n_task,) arrays: then a scalar); the IQM when
        None.
    confidence : float
        Level of the interval, in (0, 1).
    n_resamples : int
        Bootstrap resamples.
    seed : int
        Seed of the resampling's generator.
    """
    owner = "stratified_bootstrap"
    tasks = _tasks(scores, "scores", owner)
    _check_level(confidence, n_resamples, owner)
    stat = _iqm_batch if statistic is None else statistic
    values = _resampled([tasks], stat, int(n_resamples), seed)
    low, high = _percentile(values, confidence)
    return Estimate(float(stat(tasks)), float(low), float(high))


def _improvement(x: Tasks, y: Tasks) -> NDArray[np.float64]:
    """P(X > Y) + P(X = Y) / 2 per task, averaged over tasks; batched on leading axes."""
    per_task = []
    for a, b in zip(x, y, strict=True):
        greater = (a[..., :, None] > b[..., None, :]).mean(axis=(-2, -1))
        equal = (a[..., :, None] == b[..., None, :]).mean(axis=(-2, -1))
        per_task.append(greater + 0.5 * equal)
    return np.asarray(np.mean(per_task, axis=0))


def probability_of_improvement(
    x: ArrayLike | Sequence[ArrayLike],
    y: ArrayLike | Sequence[ArrayLike],
    *,
    confidence: float = 0.95,
    n_resamples: int = DEFAULT_RELIABLE_RESAMPLES,
    seed: int = 0,
) -> Estimate:
    """P(X > Y): that a run of ``x`` scores above a run of ``y`` (ties counted half).

    The Mann-Whitney U of ``x`` over ``n_x n_y`` on each task, averaged over the tasks, with
    its stratified-bootstrap interval (``x``'s and ``y``'s runs resampled independently within
    each task), as ``rliable.metrics.probability_of_improvement``. 0.5: neither is better.
    """
    owner = "probability_of_improvement"
    tx, ty = _tasks(x, "x", owner), _tasks(y, "y", owner)
    if len(tx) != len(ty):
        raise ValueError(
            f"The 'y' parameter of {owner} must have as many tasks as 'x' ({len(tx)}). "
            f"Got {len(ty)} instead."
        )
    _check_level(confidence, n_resamples, owner)
    pairs = sum(a.size * b.size for a, b in zip(tx, ty, strict=True))
    values = _resampled([tx, ty], _improvement, int(n_resamples), seed, values=pairs)
    low, high = _percentile(values, confidence)
    return Estimate(float(_improvement(tx, ty)), float(low), float(high))


@dataclass(frozen=True)
class PerformanceProfile:
    """The share of runs scoring above each threshold, with pointwise intervals.

    Attributes
    ----------
    taus : ndarray (m,)
        The thresholds.
    share, low, high : ndarray (m,)
        The share of runs with a score > tau (averaged over tasks), and its interval.
    """

    taus: NDArray[np.float64]
    share: NDArray[np.float64]
    low: NDArray[np.float64]
    high: NDArray[np.float64]


def performance_profile(
    scores: ArrayLike | Sequence[ArrayLike],
    taus: ArrayLike,
    *,
    confidence: float = 0.95,
    n_resamples: int = 2000,
    seed: int = 0,
) -> PerformanceProfile:
    """The run-score distribution: for each tau, the share of runs with a score > tau.

    Averaged over the tasks, with pointwise stratified-bootstrap percentile intervals
    (``rliable.plot_utils``'s performance profiles, which default to 2,000 resamples).
    """
    owner = "performance_profile"
    tasks = _tasks(scores, "scores", owner)
    t = np.asarray(taus, dtype=np.float64).ravel()
    if t.size == 0 or not np.all(np.isfinite(t)):
        raise ValueError(
            f"The 'taus' parameter of {owner} must be a non-empty array of finite thresholds. "
            f"Got {t.size} value(s) instead."
        )
    _check_level(confidence, n_resamples, owner)

    def share(ts: Tasks) -> NDArray[np.float64]:
        return np.asarray(np.mean([(a[..., None] > t).mean(axis=-2) for a in ts], axis=0))

    cells = sum(a.size for a in tasks) * t.size
    values = _resampled([tasks], share, int(n_resamples), seed, values=cells)
    low, high = _percentile(values, confidence)
    return PerformanceProfile(taus=t, share=share(tasks), low=low, high=high)
