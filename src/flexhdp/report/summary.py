"""The headline numbers of a study, per agent, from ``curves.csv``: what the report tabulates.

Every number is an episode return (sum of rho over the episode, paper eq. 18) read from the
curves file only: the final episode's median over the trials with its 32nd-68th percentile band
(the band of the paper's Figures 6-7), the same for each trial's mean over its last
:data:`LAST_EPISODES` episodes, the first episode at which the median curve reaches each threshold,
the compute time, and, next to the task's reference returns, the gap to optimal control and the
normalised score (median - do-nothing) / (optimal - do-nothing). Where the study measured greedy
returns (:mod:`flexhdp.greedy`), the median and band of the greedy return after the final
episode too: training returns are the paper's metric, greedy returns the policy's quality.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp._validation import check_real
from flexhdp.comparison.statistics import LAST_EPISODES
from flexhdp.paper import BAND_PERCENTILES, paper_final_median
from flexhdp.report.bounds import task_key
from flexhdp.results import CONFIG, CURVES, MANIFEST, read_curves, read_json, read_study_config

__all__ = [
    "DEFAULT_THRESHOLDS",
    "LAST_EPISODES",
    "AgentSummary",
    "format_return",
    "summarize",
]

#: Default thresholds for "the episode at which the median first reaches it". On the quadrotor
#: task, doing nothing earns about -750 and the paper's flexible agent ends at about -240.
DEFAULT_THRESHOLDS = (-1000.0, -300.0)


def format_return(value: float | None) -> str:
    """A return as shown in the report: one decimal, or an em dash for None/NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return f"{value:.1f}"


@dataclass(frozen=True)
class AgentSummary:
    """Headline numbers of one agent (all returns are episode returns, sum of rho).

    Attributes
    ----------
    agent : str
    trials : int
        Successful trials.
    failed : int
        Failed trials.
    episodes : int
    final_median, final_low, final_high : float
        Median and 32nd/68th percentiles over trials of the final episode's return.
    last10_median, last10_low, last10_high : float
        The same for each trial's mean return over its last 10 episodes.
    thresholds : tuple of float
    first_episodes : tuple of (int or None)
        Per threshold, the first 1-based episode whose median return is >= it; None if never.
    compute_time_s : float
        Sum of the episode wall times of all trials [s].
    mean_trial_time_s : float
        compute_time_s / trials [s].
    paper_final_median : float or None
    optimal, do_nothing : float or None
        Reference returns of the agent's task.
    gap_to_optimal : float or None
        optimal - final_median (>= 0 unless the optimiser failed).
    normalised_score : float or None
        (final_median - do_nothing) / (optimal - do_nothing).
    greedy_median, greedy_low, greedy_high : float
        Median and 32nd/68th percentiles over trials of the greedy return after the final
        episode; None when it was not measured.
    """

    agent: str
    trials: int
    failed: int
    episodes: int
    final_median: float
    final_low: float
    final_high: float
    last10_median: float
    last10_low: float
    last10_high: float
    thresholds: tuple[float, ...]
    first_episodes: tuple[int | None, ...]
    compute_time_s: float
    mean_trial_time_s: float
    paper_final_median: float | None
    optimal: float | None
    do_nothing: float | None
    gap_to_optimal: float | None
    normalised_score: float | None
    greedy_median: float | None = None
    greedy_low: float | None = None
    greedy_high: float | None = None


