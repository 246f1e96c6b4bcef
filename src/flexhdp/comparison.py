"""Do two results directories agree? Per agent, a two-sample test and bootstrap intervals.

A rerun of a study (``flexhdp reproduce`` on another machine, another library version, another
day) should give the same *distribution* of returns as the original. On the same machine, with
the same seeds, it gives the same returns to the last bit; elsewhere the trials usually part
ways after a while (the learning loop is chaotic and amplifies last-bit differences of the
numerical libraries, see :mod:`flexhdp.provenance`), and only a statistical statement is
possible. This module makes it, per agent and for two per-trial numbers (:data:`METRICS`):

``final``
    the return of the trial's final episode (the paper's headline number);
``last10``
    the trial's mean return over its last :data:`LAST_EPISODES` episodes (all of them when
    there are fewer), the "last 10 episodes" column of the report. The mean, not the median,
    so that the compared number is the one the report prints.

Choice of test
--------------
The per-trial returns are heavy-tailed and often bimodal: the static agent's final returns
split into upright flights near -600 and flipped vehicles near -9000, so a few trials lie ten
standard deviations of the others away. The primary test is therefore the two-sided
**Mann-Whitney U test** (:func:`scipy.stats.mannwhitneyu`, exact for small samples without
ties, normal approximation with tie and continuity correction otherwise):

* it uses ranks only, so it is distribution-free under the null hypothesis that both samples
  come from one distribution, which is exactly what a faithful rerun claims; its level holds
  whatever the shape of the returns, and an outlier moves the statistic by at most one rank;
* it is invariant under any increasing transformation of the returns (returns, their logarithm
  of minus the return, normalised scores: one verdict);
* it is most sensitive to what a changed implementation typically does to these returns: shift
  them, or change the proportion of good and failed trials; and its statistic reads directly
  as ``U / (n_a n_b)``, the probability that a trial of A beats a trial of B (ties half).

Its blind spot is a change of spread alone, with the same centre. The two-sample
Kolmogorov-Smirnov test would see it, but has much less power against a shift at these sample
sizes; the Anderson-Darling k-sample test's p-values in scipy are interpolated from a table and
clipped to [0.001, 0.25], which is too coarse for the corrected levels used here. The two
samples are treated as independent. Trials of two directories that share seeds are positively
correlated (identical until they part); the independent-samples test is then conservative: it
says "differ" less often than its level.

Multiple comparisons
--------------------
With several agents and two metrics, the p-values of all tests of a comparison are corrected
together by **Holm's step-down procedure**, which controls the family-wise error rate: when
all agents agree, the probability that any of them is reported to differ is at most ``alpha``
(default :data:`DEFAULT_ALPHA`, 0.01), under any dependence between the tests (the two metrics
of one agent are strongly dependent). Holm is uniformly more powerful than Bonferroni with the
same guarantee. An agent "differs" when at least one of its two tests rejects.

Intervals
---------
Each directory's median and the difference of the medians (A - B) get percentile bootstrap
intervals (:func:`scipy.stats.bootstrap`, :data:`DEFAULT_RESAMPLES` resamples, each sample
resampled on its own, generator seeded with ``seed``: the output is reproducible). The
percentile method rather than BCa: the bootstrap distribution of a median is discrete and the
jackknife estimate of BCa's acceleration is unreliable for it. The intervals are descriptive,
at the level ``confidence``, uncorrected; the verdict comes from the test.

Bit-identical trials
--------------------
Independently of the statistics, :func:`compare_directories` reports for each agent how many
of the trials present in both directories have every episode return equal to the last bit
(compared as IEEE-754 bit patterns), the strongest statement two runs can make.
"""

from __future__ import annotations

import math
import os
import textwrap
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp import results as _results

# scipy.stats is imported where it is used: it takes a second, and the command line's parser
# reads this module's defaults.

__all__ = [
    "DEFAULT_ALPHA",
    "DEFAULT_CONFIDENCE",
    "DEFAULT_RESAMPLES",
    "LAST_EPISODES",
    "METRICS",
    "AgentComparison",
    "ComparisonError",
    "Interval",
    "SampleComparison",
    "StudyComparison",
    "compare_directories",
    "compare_samples",
    "format_comparison",
    "holm",
    "identical_trials",
    "metric_values",
    "min_attainable_p",
    "min_trials",
    "provenance_differences",
]

