"""The rows of docs/future-work.md's automatic-curriculum table, from a study directory's files.

    python table.py STUDY_DIR [REFERENCE]

For each agent: the final training return (episode 150), its mean over the last 10 episodes and
the greedy return after the final episode, per trial, as median [32nd, 68th percentile], each
compared with the reference agent's (paper-ffa by default) by the two-sided Mann-Whitney test,
Holm-corrected over the table ("n.s." at 0.01; flexhdp.comparison.statistics, as
`flexhdp compare` does); and, for an automatic curriculum (decisions.csv), the share of trials
that end with the attitude variables (theta, thetadot and a2) active and with x or xdot active.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from flexhdp.comparison.statistics import compare_samples, holm
from flexhdp.paper import BAND_PERCENTILES
from flexhdp.results import active_at, active_names, read_curves, read_decisions


def _band(x: np.ndarray) -> str:
    low, high = np.percentile(x, BAND_PERCENTILES)
    return f"{np.median(x):,.0f} [{low:,.0f}, {high:,.0f}]"


def _metrics(curves, agent: str) -> dict[str, np.ndarray]:
    train = curves.matrix(agent, "return")
    return {
        "final": train[:, -1],
        "last 10": train[:, -10:].mean(axis=1),
        "greedy final": curves.matrix(agent, "greedy_return")[:, -1],
    }


def _final_sets(root: Path, agent: str, episodes: int) -> list[set[str]] | None:
    path = root / "decisions.csv"
    if not path.is_file():
        return None
    rows = [r for r in read_decisions(path) if r["agent"] == agent]
    if not rows:
        return None
    trials = sorted({r["trial"] for r in rows})
    out = []
    for t in trials:
        label = active_at([r for r in rows if r["trial"] == t], episodes)[-1]
        out.append(set(active_names(label)))
    return out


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
        cells = []
        for name in ("final", "last 10", "greedy final"):
            cell = _band(m[name])
            if agent != reference:
                cell += f" ({verdict[(agent, name)]})"
            cells.append(cell)
        sets = _final_sets(root, agent, int(curves.episodes(agent).max()))
        if sets is None:
            chosen = "(scripted)"
        else:
            attitude = sum({"theta", "thetadot", "a2"} <= s for s in sets)
            lateral = sum(bool({"x", "xdot"} & s) for s in sets)
            chosen = f"{attitude}/{len(sets)} attitude, {lateral}/{len(sets)} x or xdot"
        out.append(f"| {agent} | {cells[0]} | {cells[1]} | {cells[2]} | {chosen} |")
    return out


if __name__ == "__main__":
    root = Path(sys.argv[1])
    reference = sys.argv[2] if len(sys.argv) > 2 else "paper-ffa"
    print("| agent | final | mean of the last 10 | greedy final | variables at the end |")
    print("|---|---|---|---|---|")
    print("\n".join(rows(root, reference)))
