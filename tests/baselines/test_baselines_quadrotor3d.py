"""The 3D quadrotor under a plain Stable-Baselines3 client: ``gymnasium.make`` and the wrappers a
user would apply (float32 observations, actions rescaled to [-1, 1]), a few hundred steps of SAC
and PPO, then a deterministic rollout. Nothing here depends on what is learned."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip(
    "stable_baselines3", reason="the baselines need the [baselines] extra (stable-baselines3)"
)

import torch
from gymnasium.wrappers import RescaleAction, TransformObservation
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.baselines.wrappers import float32_box


def _env() -> gym.Env:
    env = gym.make("flexhdp/Quadrotor3D-v0")
    # the unbounded float64 Box has no float32 bounds: float32_box makes it unbounded in float32
    space = float32_box(env.observation_space)
    env = TransformObservation(env, lambda o: np.asarray(o, dtype=np.float32), space)
    return RescaleAction(env, -1.0, 1.0)


def test_sb3_checks_the_wrapped_3d_env() -> None:
    sb3_check_env(_env(), warn=True)


@pytest.mark.parametrize(("algorithm", "steps"), [(SAC, 300), (PPO, 256)])
def test_a_plain_sb3_client_trains_on_the_3d_env(algorithm, steps: int) -> None:
    torch.set_num_threads(1)
    env = _env()
    kwargs = {"learning_starts": 100, "batch_size": 64} if algorithm is SAC else {"n_steps": 128}
    model = algorithm("MlpPolicy", env, seed=0, device="cpu", **kwargs)
    model.learn(total_timesteps=steps)
    obs, _ = env.reset(seed=1)
    total, done = 0.0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        assert env.action_space.contains(action.astype(np.float32))
        obs, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        done = terminated or truncated
    assert np.isfinite(total) and total <= 0.0  # the reward is a negative quadratic cost
