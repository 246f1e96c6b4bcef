"""The automatic curriculum's decisions: what it tried, kept and forgot (docs/future-work.md).

Read from ``decisions.csv`` (:mod:`flexhdp.mlac.auto_curriculum`): per agent, the stalls, tries,
kept additions and removals and reverts per trial, how many trials end with each variable
active, the most common final variable sets, and the figure of the active variables over the
episodes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.report.summary import AgentSummary
from flexhdp.results import DECISIONS, FIGURES_DIR, active_at, active_names, read_decisions

__all__ = ["decisions_section"]


def decisions_section(
    root: Path, study: Mapping[str, Any], summaries: Sequence[AgentSummary]
) -> list[str]:
    """The section, or nothing when the study has no ``decisions.csv``."""
    path = root / DECISIONS
    if not path.is_file():
        return []
    rows = read_decisions(path)
    agents = [s.agent for s in summaries if any(r["agent"] == s.agent for r in rows)]
    if not agents:
        return []
    lines = [
        "## The automatic curriculum",
        "",
        "Decisions per trial (medians over trials; `decisions.csv` has every one, with its "
        "evidence): stalls detected, candidates tried (the control not counted), additions and "
        "removals kept, rounds the control won, and additions made on the TD-error correlation "
        "alone.",
        "",
        "| agent | trials | stalls | tries | additions kept | removals kept | control won | "
        "added on correlation |",
        "|---|---|---|---|---|---|---|---|",
    ]
    finals: dict[str, list[str]] = {}
    for agent in agents:
        episodes = int(study["agents"][agent]["episodes"])
        by_trial: dict[int, list[dict[str, Any]]] = {}
        for r in rows:
            if r["agent"] == agent:
                by_trial.setdefault(r["trial"], []).append(r)

        def per_trial(test: Any, trials: dict[int, list[dict[str, Any]]] = by_trial) -> str:
            counts = [sum(1 for r in t if test(r)) for t in trials.values()]
            return f"{float(np.median(counts)):g}"

        finals[agent] = [active_at(t, episodes)[-1] for t in by_trial.values()]
        cells = [
            agent,
            str(len(by_trial)),
            per_trial(lambda r: r["event"] == "stall"),
            per_trial(lambda r: r["event"] == "try" and r["candidate"] != "control"),
            per_trial(lambda r: r["event"] == "keep" and r["candidate"].startswith("+")),
            per_trial(lambda r: r["event"] == "keep" and r["candidate"].startswith("-")),
            per_trial(lambda r: r["event"] == "revert"),
            per_trial(lambda r: r["event"] == "add"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Variables active after the final episode (trials with it active, of all trials), and "
        "the most common final variable sets (states / actions):",
        "",
        "| agent | variables | most common final sets |",
        "|---|---|---|",
    ]
    for agent in agents:
        labels = finals[agent]
        names = Counter(n for label in labels for n in dict.fromkeys(active_names(label)))
        variables = ", ".join(f"{n} {c}/{len(labels)}" for n, c in names.items())
        common = "; ".join(
            f"`{s.replace('|', ' / ')}` {c}" for s, c in Counter(labels).most_common(3)
        )
        lines.append(f"| {agent} | {variables} | {common} |")
    lines.append("")
    png = Path(FIGURES_DIR) / "active_variables.png"
    if (root / png).is_file():
        caption = (
            "The share of trials with each variable active (colour), per episode: a try shows "
            "as a band as wide as the try, a kept addition as a row that stays lit, a forgotten "
            "variable as one that goes dark."
        )
        lines += [f"![{caption}]({png.as_posix()})", "", f"*{caption}*", ""]
    return lines
