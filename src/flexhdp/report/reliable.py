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

Sample efficiency is one number per trial too: the episodes to each of the report's thresholds,
the first episode after which the trial's greedy return reaches it (:func:`episodes_to`). A
trial that never does counts as one episode past its budget (censored), and the table says how
many did. The IQM of these counts is a fair summary while at most a quarter of the trials are
censored (it trims a quarter from each end); the share that reached it is beside it. The
probability that a flexible trial gets there sooner is taken on the two agents' common budget,
so a baseline with more episodes gains nothing from them there.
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

__all__ = ["RELIABLE_METRICS", "episodes_to", "reliable_metrics", "reliable_section"]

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


def episodes_to(
    curves: Curves, agent: str, level: float, horizon: int | None = None
) -> NDArray[np.int64]:
    """Per trial (sorted), the first episode after which its greedy return is >= ``level``,
    among its first ``horizon`` episodes (all of them when None); ``horizon + 1`` (the last
    episode + 1 when None) for a trial that never reaches it there."""
    greedy = curves.matrix(agent, "greedy_return")
    episodes = curves.episodes(agent)
    last = int(episodes[-1]) if horizon is None else int(horizon)
    within = episodes <= last
    if not within.any():
        return np.full(greedy.shape[0], last + 1, dtype=np.int64)
    # NaN (an episode without a greedy flight) compares False: it never counts as reached
    reached = greedy[:, within] >= level
    first = episodes[within][np.argmax(reached, axis=1)]
    return np.where(reached.any(axis=1), first, last + 1).astype(np.int64)


def _band(e: Estimate) -> str:
    return f"{format_return(e.estimate)} [{format_return(e.low)}, {format_return(e.high)}]"


def _probability(e: Estimate) -> str:
    return f"{e.estimate:.2f} [{e.low:.2f}, {e.high:.2f}]"


def _episodes_band(e: Estimate) -> str:
    return f"{e.estimate:.1f} [{e.low:.1f}, {e.high:.1f}]"


def _efficiency(
    curves: Curves, flexible: Sequence[str], baselines: Sequence[str], thresholds: Sequence[float]
) -> list[str]:
    """The tables of the episodes to each threshold, per trial (empty without thresholds)."""
    if not thresholds:
        return []
    agents = [*flexible, *baselines]
    budget = {a: int(curves.episodes(a)[-1]) for a in agents}
    names = [f">= {t:g}" for t in thresholds]
    lines = [
        "",
        "Episodes to threshold, per trial: the first episode after which the trial's greedy "
        "return reaches each threshold, a trial that never does counted as its budget + 1; the "
        "IQM with its 95 % stratified-bootstrap interval, and how many trials reached it. "
        "P(flexible sooner) is the probability that a flexible trial reaches it in fewer "
        "episodes than a baseline trial (ties half), both cut to their common budget.",
        "",
        "| Agent | Episodes | "
        + " | ".join(f"IQM episodes to {n} (reached)" for n in names)
        + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for a in agents:
        cells = []
        for t in thresholds:
            e = episodes_to(curves, a, t)
            band = _episodes_band(stratified_bootstrap(e.astype(np.float64), seed=0))
            cells.append(f"{band} ({int((e <= budget[a]).sum())} of {e.size})")
        lines.append(f"| {a} | {budget[a]} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| Flexible agent | Baseline | Common budget | "
        + " | ".join(f"P(flexible sooner): {n}" for n in names)
        + " |",
        "|---|---|---|" + "---|" * len(names),
    ]
    for m in flexible:
        for b in baselines:
            h = min(budget[m], budget[b])
            cells = [
                _probability(
                    probability_of_improvement(
                        -episodes_to(curves, m, t, h).astype(np.float64),
                        -episodes_to(curves, b, t, h).astype(np.float64),
                        seed=0,
                    )
                )
                for t in thresholds
            ]
            lines.append(f"| {m} | {b} | {h} | " + " | ".join(cells) + " |")
    return lines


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
    thresholds: Sequence[float] = (),
    formats: Sequence[str] = ("png",),
) -> list[str]:
    """The section's lines, and its figure written under ``root/figures`` (empty if no metric);
    with ``thresholds``, the episodes to each of them per trial (:func:`episodes_to`)."""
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
    lines += _efficiency(curves, flexible, baselines, thresholds)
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
