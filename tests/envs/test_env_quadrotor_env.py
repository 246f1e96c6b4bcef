"""Quadrotor2DEnv: Gymnasium conformance, the task protocol, determinism and bad input."""

from __future__ import annotations

import importlib
import math

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs
from flexhdp.envs import ModelBasedTask, Quadrotor2DEnv, Quadrotor2DParams
from flexhdp.envs.quadrotor2d import is_out_of_bounds
from flexhdp.envs.quadrotor2d_dynamics import rotor_speeds, step

S0 = np.array([0.0, -9.0, 0.0, 0.0, 0.0, 0.0])
ENV_ID = "flexhdp/Quadrotor2D-v0"


def test_check_env_without_warnings(checker_warnings) -> None:
    assert checker_warnings(lambda: gym.make(ENV_ID).unwrapped) == []
    made = checker_warnings(lambda: gym.make(ENV_ID, random_start=True, integrator="rk4").unwrapped)
    assert made == []


def test_registration_and_kwargs() -> None:
    env = gym.make(ENV_ID, integrator="rk4", blade_flapping=False, dt=0.01)
    inner = env.unwrapped
    assert isinstance(inner, Quadrotor2DEnv)
    assert inner.params == Quadrotor2DParams(integrator="rk4", blade_flapping=False, dt=0.01)
    assert inner.dt == 0.01
    env.close()


def test_registration_is_idempotent() -> None:
    importlib.reload(flexhdp.envs)
    flexhdp.envs.register_envs()
    assert ENV_ID in gym.registry
    assert "flexhdp/MotorPendulum-v0" in gym.registry
    gym.make(ENV_ID).close()


def test_spaces() -> None:
    env = Quadrotor2DEnv()
    np.testing.assert_array_equal(env.action_space.low, [-1.0, -0.3])
    np.testing.assert_array_equal(env.action_space.high, [1.0, 0.3])
    assert env.action_space.dtype == np.float64
    assert env.observation_space.shape == (6,)
    assert env.observation_space.dtype == np.float64


def test_task_protocol() -> None:
    env = Quadrotor2DEnv()
    assert isinstance(env, ModelBasedTask)
    assert env.state_names == ("x", "z", "xdot", "zdot", "theta", "thetadot")
    assert env.action_names == ("a1", "a2")
    assert env.rate_of == {"x": "xdot", "z": "zdot", "theta": "thetadot"}
    assert env.dt == 0.02
    rho = env.reward_function
    np.testing.assert_array_equal(rho.s_desired, [0, -10, 0, 0, 0, 0])
    np.testing.assert_array_equal(rho.Ws, [0, 10, 0, 0.449165, 7, 0.3])
    np.testing.assert_array_equal(rho.Wa, [3.551383, 4.983189])


def test_reset_start_and_info() -> None:
    env = Quadrotor2DEnv()
    obs, info = env.reset(seed=3)
    np.testing.assert_array_equal(obs, S0)
    assert obs.dtype == np.float64
    np.testing.assert_allclose(info["rotor_speeds"], 1922.547, atol=5e-4)
    obs, _ = env.reset(options={"state": [1, -5, 0, 0, 0.1, 0]})
    np.testing.assert_array_equal(obs, [1, -5, 0, 0, 0.1, 0])


def test_step_reward_is_on_pre_transition_state_and_executed_action() -> None:
    env = Quadrotor2DEnv()
    env.reset()
    obs, r, terminated, truncated, info = env.step(np.zeros(2))
    assert r == pytest.approx(-5.0, abs=1e-12)  # 0.5 * 10 * 1^2 at z = -9
    np.testing.assert_allclose(obs, S0, atol=1e-12)
    assert not terminated and not truncated

    s_t = env.state
    assert s_t is not None
    a = np.array([2.0, -1.0])  # clipped to (1, -0.3)
    obs, r, _, _, info = env.step(a)
    a_exec = np.array([1.0, -0.3])
    np.testing.assert_array_equal(obs, step(s_t, a_exec, env.params))
    assert r == env.reward_function(s_t, a_exec)
    np.testing.assert_array_equal(info["rotor_speeds"], rotor_speeds(a_exec, env.params))
    np.testing.assert_array_equal(a, [2.0, -1.0])  # the caller's action is not modified


def test_reward_value_by_hand() -> None:
    env = Quadrotor2DEnv()
    s = np.array([0.3, -8.0, 1.0, 0.5, 0.2, -0.4])
    env.reset(options={"state": s})
    _, r, _, _, _ = env.step([0.5, 0.1])
    e = np.array([0, -10, 0, 0, 0, 0]) - s
    ws = np.array([0, 10, 0, 0.449165, 7, 0.3])
    expected = -0.5 * (e @ (ws * e) + 3.551383 * 0.25 + 4.983189 * 0.01)
    assert r == pytest.approx(expected, rel=1e-14)