#: Episodes averaged for the ``last10`` metric (the report's "last 10 episodes").
LAST_EPISODES = 10
#: The per-trial numbers compared, with their descriptions.
METRICS = {
    "final": "final-episode return",
    "last10": f"mean return of the last {LAST_EPISODES} episodes",
}
#: Family-wise level of the verdict.
DEFAULT_ALPHA = 0.01
#: Level of the bootstrap intervals.
DEFAULT_CONFIDENCE = 0.95
#: Bootstrap resamples per interval.
DEFAULT_RESAMPLES = 9999
#: The multiple-comparison correction applied over all tests of a comparison.
CORRECTION = "holm"
TEST = "two-sided Mann-Whitney U"


class ComparisonError(ValueError):
    """The directories cannot be compared (not results, no common agent, too few trials)."""


# --------------------------------------------------------------------------------------------
# statistics over arrays
# --------------------------------------------------------------------------------------------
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


def metric_values(returns: np.ndarray, metric: str) -> np.ndarray:
    """One number per trial from a (n_trials, n_episodes) array of returns.

    Parameters
    ----------
    returns : ndarray, shape (n_trials, n_episodes)
    metric : {"final", "last10"}
        The final episode's return, or the mean of the last :data:`LAST_EPISODES` (all of
        them when there are fewer).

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
    if metric == "final":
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
    """Mann-Whitney U test and bootstrap intervals of the medians of two samples.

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
    See the module docstring for why this test and these intervals.
    """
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
    )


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


# --------------------------------------------------------------------------------------------
# results directories
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AgentComparison:
    """One agent present in both directories.

    Attributes
    ----------
    agent : str
    metrics : dict of str to SampleComparison
        Keys of :data:`METRICS`.
    adjusted_p : dict of str to float
        Holm-adjusted p-value of each metric (over all tests of the comparison).
    differ : dict of str to bool
        Whether each metric's test rejects at the family-wise level.
    verdict : {"agree", "differ"}
        "differ" when any metric differs.
    episodes : int
        Episodes per trial (the same on both sides).
    common_trials, identical_trials : int
        Trials present on both sides, and of these the bit-identical ones.
    config_differences : list of str or None
        Configuration keys of the agent that differ between the two ``config.toml``; None
        when a file could not be read.
    """

    agent: str
    metrics: dict[str, SampleComparison]
    adjusted_p: dict[str, float]
    differ: dict[str, bool]
    verdict: str
    episodes: int
    common_trials: int
    identical_trials: int
    config_differences: list[str] | None

    @property
    def bit_identical(self) -> bool:
        """Every trial is on both sides and all its returns are equal to the last bit."""
        n = self.metrics["final"]
        return self.common_trials == n.n_a == n.n_b == self.identical_trials


@dataclass(frozen=True)
class StudyComparison:
    """Two results directories compared by :func:`compare_directories`.

    Attributes
    ----------
    dir_a, dir_b : str
    alpha : float
        Family-wise level of the verdicts.
    confidence : float
        Level of the intervals.
    n_resamples, seed : int
        Bootstrap settings.
    test, correction : str
        The test and the multiple-comparison correction.
    n_tests : int
        Number of tests corrected together (agents x metrics).
    agents : list of AgentComparison
    only_a, only_b : list of str
        Agents found in one directory only (not compared).
    provenance : list of tuple (str, str, str)
        ``(field, value in A, value in B)`` for every recorded machine or software fact that
        differs between the two manifests ("not recorded" where one lacks it).
    provenance_recorded : tuple of bool
        Whether each manifest records the machine (:mod:`flexhdp.provenance`).
    verdict : {"agree", "differ"}
        "differ" when any agent differs.
    """

    dir_a: str
    dir_b: str
    alpha: float
    confidence: float
    n_resamples: int
    seed: int
    test: str
    correction: str
    n_tests: int
    agents: list[AgentComparison]
    only_a: list[str]
    only_b: list[str]
    provenance: list[tuple[str, str, str]] = field(default_factory=list)
    provenance_recorded: tuple[bool, bool] = (False, False)
    verdict: str = "agree"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable form (the ``--json`` file of ``flexhdp compare``)."""

        def interval(i: Interval) -> dict[str, float]:
            return {"estimate": i.estimate, "low": i.low, "high": i.high}

        return {
            "dir_a": self.dir_a,
            "dir_b": self.dir_b,
            "alpha": self.alpha,
            "confidence": self.confidence,
            "n_resamples": self.n_resamples,
            "seed": self.seed,
            "test": self.test,
            "correction": self.correction,
            "n_tests": self.n_tests,
            "verdict": self.verdict,
            "only_a": list(self.only_a),
            "only_b": list(self.only_b),
            "provenance_recorded": list(self.provenance_recorded),
            "provenance_differences": [{"field": f, "a": a, "b": b} for f, a, b in self.provenance],
            "agents": {
                ac.agent: {
                    "verdict": ac.verdict,
                    "episodes": ac.episodes,
                    "common_trials": ac.common_trials,
                    "identical_trials": ac.identical_trials,
                    "bit_identical": ac.bit_identical,
                    "config_differences": ac.config_differences,
                    "metrics": {
                        m: {
                            "description": METRICS[m],
                            "n_a": s.n_a,
                            "n_b": s.n_b,
                            "median_a": interval(s.median_a),
                            "median_b": interval(s.median_b),
                            "difference": interval(s.difference),
                            "statistic": s.statistic,
                            "p_value": s.p_value,
                            "adjusted_p": ac.adjusted_p[m],
                            "prob_a_greater": s.prob_a_greater,
                            "differ": ac.differ[m],
                        }
                        for m, s in ac.metrics.items()
                    },
                }
                for ac in self.agents
            },
        }


