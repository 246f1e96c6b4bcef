"""Do two results directories agree? Per agent, a two-sample test and bootstrap intervals.

A rerun of a study (``flexhdp reproduce`` on another machine, another library version, another
day) should give the same *distribution* of returns as the original. On the same machine, with
the same seeds, it gives the same returns to the last bit; elsewhere the trials usually part
ways after a while (the learning loop is chaotic and amplifies last-bit differences of the
numerical libraries, see :mod:`flexhdp.provenance`), and only a statistical statement is
possible. This package makes it, per agent and for two or three per-trial numbers
(:data:`METRICS`):

``final``
    the return of the trial's final episode (the paper's headline number);
``last10``
    the trial's mean return over its last :data:`LAST_EPISODES` episodes (all of them when
    there are fewer), the "last 10 episodes" column of the report. The mean, not the median,
    so that the compared number is the one the report prints;
``greedy``
    the greedy return after the final episode (:mod:`flexhdp.greedy`), where both
    directories measured it for every trial.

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
With several agents and metrics, the p-values of all tests of a comparison are corrected
together by **Holm's step-down procedure**, which controls the family-wise error rate: when
all agents agree, the probability that any of them is reported to differ is at most ``alpha``
(default :data:`DEFAULT_ALPHA`, 0.01), under any dependence between the tests (the metrics of
one agent are strongly dependent). Holm is uniformly more powerful than Bonferroni with the
same guarantee. An agent "differs" when at least one of its tests rejects.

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

Modules
-------
:mod:`~flexhdp.comparison.statistics`
    the two-sample statistics over arrays: the metrics, the test with its intervals, Holm's
    correction, the trials a test needs, the bit-identity of two arrays of returns;
:mod:`~flexhdp.comparison.directories`
    :func:`compare_directories`, which reads two results directories and compares them agent
    by agent, and its results :class:`StudyComparison` and :class:`AgentComparison`;
:mod:`~flexhdp.comparison.manifests`
    the differences of the two directories' recorded provenance (``manifest.json``) and
    agent configurations (``config.toml``);
:mod:`~flexhdp.comparison.text`
    :func:`format_comparison`, the text ``flexhdp compare`` prints.
"""

from flexhdp.comparison.bits import BitIdentity, compare_bits, format_bits
from flexhdp.comparison.directories import (
    AgentComparison,
    ComparisonError,
    StudyComparison,
    TooFewTrialsError,
    UnreadableFileWarning,
    compare_directories,
)
from flexhdp.comparison.manifests import provenance_differences
from flexhdp.comparison.statistics import (
    DEFAULT_ALPHA,
    DEFAULT_CONFIDENCE,
    DEFAULT_RESAMPLES,
    LAST_EPISODES,
    METRICS,
    Interval,
    SampleComparison,
    compare_samples,
    holm,
    identical_trials,
    metric_values,
    min_attainable_p,
    min_trials,
)
from flexhdp.comparison.text import format_comparison

__all__ = [
    "DEFAULT_ALPHA",
    "DEFAULT_CONFIDENCE",
    "DEFAULT_RESAMPLES",
    "LAST_EPISODES",
    "METRICS",
    "AgentComparison",
    "BitIdentity",
    "ComparisonError",
    "Interval",
    "SampleComparison",
    "StudyComparison",
    "TooFewTrialsError",
    "UnreadableFileWarning",
    "compare_bits",
    "compare_directories",
    "compare_samples",
    "format_bits",
    "format_comparison",
    "holm",
    "identical_trials",
    "metric_values",
    "min_attainable_p",
    "min_trials",
    "provenance_differences",
]
