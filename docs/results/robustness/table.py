"""The rows of docs/robustness.md's tables, from a study directory's files alone.

    python docs/results/robustness/table.py DIR [DIR ...]

For each agent of each study: the final, last-10 (per-trial mean) and greedy medians with the
32nd-68th percentile band, the first episode whose median training return reaches -1,000 and
-300, the final training flights that pitched past 80 degrees, and the trials whose greedy
return after the final episode, or whose final training return, is worse than doing nothing
(the task's do-nothing return, from the directory's bounds.json).
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np

from flexhdp.report import summarize
from flexhdp.results import read_curves, read_json

PITCH_LIMIT = math.radians(80.0)


def _band(median: float | None, low: float | None, high: float | None) -> str:
    if median is None or math.isnan(median):
        return "-"
    return f"{median:,.0f} [{low:,.0f}, {high:,.0f}]"


def _pitched(root: Path, agent: str, episode: int) -> tuple[int, int]:
    """Final flights past 80 degrees, and the flights counted."""
    with open(root / "flight_stats.csv", newline="") as f:
        rows = [
            r for r in csv.DictReader(f) if r["agent"] == agent and int(r["episode"]) == episode
        ]
    return sum(float(r["max_abs_theta"]) > PITCH_LIMIT for r in rows), len(rows)


def rows(root: Path) -> list[str]:
    bounds = read_json(root / "bounds.json")
    curves = read_curves(root / "curves.csv")
    out = []
    for s in summarize(root, thresholds=(-1000.0, -300.0), bounds=bounds):
        nothing = s.do_nothing if s.do_nothing is not None else -math.inf
        final = curves.matrix(s.agent, "return")[:, -1]
        greedy = curves.matrix(s.agent, "greedy_return")[:, -1]
        pitched, flights = _pitched(root, s.agent, s.episodes)
        firsts = ", ".join("never" if e is None else str(e) for e in s.first_episodes)
        pitch = f"{pitched} of {flights}" if flights else "-"
        out.append(
            f"| {s.agent} | {_band(s.final_median, s.final_low, s.final_high)} "
            f"| {_band(s.last10_median, s.last10_low, s.last10_high)} "
            f"| {_band(s.greedy_median, s.greedy_low, s.greedy_high)} | {firsts} | {pitch} "
            f"| {int(np.sum(greedy < nothing))} of {greedy.size} "
            f"| {int(np.sum(final < nothing))} of {final.size} |"
        )
    return out


if __name__ == "__main__":
    print(
        "| agent | final | last 10 | greedy after the final episode | first episode at -1,000, "
        "-300 | final flights past 80 degrees | greedy worse than doing nothing | final worse "
        "than doing nothing |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for directory in sys.argv[1:]:
        print("\n".join(rows(Path(directory))))