def _read_curves(path: Path) -> _results.Curves:
    # A missing or damaged file is a file error (OSError, ResultsFileError), not bad input.
    try:
        return _results.read_curves(path / _results.CURVES)
    except (OSError, _results.ResultsFileError):
        raise
    except (ValueError, IndexError) as exc:
        raise _results.ResultsFileError(f"Cannot read '{path / _results.CURVES}': {exc}") from exc


def _read_optional(path: Path, reader: Any) -> dict[str, Any] | None:
    try:
        data = reader(path)
    except Exception:  # an absent, older or damaged file only loses the extra lines
        return None
    return data if isinstance(data, dict) else None


def compare_directories(
    dir_a: str | os.PathLike[str],
    dir_b: str | os.PathLike[str],
    *,
    alpha: float = DEFAULT_ALPHA,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = 0,
) -> StudyComparison:
    """Compare, agent by agent, the ``curves.csv`` of two results directories.

    Parameters
    ----------
    dir_a, dir_b : path-like
        Results directories (``curves.csv``; ``config.toml`` and ``manifest.json`` are used
        when present and readable).
    alpha : float
        Family-wise level of the verdicts, in (0, 1); Holm's correction over the
        ``2 x n_agents`` tests.
    confidence, n_resamples, seed
        Bootstrap intervals, as in :func:`compare_samples`. Each agent's generator is seeded
        from ``seed`` and the agent's name, so that adding an agent changes no other output.

    Returns
    -------
    StudyComparison

    Raises
    ------
    ComparisonError
        When a ``curves.csv`` cannot be read, the directories have no agent in common, an
        agent's trials differ in episodes between the directories, or an agent has too few
        trials for the test to reach the corrected level (:func:`min_trials`).
    """
    if not 0.0 < alpha < 1.0:
        raise ComparisonError(f"alpha must be in (0, 1). Got {alpha!r} instead.")
    a, b = Path(dir_a), Path(dir_b)
    curves_a, curves_b = _read_curves(a), _read_curves(b)
    common = [x for x in curves_a.agents if x in curves_b.agents]
    only_a = [x for x in curves_a.agents if x not in curves_b.agents]
    only_b = [x for x in curves_b.agents if x not in curves_a.agents]
    if not common:
        raise ComparisonError(
            f"'{a}' (agents {curves_a.agents}) and '{b}' (agents {curves_b.agents}) have no "
            "agent in common: nothing to compare."
        )
    n_tests = len(METRICS) * len(common)
    needed = min_trials(alpha, n_tests)
    data: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
    for agent in common:
        try:
            ra, rb = curves_a.matrix(agent), curves_b.matrix(agent)
        except (KeyError, ValueError) as exc:
            raise ComparisonError(str(exc)) from exc
        if ra.shape[1] != rb.shape[1]:
            raise ComparisonError(
                f"Agent {agent!r} has {ra.shape[1]} episodes per trial in '{a}' and "
                f"{rb.shape[1]} in '{b}': its final episodes are not comparable."
            )
        best = min_attainable_p(ra.shape[0], rb.shape[0])
        if best > alpha / n_tests:
            raise ComparisonError(
                f"Agent {agent!r} has {ra.shape[0]} trial(s) in '{a}' and {rb.shape[0]} in "
                f"'{b}': too few to test. The smallest p-value the Mann-Whitney test can give "
                f"with these is {best:.2g}, above Holm's first level alpha / {n_tests} = "
                f"{alpha / n_tests:.2g} ({len(common)} agent(s) x {len(METRICS)} metrics); at "
                f"least {needed} trials per directory are needed."
            )
        data[agent] = (curves_a.trials(agent), ra, curves_b.trials(agent), rb)

    samples: dict[str, dict[str, SampleComparison]] = {}
    for agent, (_, ra, _, rb) in data.items():
        agent_seed = [seed, zlib.crc32(agent.encode())]
        samples[agent] = {
            m: compare_samples(
                metric_values(ra, m),
                metric_values(rb, m),
                confidence=confidence,
                n_resamples=n_resamples,
                seed=int(np.random.SeedSequence(agent_seed).generate_state(1)[0]),
            )
            for m in METRICS
        }
    keys = [(agent, m) for agent in common for m in METRICS]
    adjusted, reject = holm([samples[agent][m].p_value for agent, m in keys], alpha)
    adj = {k: float(p) for k, p in zip(keys, adjusted, strict=True)}
    rej = {k: bool(r) for k, r in zip(keys, reject, strict=True)}

    config_a = _read_optional(a / _results.CONFIG, _results.read_study_config)
    config_b = _read_optional(b / _results.CONFIG, _results.read_study_config)
    agents = []
    for agent in common:
        ta, ra, tb, rb = data[agent]
        n_common, n_same = identical_trials(ta, ra, tb, rb)
        differ = {m: rej[(agent, m)] for m in METRICS}
        agents.append(
            AgentComparison(
                agent=agent,
                metrics=samples[agent],
                adjusted_p={m: adj[(agent, m)] for m in METRICS},
                differ=differ,
                verdict="differ" if any(differ.values()) else "agree",
                episodes=int(ra.shape[1]),
                common_trials=n_common,
                identical_trials=n_same,
                config_differences=_config_differences(config_a, config_b, agent),
            )
        )
    manifest_a = _read_optional(a / _results.MANIFEST, _results.read_json)
    manifest_b = _read_optional(b / _results.MANIFEST, _results.read_json)
    return StudyComparison(
        dir_a=str(a),
        dir_b=str(b),
        alpha=float(alpha),
        confidence=float(confidence),
        n_resamples=int(n_resamples),
        seed=int(seed),
        test=TEST,
        correction=CORRECTION,
        n_tests=n_tests,
        agents=agents,
        only_a=only_a,
        only_b=only_b,
        provenance=provenance_differences(manifest_a, manifest_b),
        provenance_recorded=(_has_provenance(manifest_a), _has_provenance(manifest_b)),
        verdict="differ" if any(x.verdict == "differ" for x in agents) else "agree",
    )


