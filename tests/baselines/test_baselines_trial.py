"""A baseline's trial: its record, its seeds, its greedy return and its refusals.

Every assertion is exact by construction (the same seed gives the same numbers; the greedy
return is a deterministic rollout); none depends on what a baseline learns.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip(
    "stable_baselines3", reason="the baselines need the [baselines] extra (stable-baselines3)"
)

from baselines_helpers import assert_same_results, tiny_config

from flexhdp.baselines import (
    check_baseline,
    hyperparameter_names,
    run_baseline_trial,
    train_baseline,
)
from flexhdp.baselines.wrappers import wrap_env
from flexhdp.config import apply_overrides
from flexhdp.envs import make_from_config
from flexhdp.envs.quadrotor2d import paper_reward
from flexhdp.greedy import evaluation_episodes
from flexhdp.seeds import Child, child_int

SEED = np.random.SeedSequence(5, spawn_key=(7, 0))


@pytest.mark.parametrize("algorithm", ["SAC", "TD3", "PPO"])
def test_record_has_one_entry_per_episode(algorithm: str) -> None:
    cfg = tiny_config(algorithm, "evaluation_interval=2")
    result = run_baseline_trial(cfg, SEED)
    n = cfg.episodes
    assert result.returns.shape == result.steps.shape == result.wall_time.shape == (n,)
    assert np.all(np.isfinite(result.returns)) and np.all(result.wall_time > 0)
    assert np.all((result.steps >= 1) & (result.steps <= 30))
    measured = sorted(int(e) + 1 for e in np.flatnonzero(np.isfinite(result.greedy_returns)))
    assert measured == sorted(evaluation_episodes(n, 2)) == [2, 3]
    assert result.phase is None  # a baseline has no curriculum
    assert result.memory_sizes == {}
    assert sorted(result.trajectories) == [1, 3]
    assert result.state_names == ("x", "z", "xdot", "zdot", "theta", "thetadot")
    assert result.action_names == ("a1", "a2")
    for e, flight in result.trajectories.items():
        steps = int(result.steps[e - 1])
        assert flight["states"].shape == (steps + 1, 6)
        assert flight["actions"].shape == flight["policy_actions"].shape == (steps, 2)
        # the executed actions are in the env's units (a2 in [-0.3, 0.3]), and earn the return
        assert np.all(np.abs(flight["actions"][:, 1]) <= 0.3)
        rho = paper_reward()
        summed = sum(rho(s, a) for s, a in zip(flight["states"], flight["actions"], strict=False))
        assert summed == pytest.approx(result.returns[e - 1], rel=1e-12)


def test_same_seed_same_numbers_and_the_evaluation_changes_nothing() -> None:
    cfg = tiny_config("SAC")
    a, b = run_baseline_trial(cfg, SEED), run_baseline_trial(cfg, SEED)
    assert_same_results(a, b)
    other = run_baseline_trial(cfg, np.random.SeedSequence(5, spawn_key=(7, 1)))
    assert not np.array_equal(a.returns, other.returns)
    quiet = run_baseline_trial(apply_overrides(cfg, ["evaluation_interval=0"]), SEED)
    np.testing.assert_array_equal(quiet.returns, a.returns)
    np.testing.assert_array_equal(quiet.steps, a.steps)
    assert np.all(np.isnan(quiet.greedy_returns))


def test_greedy_return_is_a_deterministic_rollout_of_the_trained_model() -> None:
    cfg = tiny_config("SAC")
    run = train_baseline(cfg, SEED)
    try:
        # a rollout written out by hand: the returned model, on a fresh env in the same
        # wrappers, reset with the trial's evaluation seed, summing the env's rewards
        wrapped = wrap_env(make_from_config(cfg.env))
        obs, _ = wrapped.env.reset(seed=child_int(SEED, Child.EVALUATION))
        total, done, terminated = 0.0, False, False
        while not done:
            action, _ = run.model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = wrapped.env.step(action)
            total += float(reward)
            done = terminated or truncated
        if terminated:  # counted as MLAC counts it: one more step at the out-of-bounds state
            s = wrapped.recorder.state
            a = wrapped.policy(run.model)(s)
            total += paper_reward()(s, a)
        assert run.result.greedy_returns[-1] == total
    finally:
        run.model.get_env().close()


def test_unknown_hyperparameter_names_the_valid_ones() -> None:
    cfg = tiny_config("SAC", "baseline.hyperparameters.learning_rat=0.001")
    with pytest.raises(ValueError) as info:
        check_baseline(cfg)
    message = str(info.value)
    assert message.startswith(
        "The 'hyperparameters' parameter of [baseline] must be a table of keyword arguments "
        "of stable_baselines3.SAC (did you mean 'learning_rate'"
    )
    assert message.endswith("Got 'learning_rat' instead.")
    assert ", ".join(hyperparameter_names("SAC")) in message
    with pytest.raises(ValueError, match="learning_rat"):
        run_baseline_trial(cfg, SEED)


@pytest.mark.parametrize(
    ("key", "match"),
    [
        ("seed=3", r"'hyperparameters.seed' .* the runner sets 'seed' itself \(derived from"),
        ('policy="CnnPolicy"', r"'hyperparameters.policy' .*'MlpPolicy'"),
        ("action_noise=0.1", r"'hyperparameters.action_noise' .* takes a Python object"),
    ],
)
def test_hyperparameters_the_runner_owns_are_refused(key: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_baseline(tiny_config("TD3", f"baseline.hyperparameters.{key}"))


def test_a_value_sb3_refuses_is_reported_before_a_trial() -> None:
    cfg = tiny_config("SAC", 'baseline.hyperparameters.policy_kwargs={net_arch = "wide"}')
    with pytest.raises(ValueError, match=r"stable_baselines3.SAC refuses the \[baseline\]"):
        check_baseline(cfg)


def test_spaces_a_baseline_cannot_handle_are_refused() -> None:
    cfg = apply_overrides(tiny_config("SAC"), ['env.id="CartPole-v1"', "env.kwargs={}"])
    with pytest.raises(TypeError) as info:
        check_baseline(cfg)
    assert str(info.value) == (
        "The 'env.action_space' parameter of the SAC baseline must be a gymnasium.spaces.Box "
        "(continuous actions, rescaled to [-1, 1] with RescaleAction). Got Discrete(2) instead."
    )


def test_a_plain_gymnasium_env_sums_its_own_rewards() -> None:
    cfg = apply_overrides(
        tiny_config("SAC"), ['env.id="Pendulum-v1"', "env.kwargs={max_episode_steps = 20}"]
    )
    assert check_baseline(cfg) == gym.make("Pendulum-v1").unwrapped.dt
    result = run_baseline_trial(cfg, SEED)
    assert result.state_names == ("s0", "s1", "s2") and result.action_names == ("a0",)
    np.testing.assert_array_equal(result.steps, [20, 20, 20])
    assert np.all(np.isfinite(result.greedy_returns))
