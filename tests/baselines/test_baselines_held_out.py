"""The SB3 baselines fly the same held-out starts as MLAC, and the flights change nothing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines_helpers import assert_same_results, tiny_config

from flexhdp.baselines import check_baseline, run_baseline_trial, train_baseline
from flexhdp.baselines.wrappers import wrap_env
from flexhdp.config import EvaluationConfig
from flexhdp.envs import make_from_config
from flexhdp.held_out import fly_from_starts, held_out_starts
from flexhdp.mlac.task import reward_functions

SEED = np.random.SeedSequence(5, spawn_key=(7, 0))


def test_a_baseline_flies_the_held_out_starts_and_trains_the_same() -> None:
    cfg = tiny_config("SAC")
    held = dataclasses.replace(cfg, evaluation=EvaluationConfig(starts=3, interval=2))
    plain = run_baseline_trial(cfg, SEED)
    run = train_baseline(held, SEED)
    try:
        assert_same_results(plain, run.result)
        result = run.result
        assert np.isfinite(result.held_out_mean).tolist() == [False, True, True]
        np.testing.assert_array_equal(result.held_out_starts, held_out_starts(held))
        # the final model flown by hand from the same starts gives the recorded returns
        env = make_from_config(held.env)
        task = env.unwrapped
        policy = wrap_env(make_from_config(held.env)).policy(run.model)
        flights = fly_from_starts(
            env,
            policy,
            result.held_out_starts,
            reward=reward_functions(task.reward_function)[0],
            transition=task.transition,
        )
        np.testing.assert_array_equal(flights.returns, result.held_out_returns)
        assert result.held_out_mean[-1] == flights.mean
    finally:
        run.model.get_env().close()


def test_a_baseline_with_a_bad_start_distribution_is_refused_before_a_trial() -> None:
    cfg = dataclasses.replace(tiny_config("SAC"), evaluation=EvaluationConfig(spread=(0.1,) * 3))
    with pytest.raises(ValueError, match=r"'evaluation.spread'.*6 entries"):
        check_baseline(cfg)