def _config_differences(
    a: Mapping[str, Any] | None, b: Mapping[str, Any] | None, agent: str
) -> list[str] | None:
    try:
        ca = a["agents"][agent] if a is not None else None
        cb = b["agents"][agent] if b is not None else None
    except (KeyError, TypeError):
        return None
    if ca is None or cb is None:
        return None
    fa, fb = _flatten(ca), _flatten(cb)
    return [k for k in sorted(set(fa) | set(fb)) if fa.get(k, _MISSING) != fb.get(k, _MISSING)]


_MISSING = object()


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, Mapping):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(d, list) and any(isinstance(v, Mapping) for v in d):
        out = {}
        for i, v in enumerate(d):
            out.update(_flatten(v, f"{prefix}.{i}"))
        return out
    return {prefix: d}


# --------------------------------------------------------------------------------------------
# provenance of the two manifests
# --------------------------------------------------------------------------------------------
NOT_RECORDED = "not recorded"
_RUNS = "CPU models of the runs"


def _get(d: Any, *keys: Any) -> Any:
    for k in keys:
        in_map = isinstance(d, Mapping) and k in d
        in_list = isinstance(d, list) and isinstance(k, int) and -len(d) <= k < len(d)
        if not (in_map or in_list):
            return None
        d = d[k]
    return d


