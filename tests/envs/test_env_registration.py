"""Registration of both environments: episode lengths, flexhdp.envs.make, reset options."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs
from flexhdp.envs import MOTOR_PENDULUM_ID, QUADROTOR2D_ID

LENGTHS = {QUADROTOR2D_ID: 150, MOTOR_PENDULUM_ID: 100}


def _steps_until_done(env: gym.Env, action: np.ndarray, **reset) -> tuple[int, bool, bool]:
    env.reset(seed=0, **reset)
    n = 0
    while True:
        _, _, terminated, truncated, _ = env.step(action)
        n += 1
        if terminated or truncated:
            return n, terminated, truncated


@pytest.mark.parametrize("env_id", list(LENGTHS))
def test_registered_episode_length_is_the_envs_own(env_id) -> None:
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == LENGTHS[env_id]
    assert env.unwrapped.max_episode_steps == LENGTHS[env_id]
    assert gym.spec(env_id).max_episode_steps == LENGTHS[env_id]


def test_time_limit_and_env_truncate_at_the_same_step() -> None:
    # The pendulum never terminates: every episode ends by truncation, at step 100 in both the
    # raw env and the made one (whose TimeLimit wrapper counts the same steps).
    raw = flexhdp.envs.MotorPendulumEnv()
    made = gym.make(MOTOR_PENDULUM_ID)
    a = np.zeros(1)
    assert _steps_until_done(raw, a) == (100, False, True)
    assert _steps_until_done(made, a) == (100, False, True)
    # Two episodes in a row: the wrapper's counter restarts with reset, as the env's does.
    assert _steps_until_done(made, a) == (100, False, True)


@pytest.mark.parametrize("env_id", list(LENGTHS))
def test_make_hands_max_episode_steps_to_the_env_and_its_time_limit(env_id) -> None:
    env = flexhdp.envs.make(env_id, max_episode_steps=7)
    assert env.unwrapped.max_episode_steps == 7
    assert env.spec.max_episode_steps == 7
    action = np.zeros(env.action_space.shape)
    state = {"options": {"state": [0.0, -10.0, 0, 0, 0, 0]}} if env_id == QUADROTOR2D_ID else {}
    n, terminated, truncated = _steps_until_done(env, action, **state)
    assert (n, truncated) == (7, True) and not terminated
    # Without the keyword it is gymnasium.make.
    assert flexhdp.envs.make(env_id).spec.max_episode_steps == LENGTHS[env_id]


def test_make_refuses_a_bad_max_episode_steps_in_the_env() -> None:
    with pytest.raises(ValueError, match="'max_episode_steps' parameter of Quadrotor2DEnv"):
        flexhdp.envs.make(QUADROTOR2D_ID, max_episode_steps=0)


def test_make_passes_other_ids_to_gymnasium() -> None:
    env = flexhdp.envs.make("Pendulum-v1", max_episode_steps=5)
    assert env.spec.max_episode_steps == 5


def test_the_training_env_has_the_configured_episode_length() -> None:
    from flexhdp.config import apply_overrides, load_config
    from flexhdp.envs import make_from_config

    cfg = apply_overrides(load_config("pendulum"), ["env.kwargs.max_episode_steps=12"])
    env = make_from_config(cfg.env)
    assert env.unwrapped.max_episode_steps == 12 and env.spec.max_episode_steps == 12


@pytest.mark.parametrize(
    ("env_id", "match"),
    [
        ("Nope-v0", r"'env_id' parameter must be a registered .*'flexhdp/Quadrotor2D-v0'"),
        ("Quadrotor2D-v0", r"Got 'Quadrotor2D-v0' instead\..*Did you mean 'flexhdp/Quadrotor2D"),
        ("no_such_module:Thing-v0", r"no_such_module"),
    ],
)
def test_unknown_env_ids_are_refused_with_the_registered_ones(env_id, match) -> None:
    with pytest.raises(ValueError, match=match):
        flexhdp.envs.make(env_id)


def test_find_spec_names_the_parameter_and_refuses_non_str() -> None:
    with pytest.raises(ValueError, match=r"^The 'env.id' parameter"):
        flexhdp.envs.find_spec("Nope-v0", param="env.id")
    with pytest.raises(TypeError, match=r"'env_id' parameter must be a str"):
        flexhdp.envs.find_spec(None)
    assert flexhdp.envs.find_spec(QUADROTOR2D_ID).id == QUADROTOR2D_ID


@pytest.mark.parametrize(
    ("env_id", "owner", "state"),
    [
        (QUADROTOR2D_ID, "Quadrotor2DEnv.reset", [0.0, -9.5, 0, 0, 0, 0]),
        (MOTOR_PENDULUM_ID, "MotorPendulumEnv.reset", [1.0, 0.0]),
    ],
)
def test_reset_options_must_be_a_dict_with_the_key_state(env_id, owner, state) -> None:
    for env in (gym.make(env_id), gym.make(env_id).unwrapped):
        with pytest.raises(TypeError, match=rf"'options' parameter of {owner} must be None or"):
            env.reset(options=["state", state])
        with pytest.raises(TypeError, match=r"Got 'state' instead"):
            env.reset(options="state")
        with pytest.raises(ValueError, match=r"unknown key 'stat'"):
            env.reset(options={"stat": state})
        with pytest.raises(ValueError, match=r"unknown key 'seed'"):
            env.reset(options={"state": state, "seed": 1})
        s, _ = env.reset(options={"state": state})
        np.testing.assert_allclose(s, state)
        default, _ = env.reset(options={})
        again, _ = env.reset(options=None)
        np.testing.assert_array_equal(default, again)
