"""The rows of docs/environments.md's 3D table, from the 3D study directory's files alone.

    python table.py STUDY_DIR [REFERENCE]

Per agent, median [32nd, 68th percentile] over trials of the training return at episodes 75,
150, 225 and the final episode, and of the greedy return after the final episode; the share of
final training flights that left the bounds (fewer or more steps than the episode's 150: the
episode ended at the out-of-bounds state); and the ratio of the final median to the 3D optimum
of bounds.json. Each agent's final and greedy returns are compared with the reference's
(sfa-3d by default) by the two-sided Mann-Whitney test, Holm-corrected ("n.s." at 0.01).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from flexhdp.comparison.statistics import compare_samples, holm
from flexhdp.paper import BAND_PERCENTILES
from flexhdp.results import read_bounds, read_curves


def _band(x: np.ndarray) -> str:
    low, high = np.percentile(x, BAND_PERCENTILES)
    return f"{np.median(x):,.0f} [{low:,.0f}, {high:,.0f}]"


def main(root: Path, reference: str) -> None:
    curves = read_curves(root / "curves.csv")
    tasks = read_bounds(root / "bounds.json")["tasks"]
    optimum = float(next(t["optimal"] for t in tasks.values() if "optimal" in t))
    finals = {a: curves.matrix(a, "return")[:, -1] for a in curves.agents}
    greedy = {a: curves.matrix(a, "greedy_return")[:, -1] for a in curves.agents}
    others = [a for a in curves.agents if a != reference]
    tests = [compare_samples(finals[a], finals[reference]) for a in others]
    tests += [compare_samples(greedy[a], greedy[reference]) for a in others]
    adjusted, reject = holm([t.p_value for t in tests], 0.01)
    verdicts = []
    for t, p, r in zip(tests, adjusted, reject, strict=True):
        sign = "better" if t.difference.estimate > 0 else "worse"
        verdicts.append(f" ({sign}, p = {p:.1g})" if r else f" (n.s., p = {p:.1g})")
    n = len(others)
    print(
        "| agent | trials | episode 75 | episode 150 | episode 225 | final | greedy final "
        "| final flights out of bounds | final median / optimum |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for agent in curves.agents:
        r = curves.matrix(agent, "return")
        steps = curves.matrix(agent, "steps")[:, -1]
        cells = [_band(r[:, e - 1]) if e <= r.shape[1] else "" for e in (75, 150, 225)]
        final, green = _band(finals[agent]), _band(greedy[agent])
        if agent != reference:
            i = others.index(agent)
            final += verdicts[i]
            green += verdicts[n + i]
        out = f"{np.mean(steps != 150):.0%}"
        ratio = np.median(finals[agent]) / optimum
        print(
            f"| {agent} | {r.shape[0]} | {' | '.join(cells)} | {final} | {green} | {out} "
            f"| {ratio:.1f} |"
        )
    print(f"\n3D optimum (bounds.json): {optimum:.3f}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else "sfa-3d")
