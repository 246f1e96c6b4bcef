"""The held-out numbers in ``flexhdp compare`` and as a tuning objective."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexhdp import comparison, results
from flexhdp.config import apply_overrides, load_config
from flexhdp.results import TrialIdentity, TrialRecord, TrialResult
from flexhdp.training import run_trial
from flexhdp.tuning import ObjectiveSpec, Parameter, SearchSpace, TuningSettings, tune_config

TRIALS, EPISODES = 64, 6


def _draw(seed: int, scale: float = 500.0) -> np.ndarray:
    """-scale exp(Z), Z standard normal: heavy-tailed like real returns (trials, episodes)."""
    return -scale * np.exp(np.random.default_rng(seed).standard_normal((TRIALS, EPISODES)))


def _write(path: Path, returns: np.ndarray, held: np.ndarray | None) -> Path:
    records = []
    for t in range(TRIALS):
        extra = {}
        if held is not None:
            extra = {"held_out_mean": held[t], "held_out_worst": 2.0 * held[t]}
        records.append(
            TrialRecord(
                identity=TrialIdentity("ffa", t, 0, (0, t), EPISODES, None),
                result=TrialResult(
                    returns=returns[t],
                    steps=np.full(EPISODES, 150),
                    phase=np.ones(EPISODES, dtype=np.int64),
                    wall_time=np.full(EPISODES, 0.01),
                    **extra,
                ),
            )
        )
    path.mkdir()
    results.write_curves(path / results.CURVES, records)
    return path


def test_compare_tests_the_held_out_metrics_where_both_sides_have_them(tmp_path: Path) -> None:
    """Training returns from one distribution, held-out means 20 times worse on one side.

    log(-R) shifts by 3 standard deviations, so the held-out tests have z > 9 against Holm's
    thresholds near z = 4 (a false "agree" far below 1e-6); the training metrics come from one
    distribution and differ with probability below alpha = 1e-4.
    """
    a = _write(tmp_path / "a", _draw(1), _draw(2))
    b = _write(tmp_path / "b", _draw(3), _draw(4, scale=10000.0))
    result = comparison.compare_directories(a, b, alpha=1e-4, n_resamples=200)
    (agent,) = result.agents
    assert set(agent.metrics) == {"final", "last10", "held_out", "held_out_worst"}
    assert agent.differ == {
        "final": False,
        "last10": False,
        "held_out": True,
        "held_out_worst": True,
    }
    # a side without a held-out evaluation: only the training metrics are tested
    c = _write(tmp_path / "c", _draw(5), None)
    plain = comparison.compare_directories(a, c, alpha=1e-4, n_resamples=200)
    assert set(plain.agents[0].metrics) == {"final", "last10"}


def _result(held: np.ndarray) -> TrialResult:
    n = held.size
    return TrialResult(
        returns=np.zeros(n),
        steps=np.full(n, 150),
        memory_sizes={},
        wall_time=np.zeros(n),
        phase=np.ones(n, dtype=np.int64),
        held_out_mean=held,
        held_out_worst=2.0 * held,
    )


def test_the_held_out_objective_scores_the_evaluated_episodes_of_the_window() -> None:
    held = np.full(30, np.nan)
    held[[9, 19, 24, 29]] = [-900.0, -300.0, -200.0, -100.0]
    spec = ObjectiveSpec.parse("held_out,window=10")
    assert spec.trial_score(_result(held)) == -150.0  # episodes 25 and 30
    worst = ObjectiveSpec.parse("held_out_worst,window=10,trial_statistic=median")
    assert worst.trial_score(_result(held)) == -300.0
    assert "held-out mean" in spec.describe()
    with pytest.raises(ValueError, match=r"'held_out' objective needs a held-out evaluation"):
        ObjectiveSpec.parse("held_out,window=4").trial_score(_result(np.full(30, np.nan)))


def test_tuning_on_the_held_out_objective_flies_the_held_out_starts(tmp_path: Path) -> None:
    cfg = apply_overrides(load_config("paper-sfa"), ["episodes=3", "record_episodes=[]"])
    space = SearchSpace((Parameter("alpha_actor", ("agent.alpha_actor",), 0.01, 1.0),))
    seen = []

    def recording_trial(config, seed, *, record_episodes=None):
        seen.append(config.evaluation)
        return run_trial(config, seed, record_episodes=record_episodes)

    result = tune_config(
        cfg,
        space,
        tmp_path / "t",
        TuningSettings(
            objective=ObjectiveSpec.parse("held_out,window=3"),
            evaluations=1,
            initial=1,
            trials=1,
            n_jobs=1,
        ),
        trial_fn=recording_trial,
    )
    assert seen[0] is not None and seen[0].starts == 32
    assert math.isfinite(result.records[0].objective)
