"""The rows of docs/future-work.md's results table, from the study directory's files alone.

    python docs/results/future-work/table.py docs/results/future-work [REFERENCE]

For each agent: the post-expansion dip, the median over trials of each trial's mean return over
episodes 76-90 (training and greedy), its ratio to the reference agent's (paper-ffa by default;
the goal is at most 0.5: at least 2x better); the median over episodes 76-90 of the median
learning curve (the report's curve) and its ratio; and the final training and greedy returns
(median and 32nd-68th band). Each per-trial number of an agent is compared with the reference's
by the two-sided Mann-Whitney test, Holm-corrected over the table (flexhdp.comparison.statistics, as
`flexhdp compare` does).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from flexhdp.comparison.statistics import compare_samples, holm
from flexhdp.paper import BAND_PERCENTILES
from flexhdp.results import read_curves

#: The episodes after paper-ffa's expansion at 76 (1-based, inclusive) whose mean is the dip.
DIP = (76, 90)


def _band(x: np.ndarray) -> str:
    low, high = np.percentile(x, BAND_PERCENTILES)
    return f"{np.median(x):,.0f} [{low:,.0f}, {high:,.0f}]"


def _metrics(curves, agent: str) -> dict[str, np.ndarray]:
    episodes = curves.episodes(agent)
    window = (episodes >= DIP[0]) & (episodes <= DIP[1])
    train = curves.matrix(agent, "return")
    greedy = curves.matrix(agent, "greedy_return")
    return {
        "dip": train[:, window].mean(axis=1),
        "greedy dip": greedy[:, window].mean(axis=1),
        "final": train[:, -1],
        "greedy final": greedy[:, -1],
    }


def _curve_dip(curves, agent: str) -> float:
    """The median over episodes 76-90 of the median (over trials) training curve."""
    episodes = curves.episodes(agent)
    window = (episodes >= DIP[0]) & (episodes <= DIP[1])
    return float(np.median(np.median(curves.matrix(agent, "return"), axis=0)[window]))


def rows(root: Path, reference: str = "paper-ffa") -> list[str]:
    curves = read_curves(root / "curves.csv")
    ref = _metrics(curves, reference)
    agents = [a for a in curves.agents if a != reference]
    tests = {
        (a, m): compare_samples(v, ref[m]) for a in agents for m, v in _metrics(curves, a).items()
    }
    adjusted, reject = holm([t.p_value for t in tests.values()], 0.01)
    verdict = {}
    for (key, t), p, r in zip(tests.items(), adjusted, reject, strict=True):
        sign = "better" if t.difference.estimate > 0 else "worse"
        verdict[key] = f"{sign}, p = {p:.1g}" if r else f"n.s., p = {p:.1g}"
    out = []
    for agent in [reference, *agents]:
        m = _metrics(curves, agent)
        ratio = np.median(m["dip"]) / np.median(ref["dip"])
        curve = _curve_dip(curves, agent)
        curve_ratio = curve / _curve_dip(curves, reference)
        g_ratio = np.median(m["greedy dip"]) / np.median(ref["greedy dip"])
        cells = []
        for name in ("dip", "greedy dip", "final", "greedy final"):
            cell = _band(m[name])
            if agent != reference:
                cell += f" ({verdict[(agent, name)]})"
            cells.append(cell)
        out.append(
            f"| {agent} | {cells[0]} | {ratio:.2f} | {curve:,.0f} | {curve_ratio:.2f} "
            f"| {cells[1]} | {g_ratio:.2f} | {cells[2]} | {cells[3]} |"
        )
    return out


if __name__ == "__main__":
    root = Path(sys.argv[1])
    reference = sys.argv[2] if len(sys.argv) > 2 else "paper-ffa"
    print(
        f"| agent | training dip: per-trial mean over episodes {DIP[0]}-{DIP[1]} | ratio to "
        f"{reference} | median curve over {DIP[0]}-{DIP[1]} | ratio | greedy dip | ratio | final "
        "| greedy final |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows(root, reference)))