def _has_provenance(manifest: Mapping[str, Any] | None) -> bool:
    return isinstance(_get(manifest, "environment", "provenance"), Mapping)


def _text(value: Any) -> str:
    if value is None:
        return NOT_RECORDED
    if isinstance(value, list):
        return " ".join(str(v) for v in value) if value else "none"
    if isinstance(value, Mapping):
        return ", ".join(f"{k}={v}" for k, v in sorted(value.items())) if value else "none"
    return str(value)


def _blas_text(libs: Any) -> str | None:
    if not isinstance(libs, list):
        return None
    parts = sorted(
        f"{_get(lib, 'internal_api')} {_get(lib, 'version')} ({_get(lib, 'architecture')}, "
        f"{_get(lib, 'num_threads')} thread(s))"
        for lib in libs
        if isinstance(lib, Mapping)
    )
    return "; ".join(parts) if parts else "none"


def _session_machines(manifest: Mapping[str, Any] | None) -> str | None:
    sessions = _get(manifest, "timings", "sessions")
    if not isinstance(sessions, list):
        return None
    models = [_get(s, "provenance", "cpu", "model") for s in sessions]
    known = list(dict.fromkeys(str(m) for m in models if m is not None))
    return " + ".join(known) if known else None


def _provenance_fields(manifest: Mapping[str, Any] | None) -> dict[str, str]:
    env = _get(manifest, "environment")
    prov = _get(env, "provenance")
    fields: dict[str, Any] = {
        "git commit": _get(env, "git", "commit"),
        "git tree modified": _get(env, "git", "dirty"),
        "python": _get(prov, "python", "version") or _get(env, "python"),
        "platform": _get(env, "host", "platform"),
        "CPU model": _get(prov, "cpu", "model"),
        "CPU SIMD flags": _get(prov, "cpu", "simd_flags"),
        _RUNS: _session_machines(manifest),
        "BLAS": _blas_text(_get(prov, "blas")),
        "numpy CPU features": _get(prov, "numpy", "enabled"),
        "numba CPU": _get(prov, "numba", "cpu_name"),
        "libc": (
            None
            if _get(prov, "libc", "name") is None
            else f"{_get(prov, 'libc', 'name')} {_get(prov, 'libc', 'version')}"
        ),
        "environment variables": _get(prov, "env"),
    }
    packages = _get(env, "packages")
    if isinstance(packages, Mapping):
        for name, version in sorted(packages.items()):
            fields[f"package {name}"] = "not installed" if version is None else version
    return {k: _text(v) for k, v in fields.items()}


def provenance_differences(
    manifest_a: Mapping[str, Any] | None, manifest_b: Mapping[str, Any] | None
) -> list[tuple[str, str, str]]:
    """The recorded machine and software facts that differ between two manifests.

    Parameters
    ----------
    manifest_a, manifest_b : mapping or None
        Contents of ``manifest.json`` (None: absent or unreadable). Manifests written before
        :mod:`flexhdp.provenance` existed lack the machine fields; these count as
        "not recorded", not as a difference, when both lack them.

    Returns
    -------
    list of (field, value in A, value in B)
    """
    fa, fb = _provenance_fields(manifest_a), _provenance_fields(manifest_b)
    out = []
    for key in list(dict.fromkeys([*fa, *fb])):
        va, vb = fa.get(key, NOT_RECORDED), fb.get(key, NOT_RECORDED)
        if key == _RUNS and " + " not in va + vb:
            continue  # one machine per side: the same as "CPU model"
        if va != vb:
            out.append((key, va, vb))
    return out