def test_truncation_at_150_steps() -> None:
    env = Quadrotor2DEnv()
    env.reset()
    for t in range(1, 151):
        _, _, terminated, truncated, _ = env.step(np.zeros(2))
        assert not terminated
        assert truncated == (t == 150)


def test_termination_when_falling_through_the_ground() -> None:
    env = Quadrotor2DEnv()
    env.reset()
    for _ in range(150):
        obs, _, terminated, _, _ = env.step(np.array([-1.0, 0.0]))
        if terminated:
            break
    assert terminated
    assert obs[1] > 0.0 or abs(obs[3]) > 15.0
    assert env.is_out_of_bounds(obs)


@pytest.mark.parametrize(
    ("s", "out"),
    [
        ([0, -9, 0, 0, 0, 0], False),
        ([0, -25.0, 0, 0, 0, 0], False),
        ([0, -25.0001, 0, 0, 0, 0], True),
        ([0, 0.0, 0, 0, 0, 0], False),
        ([0, 1e-9, 0, 0, 0, 0], True),
        ([0, -9, 15.0, -15.0, 0, 0], False),
        ([0, -9, 15.001, 0, 0, 0], True),
        ([0, -9, -15.001, 0, 0, 0], True),
        ([0, -9, 0, 15.001, 0, 0], True),
        ([0, -9, 0, -15.001, 0, 0], True),
        ([1e6, -9, 0, 0, 50.0, 100.0], False),  # x, theta and thetadot are not bounded
    ],
)
def test_out_of_bounds(s: list[float], out: bool) -> None:
    assert is_out_of_bounds(s) is out
    assert Quadrotor2DEnv().is_out_of_bounds(np.array(s, dtype=float)) is out