def summarize(
    results_dir: str | os.PathLike[str],
    *,
    thresholds: Sequence[float] | None = None,
    bounds: Mapping[str, Any] | None = None,
) -> list[AgentSummary]:
    """Headline numbers of every agent, from ``curves.csv`` (and ``bounds``).

    Parameters
    ----------
    results_dir : path-like
    thresholds : sequence of float
        Returns the median curve must reach (see :class:`AgentSummary`), at least one; None
        gives :data:`DEFAULT_THRESHOLDS`.
    bounds : mapping, optional
        As returned by :func:`compute_bounds`; None leaves the references empty.

    Returns
    -------
    list of AgentSummary
        In the order of the agents in the study.
    """
    thresholds = DEFAULT_THRESHOLDS if thresholds is None else thresholds
    if isinstance(thresholds, str) or not isinstance(thresholds, Sequence) or not thresholds:
        raise TypeError(
            "The 'thresholds' parameter of summarize must be a non-empty sequence of floats. "
            f"Got {thresholds!r} instead."
        )
    levels = tuple(check_real(t, "thresholds", "summarize", allow_inf=True) for t in thresholds)
    root = Path(results_dir)
    curves = read_curves(root / CURVES)
    study = read_study_config(root / CONFIG)
    failed: dict[str, int] = {}
    manifest_path = root / MANIFEST
    if manifest_path.is_file():
        for f in read_json(manifest_path).get("failures", []):
            failed[f["agent"]] = failed.get(f["agent"], 0) + 1
    out = []
    nan = float("nan")
    for agent in study["study"]["agents"]:
        if agent not in curves.agents:  # every trial failed (or none has finished yet)
            cfg = study["agents"][agent]
            out.append(
                AgentSummary(
                    agent,
                    0,
                    failed.get(agent, 0),
                    int(cfg["episodes"]),
                    nan,
                    nan,
                    nan,
                    nan,
                    nan,
                    nan,
                    levels,
                    (None,) * len(levels),
                    0.0,
                    nan,
                    paper_final_median(agent),
                    None,
                    None,
                    None,
                    None,
                )
            )
            continue
        returns = curves.matrix(agent, "return")
        wall = curves.matrix(agent, "wall_time_s")
        n_trials, n_episodes = returns.shape
        final = returns[:, -1]
        last = returns[:, -min(LAST_EPISODES, n_episodes) :].mean(axis=1)
        f_lo, f_hi = np.percentile(final, BAND_PERCENTILES)
        l_lo, l_hi = np.percentile(last, BAND_PERCENTILES)
        med_curve = np.median(returns, axis=0)
        episodes = curves.episodes(agent)
        firsts = []
        for level in levels:
            reached = np.flatnonzero(med_curve >= level)
            firsts.append(int(episodes[reached[0]]) if reached.size else None)
        cfg = study["agents"][agent]
        ref: Mapping[str, Any] = {}
        if bounds is not None:
            ref = bounds.get("tasks", {}).get(
                task_key(cfg["env"]["id"], cfg["env"].get("kwargs", {})), {}
            )
        optimal = ref.get("optimal")
        nothing = ref.get("do_nothing")
        final_median = float(np.median(final))
        score = None
        if optimal is not None and nothing is not None and optimal != nothing:
            score = (final_median - nothing) / (optimal - nothing)
        compute = float(math.fsum(wall.ravel()))
        greedy = curves.matrix(agent, "greedy_return")[:, -1]
        g_med = g_lo = g_hi = None
        if not np.isnan(greedy).any():
            g_med = float(np.median(greedy))
            g_lo, g_hi = (float(v) for v in np.percentile(greedy, BAND_PERCENTILES))
        out.append(
            AgentSummary(
                agent=agent,
                trials=n_trials,
                failed=failed.get(agent, 0),
                episodes=n_episodes,
                final_median=final_median,
                final_low=float(f_lo),
                final_high=float(f_hi),
                last10_median=float(np.median(last)),
                last10_low=float(l_lo),
                last10_high=float(l_hi),
                thresholds=levels,
                first_episodes=tuple(firsts),
                compute_time_s=compute,
                mean_trial_time_s=compute / n_trials,
                paper_final_median=paper_final_median(agent),
                optimal=optimal,
                do_nothing=nothing,
                gap_to_optimal=None if optimal is None else optimal - final_median,
                normalised_score=score,
                greedy_median=g_med,
                greedy_low=g_lo,
                greedy_high=g_hi,
            )
        )
    return out
