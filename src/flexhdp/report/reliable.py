"""The report's reliable statistics of the flexible agents against the baselines.

Beside the medians and the Holm-corrected rank tests of "Against the baselines"
(:mod:`flexhdp.report.baselines`), the statistics RL papers now report (Agarwal et al.,
NeurIPS 2021; :mod:`flexhdp.comparison.reliable`):

* per agent, the interquartile mean of each metric with its 95 % stratified-bootstrap interval;
* per flexible agent and baseline, the probability of improvement P(flexible > baseline) with
  its interval;
* ``figures/performance_profiles.png``: each agent's share of trials above each return.

The metrics are one number per trial: the greedy return after the final episode, the mean of
the last 10 training returns (the tuning campaigns' objective), and the held-out mean after the
final episode where every agent compared measured it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from flexhdp.comparison.reliable import (
    Estimate,
    performance_profile,
    probability_of_improvement,
    stratified_bootstrap,
)
from flexhdp.comparison.statistics import LAST_EPISODES, metric_values
from flexhdp.plotting.profiles import PROFILE_FIGURE, plot_performance_profiles
from flexhdp.report.summary import format_return
from flexhdp.results import FIGURES_DIR, Curves

__all__ = ["RELIABLE_METRICS", "reliable_metrics", "reliable_section"]

#: The metrics of the section: title, ``curves.csv`` column, reduction to one number per trial.
RELIABLE_METRICS: dict[str, tuple[str, str, str]] = {
    "greedy": ("greedy return after the final episode", "greedy_return", "final"),
    "last10": (f"mean of the last {LAST_EPISODES} training returns", "return", "last10"),
    "held_out": ("held-out mean after the final episode", "held_out_mean", "final"),
}

#: Thresholds of a performance profile.
_TAUS = 200


def reliable_metrics(curves: Curves, agents: Sequence[str]) -> dict[str, dict[str, NDArray]]:
    """Metric -> agent -> one number per trial, for the metrics every agent measured."""
    out: dict[str, dict[str, NDArray]] = {}
    for key, (_, column, reduction) in RELIABLE_METRICS.items():
        if column not in curves.columns:
            continue
        values = {a: metric_values(curves.matrix(a, column), reduction) for a in agents}
        if all(v.size >= 2 and np.all(np.isfinite(v)) for v in values.values()):
            out[key] = values
    return out


def _band(e: Estimate) -> str:
    return f"{format_return(e.estimate)} [{format_return(e.low)}, {format_return(e.high)}]"


def _probability(e: Estimate) -> str:
    return f"{e.estimate:.2f} [{e.low:.2f}, {e.high:.2f}]"


def _profiles(
    root: Path, metrics: dict[str, dict[str, NDArray]], formats: Sequence[str]
) -> list[Path]:
    panels = {}
    for key, values in metrics.items():
        pooled = np.concatenate(list(values.values()))
        taus = np.linspace(pooled.min(), pooled.max(), _TAUS)
        panels[RELIABLE_METRICS[key][0]] = {
            a: performance_profile(v, taus, seed=0) for a, v in values.items()
        }
    return plot_performance_profiles(panels, root / FIGURES_DIR, formats=formats)


def reliable_section(
    root: Path,
    curves: Curves,
    flexible: Sequence[str],
    baselines: Sequence[str],
    *,
    formats: Sequence[str] = ("png",),
) -> list[str]:
    """The section's lines, and its figure written under ``root/figures`` (empty if no metric)."""
    agents = [*flexible, *baselines]
    metrics = reliable_metrics(curves, agents)
    if not metrics:
        return []
    names = [RELIABLE_METRICS[k][0] for k in metrics]
    lines = [
        "",
        "### Reliable statistics",
        "",
        "The statistics of Agarwal et al. (NeurIPS 2021) on the same per-trial numbers: the "
        "interquartile mean (IQM, the mean of the middle 50 % of the trials) with its 95 % "
        "stratified-bootstrap interval, and the probability of improvement P(flexible > "
        "baseline), that a trial of the flexible agent scores above one of the baseline (ties "
        "half), with its interval (both samples resampled). Metrics: " + "; ".join(names) + ".",
        "",
        "| Agent | Trials | " + " | ".join(f"IQM: {n}" for n in names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for a in agents:
        cells = [_band(stratified_bootstrap(metrics[k][a], seed=0)) for k in metrics]
        n = len(next(iter(metrics.values()))[a])
        lines.append(f"| {a} | {n} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| Flexible agent | Baseline | "
        + " | ".join(f"P(flexible > baseline): {n}" for n in names)
        + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for m in flexible:
        for b in baselines:
            cells = [
                _probability(probability_of_improvement(metrics[k][m], metrics[k][b], seed=0))
                for k in metrics
            ]
            lines.append(f"| {m} | {b} | " + " | ".join(cells) + " |")
    if _profiles(root, metrics, formats):
        lines += [
            "",
            f"![Performance profiles]({FIGURES_DIR}/{PROFILE_FIGURE}.png)",
            "",
            "*Performance profiles: the share of each agent's trials whose return is above "
            "tau, with 95 % stratified-bootstrap bands; a curve above another is better at "
            "every level of performance.*",
        ]
    lines.append("")
    return lines