def rollout(seed: int, random_start: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    env = Quadrotor2DEnv(random_start=random_start)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    states, actions, rewards = [obs], [], []
    for _ in range(150):
        a = env.action_space.sample()
        obs, r, terminated, truncated, _ = env.step(a)
        states.append(obs)
        actions.append(a)
        rewards.append(r)
        if terminated or truncated:
            break
    return np.array(states), np.array(actions), np.array(rewards)


@pytest.mark.parametrize("random_start", [False, True])
def test_same_seed_same_150_step_rollout(random_start: bool) -> None:
    s1, a1, r1 = rollout(7, random_start)
    s2, a2, r2 = rollout(7, random_start)
    assert len(r1) == 150 or np.any(np.abs(s1[-1, 2:4]) > 15) or not -25 <= s1[-1, 1] <= 0
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(a1, a2)
    np.testing.assert_array_equal(r1, r2)
    s3, _, _ = rollout(8, random_start)
    assert not np.array_equal(s1, s3)


def test_random_start_is_seed_determined() -> None:
    env = Quadrotor2DEnv(random_start=True)
    a, _ = env.reset(seed=11)
    b, _ = env.reset(seed=11)
    c, _ = env.reset(seed=12)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    d, _ = env.reset()  # continues the seeded stream
    assert not np.array_equal(c, d)
    # Noise is start_std * N(0, 1) around the paper's start.
    std = np.array([0.5, 0.5, 0.2, 0.2, 0.05, 0.1])
    rng = np.random.default_rng(0)
    env = Quadrotor2DEnv(random_start=True, start_std=std)
    env.np_random = rng
    draws = np.array([env.reset()[0] for _ in range(400)])
    np.testing.assert_allclose(draws.mean(axis=0), S0, atol=0.1)
    np.testing.assert_allclose(draws.std(axis=0), std, rtol=0.15)
    # Zero noise on a component keeps it exact.
    env = Quadrotor2DEnv(random_start=True, start_std=[0, 1, 0, 0, 0, 0])
    s, _ = env.reset(seed=0)
    assert s[0] == 0.0 and s[1] != -9.0


def test_fixed_start_ignores_seed() -> None:
    env = Quadrotor2DEnv()
    a, _ = env.reset(seed=1)
    b, _ = env.reset(seed=2)
    np.testing.assert_array_equal(a, S0)
    np.testing.assert_array_equal(b, S0)


def test_transition_equals_step_and_has_no_side_effects() -> None:
    env = Quadrotor2DEnv(random_start=True)
    obs, _ = env.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(20):
        a = rng.uniform(-1.5, 1.5, size=2)
        s_before = env.state
        rng_state = env.np_random.bit_generator.state
        a_copy = a.copy()
        predicted = env.transition(obs, a)
        predicted_again = env.transition(obs, a)
        np.testing.assert_array_equal(env.state, s_before)
        assert env.np_random.bit_generator.state == rng_state
        np.testing.assert_array_equal(a, a_copy)
        obs, _, _, _, _ = env.step(a)
        np.testing.assert_array_equal(predicted, obs)
        np.testing.assert_array_equal(predicted_again, obs)


def test_transition_clips_the_action_and_works_before_reset() -> None:
    env = Quadrotor2DEnv()
    s = np.array([0.1, -9.5, 0.3, -0.2, 0.05, 0.1])
    np.testing.assert_array_equal(env.transition(s, [3.0, 0.9]), step(s, (1.0, 0.3), env.params))
    np.testing.assert_array_equal(
        env.transition(s, [-3.0, -0.9]), step(s, (-1.0, -0.3), env.params)
    )
    np.testing.assert_array_equal(
        env.transition(list(s), (0.2, 0.1)), step(s, (0.2, 0.1), env.params)
    )


def test_transition_uses_the_configured_integrator() -> None:
    s = np.array([0.0, -9.0, 0.5, 0.2, 0.1, 0.3])
    a = np.array([0.2, 0.05])
    e = Quadrotor2DEnv().transition(s, a)
    r = Quadrotor2DEnv(integrator="rk4").transition(s, a)
    np.testing.assert_array_equal(r, step(s, a, Quadrotor2DParams(integrator="rk4")))
    assert not np.allclose(e, r, atol=1e-6)


# -- bad input ------------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_action_raises(bad: float) -> None:
    env = Quadrotor2DEnv()
    env.reset()
    with pytest.raises(ValueError, match="The 'action' parameter of Quadrotor2DEnv must contain"):
        env.step(np.array([0.0, bad]))
    with pytest.raises(ValueError, match="'action'"):
        env.transition(S0, [bad, 0.0])
    np.testing.assert_array_equal(env.state, S0)  # a rejected step changes nothing


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_state_raises(bad: float) -> None:
    env = Quadrotor2DEnv()
    s = S0.copy()
    s[4] = bad
    with pytest.raises(ValueError, match="The 'state' parameter of Quadrotor2DEnv must contain"):
        env.transition(s, np.zeros(2))
    with pytest.raises(ValueError, match="'state'"):
        env.transition(s, [math.nan, 0.0])  # the state is named first
    with pytest.raises(ValueError, match=r"options\['state'\]"):
        env.reset(options={"state": s})
    with pytest.raises(ValueError, match="'initial_state'"):
        Quadrotor2DEnv(initial_state=s)


def test_wrong_shapes_raise() -> None:
    env = Quadrotor2DEnv()
    env.reset()
    with pytest.raises(ValueError, match=r"'action'.*shape \(2,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"'action'.*shape \(2,\)"):
        env.transition(S0, 0.0)
    with pytest.raises(ValueError, match=r"'s'.*shape \(6,\)"):
        env.transition(S0[:4], np.zeros(2))


def test_step_before_reset_raises() -> None:
    with pytest.raises(gym.error.ResetNeeded):
        Quadrotor2DEnv().step(np.zeros(2))


def test_unknown_constructor_argument_raises() -> None:
    with pytest.raises(TypeError, match="unexpected keyword argument 'intgrator'"):
        Quadrotor2DEnv(intgrator="rk4")
    with pytest.raises(TypeError, match="'blade_flaping'"):
        gym.make(ENV_ID, blade_flaping=False)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mass": -1.0}, "mass"),
        ({"dt": 0.0}, "dt"),
        ({"arm_length": 0.0}, "arm_length"),
        ({"integrator": "midpoint"}, "integrator"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"start_std": [1, 1, 1, 1, 1, -1]}, "start_std"),
        ({"initial_state": [0, -9, 0]}, "initial_state"),
        ({"render_mode": "rgb"}, "render_mode"),
    ],
)
def test_bad_constructor_values_raise(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=f"The '{name}' parameter of"):
        Quadrotor2DEnv(**kwargs)  # type: ignore[arg-type]


def test_params_and_overrides_combine() -> None:
    base = Quadrotor2DParams(mass=0.45)
    env = Quadrotor2DEnv(base, dt=0.01)
    assert env.params.mass == 0.45 and env.params.dt == 0.01
    with pytest.raises(TypeError, match="'params' parameter"):
        Quadrotor2DEnv(params={"mass": 0.4})  # type: ignore[arg-type]
