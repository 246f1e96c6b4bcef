"""The report's answer to "does the flexible agent beat the standard tools on the same budget?".

A study that holds MLAC agents and Stable-Baselines3 baselines (docs/baselines.md) gets one
table: every flexible MLAC agent (a curriculum with phases) against every baseline, on

* the greedy return after the final episode, the like-for-like measure of the two policies
  (a baseline's training return is earned with its own exploration, MLAC's with the paper's
  perturbations): the medians with their bootstrap intervals, the difference of the medians,
  and the two-sided Mann-Whitney test, Holm-corrected over the table
  (:mod:`flexhdp.comparison.statistics`, the statistics of ``flexhdp compare``);
* episodes to threshold: the first episode after which the median greedy return reaches each of
  the report's thresholds.

A baseline may train for more episodes than the flexible agent (the sample-efficiency gap at a
multiple of the paper's budget): its row names its number of episodes, so a comparison across
budgets never reads as one on the same budget.

Beside them, the field's reliable statistics (:mod:`flexhdp.report.reliable`): IQMs, the
probability of improvement and performance profiles, and the episodes to each threshold per
trial with their IQMs.

Without a flexible agent, every MLAC agent is compared; without a baseline or an MLAC agent,
or without greedy returns, the section is left out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.comparison.statistics import (
    DEFAULT_ALPHA,
    DEFAULT_CONFIDENCE,
    compare_samples,
    holm,
)
from flexhdp.report.reliable import reliable_section
from flexhdp.report.summary import AgentSummary, format_return
from flexhdp.results import CURVES, Curves, curves_file, read_curves

__all__ = ["baseline_section", "first_greedy_episodes"]


def first_greedy_episodes(
    curves: Curves, agent: str, thresholds: Sequence[float]
) -> tuple[int | None, ...]:
    """Per threshold, the first episode after which the median greedy return over the trials
    is >= it (among the episodes where every trial measured one); None if never."""
    greedy = curves.matrix(agent, "greedy_return")
    measured = ~np.isnan(greedy).any(axis=0)
    episodes = curves.episodes(agent)[measured]
    median = np.median(greedy[:, measured], axis=0)
    out: list[int | None] = []
    for level in thresholds:
        reached = np.flatnonzero(median >= level)
        out.append(int(episodes[reached[0]]) if reached.size else None)
    return tuple(out)


def _roles(study: Mapping[str, Any], agents: Sequence[str]) -> tuple[list[str], list[str]]:
    """(the MLAC agents compared, the baselines) among ``agents``."""
    cfgs = study["agents"]
    baselines = [a for a in agents if "baseline" in cfgs[a]]
    mlac = [a for a in agents if "baseline" not in cfgs[a]]
    flexible = [a for a in mlac if cfgs[a].get("curriculum", {}).get("phases")]
    return (flexible or mlac), baselines


def _first(episode: int | None) -> str:
    return "never" if episode is None else str(episode)


def _sooner(mine: int | None, theirs: int | None, name: str) -> str:
    if mine is None and theirs is None:
        return "neither"
    if theirs is None or (mine is not None and mine < theirs):
        return name
    if mine is None or theirs < mine:
        return "baseline"
    return "same"


def baseline_section(
    root: Path,
    study: Mapping[str, Any],
    summaries: Sequence[AgentSummary],
    *,
    alpha: float = DEFAULT_ALPHA,
) -> list[str]:
    """The table of flexible MLAC agents against the baselines (empty list if none apply)."""
    by_name = {s.agent: s for s in summaries}
    done = [a for a in study["study"]["agents"] if a in by_name and by_name[a].trials >= 2]
    mlac, baselines = _roles(study, done)
    if not mlac or not baselines or not curves_file(root / CURVES).is_file():
        return []
    curves = read_curves(root / CURVES)
    final = {a: curves.matrix(a, "greedy_return")[:, -1] for a in [*mlac, *baselines]}
    if any(np.isnan(v).any() for v in final.values()):
        return []
    thresholds = summaries[0].thresholds
    firsts = {a: first_greedy_episodes(curves, a, thresholds) for a in [*mlac, *baselines]}
    pairs = [(m, b) for m in mlac for b in baselines]
    episodes = {a: int(curves.episodes(a)[-1]) for a in [*mlac, *baselines]}
    tests = [compare_samples(final[m], final[b]) for m, b in pairs]
    adjusted, reject = holm([t.p_value for t in tests], alpha)
    level = " / ".join(f"{t:g}" for t in thresholds)
    lines = [
        "",
        "## Against the baselines",
        "",
        "Each flexible agent against each baseline (Stable-Baselines3 or SBX) on the same task "
        "and seed scheme, and on the same budget unless the baseline's episodes are given "
        "beside its name. Greedy return after the final episode (the deterministic policy from "
        "s0, learning off): medians with "
        f"{DEFAULT_CONFIDENCE:.0%} bootstrap intervals, the difference of the medians "
        "(flexible minus baseline), the probability that a flexible trial beats a baseline "
        "trial, and the two-sided Mann-Whitney p-value, Holm-corrected over the table's "
        f"{len(pairs)} tests; the verdict is at family-wise level {alpha:g}. Episodes to "
        f"threshold: the first episode after which the median greedy return reaches {level}.",
        "",
        "| Flexible agent | Baseline | Greedy: flexible | Greedy: baseline | Difference | "
        "P(flexible > baseline) | p (Holm) | Verdict | "
        + " | ".join(f"First episode >= {t:g}: flexible / baseline" for t in thresholds)
        + " |",
        "|---|---|---|---|---|---|---|---|" + "---|" * len(thresholds),
    ]
    for (m, b), t, p, rejected in zip(pairs, tests, adjusted, reject, strict=True):
        if not rejected:
            verdict = "no clear difference"
        else:
            verdict = f"{m} better" if t.difference.estimate > 0 else f"{b} better"
        reached = " | ".join(
            f"{_first(fm)} / {_first(fb)} ({_sooner(fm, fb, m)} first)"
            if _sooner(fm, fb, m) not in ("neither", "same")
            else f"{_first(fm)} / {_first(fb)}"
            for fm, fb in zip(firsts[m], firsts[b], strict=True)
        )
        budget = f" ({episodes[b]} episodes)" if episodes[b] != episodes[m] else ""
        lines.append(
            f"| {m} | {b}{budget} | {_interval(t.median_a)} | {_interval(t.median_b)} | "
            f"{_interval(t.difference)} | {t.prob_a_greater:.2f} | {p:.2g} | {verdict} | "
            f"{reached} |"
        )
    lines += reliable_section(root, curves, mlac, baselines, thresholds=thresholds)
    lines.append("")
    return lines


def _interval(i: Any) -> str:
    return f"{format_return(i.estimate)} [{format_return(i.low)}, {format_return(i.high)}]"