# --------------------------------------------------------------------------------------------
# text output
# --------------------------------------------------------------------------------------------
def _num(x: float) -> str:
    if not math.isfinite(x):
        return str(x)
    return f"{x:.1f}" if abs(x) >= 0.05 or x == 0 else f"{x:.3g}"


def _p(x: float) -> str:
    return f"{x:.3g}"


def _band(i: Interval) -> str:
    return f"{_num(i.estimate)} [{_num(i.low)}, {_num(i.high)}]"


def _table(rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[j]) for r in rows) for j in range(len(rows[0]))]
    lines = []
    for k, r in enumerate(rows):
        lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
        if k == 0:
            lines.append("  " + "  ".join("-" * w for w in widths))
    return [ln.rstrip() for ln in lines]


def format_comparison(result: StudyComparison) -> str:
    """The comparison as the text ``flexhdp compare`` prints."""
    pct = f"{result.confidence * 100:g} %"
    method = (
        f"Test: {result.test} per agent and metric on the per-trial numbers, Holm-corrected "
        f"over {result.n_tests} tests, family-wise level alpha = {result.alpha:g}. Medians "
        f"with {pct} percentile bootstrap intervals ({result.n_resamples} resamples, seed "
        f"{result.seed})."
    )
    lines = [f"A: {result.dir_a}", f"B: {result.dir_b}", *textwrap.wrap(method, 96), ""]
    for ac in result.agents:
        lines.append(f"{ac.agent}: {ac.verdict.upper()}")
        n = ac.metrics["final"]
        if ac.bit_identical:
            ident = f"yes, all {ac.common_trials} trials (every return equal to the last bit)"
        else:
            ident = f"no, {ac.identical_trials} of {ac.common_trials} common trials identical"
            if not n.n_a == n.n_b == ac.common_trials:
                ident += f" (A has {n.n_a} trials, B {n.n_b})"
        lines.append(f"  bit-identical: {ident}")
        if ac.config_differences is None:
            lines.append("  configuration: not compared (config.toml missing or unreadable)")
        elif ac.config_differences:
            shown = ", ".join(ac.config_differences[:6])
            more = len(ac.config_differences) - 6
            lines.append(f"  configuration differs: {shown}" + (f" (+{more})" if more > 0 else ""))
        else:
            lines.append("  configuration: identical")
        rows = [
            [
                "metric",
                "n A",
                "n B",
                f"median A [{pct}]",
                f"median B [{pct}]",
                f"A - B [{pct}]",
                "P(A>B)",
                "U",
                "p",
                "p (Holm)",
                "verdict",
            ]
        ]
        for m, s in ac.metrics.items():
            rows.append(
                [
                    m,
                    str(s.n_a),
                    str(s.n_b),
                    _band(s.median_a),
                    _band(s.median_b),
                    _band(s.difference),
                    f"{s.prob_a_greater:.2f}",
                    f"{s.statistic:g}",
                    _p(s.p_value),
                    _p(ac.adjusted_p[m]),
                    "differ" if ac.differ[m] else "agree",
                ]
            )
        lines += _table(rows)
        lines.append("")
    lines.append("metrics: " + "; ".join(f"{k} = {v} of each trial" for k, v in METRICS.items()))
    for side, names in (("A", result.only_a), ("B", result.only_b)):
        if names:
            lines.append(f"only in {side} (not compared): {', '.join(names)}")
    lines.append("")
    if not any(result.provenance_recorded):
        lines.append(
            "machines: neither manifest records the CPU, BLAS or numpy/numba targets (written "
            "by an older flexhdp, or missing)"
        )
    if result.provenance:
        lines.append("recorded differences between the manifests (A | B):")
        for f, va, vb in result.provenance:
            lines.append(f"  {f}: {va} | {vb}")
    else:
        lines.append("recorded differences between the manifests: none")
    lines.append("")
    differ = [ac.agent for ac in result.agents if ac.verdict == "differ"]
    if differ:
        lines.append(f"verdict: DIFFER at family-wise level {result.alpha:g}: {', '.join(differ)}")
    else:
        lines.append(
            f"verdict: AGREE at family-wise level {result.alpha:g} "
            f"({len(result.agents)} agent(s) compared)"
        )
    return "\n".join(lines)
