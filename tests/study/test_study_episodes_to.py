"""Episodes to a threshold, per trial (flexhdp.report.reliable.episodes_to): known answers on
hand-made curves, with unmeasured episodes, a cut budget and trials that never get there."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexhdp import results
from flexhdp.report.reliable import episodes_to

NAN = np.nan


def _curves(tmp_path: Path, greedy: list[list[float]]) -> results.Curves:
    records = []
    for t, g in enumerate(greedy):
        n = len(g)
        records.append(
            results.TrialRecord(
                identity=results.TrialIdentity("a", t, 1, (0, t), n, None),
                result=results.TrialResult(
                    returns=np.full(n, -500.0),
                    steps=np.full(n, 150),
                    wall_time=np.ones(n),
                    greedy_returns=np.array(g),
                ),
            )
        )
    results.write_curves(tmp_path / results.CURVES, records)
    return results.read_curves(tmp_path / results.CURVES)


def test_the_first_episode_at_the_threshold_per_trial(tmp_path: Path) -> None:
    curves = _curves(
        tmp_path,
        [
            [-2000.0, -250.0, -400.0, -200.0, -150.0, -100.0],  # at 2, whatever comes after
            [-2000.0, NAN, -250.0, -200.0, -150.0, -100.0],  # no flight at 2: at 3
            [-2000.0, -2000.0, -2000.0, -2000.0, -2000.0, -300.0],  # at 6 (>= counts)
            [-2000.0, -900.0, -800.0, -700.0, -600.0, -500.0],  # never
        ],
    )
    assert episodes_to(curves, "a", -300.0).tolist() == [2, 3, 6, 7]
    # cut to the first 5 episodes, the third trial never gets there either
    assert episodes_to(curves, "a", -300.0, 5).tolist() == [2, 3, 6, 6]
    assert episodes_to(curves, "a", -1000.0).tolist() == [2, 3, 6, 2]
    # a level every flight reaches is reached at the first flight
    assert episodes_to(curves, "a", -1e9).tolist() == [1, 1, 1, 1]
    # a budget before the first episode: every trial is censored
    assert episodes_to(curves, "a", -1e9, 0).tolist() == [1, 1, 1, 1]
