"""Quadrotor3DEnv: Gymnasium conformance, the task protocol, both attitudes and bad input."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs
from flexhdp.envs import ModelBasedTask, Quadrotor2DEnv, Quadrotor3DEnv, Quadrotor3DParams
from flexhdp.envs.attitude import euler_to_quaternion
from flexhdp.envs.quadrotor3d_dynamics import rotor_speeds, step

ENV_ID = "flexhdp/Quadrotor3D-v0"
S0_EULER = np.array([0, 0, -9.0, 0, 0, 0, 0, 0, 0, 0, 0, 0])


@pytest.mark.parametrize("attitude", ["euler", "quaternion"])
def test_check_env_without_warnings(checker_warnings, attitude: str) -> None:
    assert checker_warnings(lambda: gym.make(ENV_ID, attitude=attitude).unwrapped) == []
    noisy = gym.make(ENV_ID, attitude=attitude, random_start=True, integrator="rk4")
    assert checker_warnings(lambda: noisy.unwrapped) == []


def test_registration_and_kwargs() -> None:
    env = gym.make(ENV_ID, integrator="rk4", blade_flapping=False, dt=0.01)
    inner = env.unwrapped
    assert isinstance(inner, Quadrotor3DEnv)
    assert inner.params == Quadrotor3DParams(integrator="rk4", blade_flapping=False, dt=0.01)
    assert env.spec is not None and env.spec.max_episode_steps == 150
    assert flexhdp.envs.make(ENV_ID, max_episode_steps=5).unwrapped.max_episode_steps == 5


def test_spaces_and_task_protocol() -> None:
    env = Quadrotor3DEnv()
    assert isinstance(env, ModelBasedTask)
    np.testing.assert_array_equal(env.action_space.low, [-1, -0.3, -0.3, -0.3])
    np.testing.assert_array_equal(env.action_space.high, [1, 0.3, 0.3, 0.3])
    assert env.observation_space.shape == (12,)
    assert env.state_names == ("x", "y", "z", "xdot", "ydot", "zdot", "phi", "theta", "psi",
                               "phidot", "thetadot", "psidot")  # fmt: skip
    assert env.action_names == ("a1", "a2", "a3", "a4")
    assert env.rate_of == {"x": "xdot", "y": "ydot", "z": "zdot", "phi": "phidot",
                           "theta": "thetadot", "psi": "psidot"}  # fmt: skip
    rho = env.reward_function
    np.testing.assert_array_equal(rho.Ws, [0, 0, 10, 0, 0, 0.449165, 7, 7, 0, 0.3, 0.3, 0.3])
    np.testing.assert_array_equal(rho.Wa, [3.551383, 4.983189, 4.983189, 4.983189])
    quat = Quadrotor3DEnv(attitude="quaternion")
    assert isinstance(quat, ModelBasedTask)
    assert quat.observation_space.shape == (13,)
    assert quat.state_names[6:10] == ("q0", "q1", "q2", "q3")
    assert quat.rate_of == {"x": "xdot", "y": "ydot", "z": "zdot"}


def test_reward_in_the_plane_is_the_2d_reward() -> None:
    env2, env3 = Quadrotor2DEnv(), Quadrotor3DEnv()
    rng = np.random.default_rng(1)
    for _ in range(20):
        s2 = rng.normal(0, 1, 6)
        a2 = rng.uniform([-1, -0.3], [1, 0.3])
        s3 = np.zeros(12)
        s3[[0, 2, 3, 5, 7, 10]] = s2
        r3 = env3.reward_function(s3, np.array([a2[0], a2[1], 0.0, 0.0]))
        assert r3 == pytest.approx(env2.reward_function(s2, a2), rel=1e-14)
    # Roll is weighted as pitch, a3 as a2.
    s = S0_EULER.copy()
    s[6] = 0.2
    t = S0_EULER.copy()
    t[7] = 0.2
    assert env3.reward_function(s, [0, 0, 0.1, 0]) == env3.reward_function(t, [0, 0.1, 0, 0])


def test_both_attitudes_give_the_same_flight() -> None:
    eul, quat = Quadrotor3DEnv(), Quadrotor3DEnv(attitude="quaternion")
    e = eul.reset()[0]
    q = quat.reset()[0]
    rng = np.random.default_rng(3)
    for _ in range(100):
        a = rng.uniform(eul.action_space.low, eul.action_space.high) * 0.2
        e, r_e, *_ = eul.step(a)
        q, r_q, *_ = quat.step(a)
        assert r_e == pytest.approx(r_q, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(e[:6], q[:6], atol=1e-10)
    np.testing.assert_allclose(euler_to_quaternion(e[6:9]), q[6:10], atol=1e-10)
    np.testing.assert_allclose(e[9:], q[10:], atol=1e-10)


@pytest.mark.parametrize("attitude", ["euler", "quaternion"])
def test_step_equals_transition_and_is_rewarded_before_it(attitude: str) -> None:
    env = Quadrotor3DEnv(attitude=attitude)
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["rotor_speeds"], 1922.547, atol=5e-4)
    _, r, terminated, truncated, _ = env.step(np.zeros(4))
    assert r == pytest.approx(-5.0, abs=1e-12) and not terminated and not truncated
    s_t = env.state
    a = np.array([2.0, -1.0, 0.1, 0.5])  # clipped to (1, -0.3, 0.1, 0.3)
    a_exec = np.array([1.0, -0.3, 0.1, 0.3])
    expected = env.transition(s_t, a)
    np.testing.assert_array_equal(env.transition(s_t, a), expected)  # pure
    np.testing.assert_array_equal(env.state, s_t)
    obs, r, _, _, info = env.step(a)
    np.testing.assert_array_equal(obs, expected)
    assert r == env.reward_function(s_t, a_exec)
    np.testing.assert_array_equal(info["rotor_speeds"], rotor_speeds(a_exec, env.params))
    if attitude == "quaternion":
        np.testing.assert_array_equal(obs, step(s_t, a_exec, env.params))


def test_termination_truncation_and_seeded_starts() -> None:
    env = Quadrotor3DEnv()
    env.reset()
    for t in range(1, 151):
        _, _, terminated, truncated, _ = env.step(np.zeros(4))
        assert not terminated and truncated == (t == 150)
    env.reset()
    for _ in range(150):
        obs, _, terminated, _, _ = env.step(np.array([-1.0, 0, 0, 0]))
        if terminated:
            break
    assert terminated and obs[2] > 0.0
    assert env.is_out_of_bounds([0, 0, -5, 0, 15.5, 0, 0, 0, 0, 0, 0, 0])
    noisy = Quadrotor3DEnv(random_start=True)
    a, _ = noisy.reset(seed=7)
    b, _ = noisy.reset(seed=7)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, S0_EULER)
    quat = Quadrotor3DEnv(attitude="quaternion", random_start=True)
    q, _ = quat.reset(seed=7)
    assert np.linalg.norm(q[6:10]) == pytest.approx(1.0, abs=1e-15)


def test_reset_state_option_and_quaternion_normalisation() -> None:
    env = Quadrotor3DEnv(attitude="quaternion")
    obs, _ = env.reset(options={"state": [0, 0, -5, 0, 0, 0, 2.0, 0, 0, 0, 0, 0, 0]})
    np.testing.assert_array_equal(obs[6:10], [1, 0, 0, 0])
    env3 = Quadrotor3DEnv()
    obs, _ = env3.reset(options={"state": [1, 2, -5, 0, 0, 0, 0.1, 0.2, 0.3, 0, 0, 0]})
    np.testing.assert_array_equal(obs, [1, 2, -5, 0, 0, 0, 0.1, 0.2, 0.3, 0, 0, 0])


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_input_raises_and_leaves_the_episode(bad: float) -> None:
    env = Quadrotor3DEnv()
    env.reset()
    before = env.state
    with pytest.raises(ValueError, match="'action' parameter of Quadrotor3DEnv must contain only"):
        env.step(np.array([0.0, bad, 0.0, 0.0]))
    np.testing.assert_array_equal(env.state, before)
    s = S0_EULER.copy()
    s[4] = bad
    with pytest.raises(ValueError, match="'state' parameter of Quadrotor3DEnv must contain only"):
        env.transition(s, np.zeros(4))
    with pytest.raises(ValueError, match=r"options\['state'\]\" parameter of Quadrotor3DEnv.reset"):
        env.reset(options={"state": s})


def test_bad_shapes_and_zero_quaternion_raise() -> None:
    env = Quadrotor3DEnv()
    env.reset()
    with pytest.raises(ValueError, match=r"'action' parameter .* shape \(4,\)"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match=r"'s' parameter .* shape \(12,\)"):
        env.transition(np.zeros(13), np.zeros(4))
    quat = Quadrotor3DEnv(attitude="quaternion")
    with pytest.raises(ValueError, match="quaternion of non-zero norm"):
        quat.transition(np.zeros(13), np.zeros(4))
    with pytest.raises(ValueError, match="'initial_state' parameter of Quadrotor3DEnv"):
        Quadrotor3DEnv(attitude="quaternion", initial_state=np.zeros(13))
    with pytest.raises(gym.error.ResetNeeded):
        Quadrotor3DEnv().step(np.zeros(4))


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"attitude": "matrix"}, ValueError, "'attitude' parameter of Quadrotor3DEnv"),
        ({"pitch": "folded"}, TypeError, "pitch"),
        ({"inertia_zz": 0.0}, ValueError, "'inertia_zz' parameter of Quadrotor3DParams"),
        ({"rotor_torque_factor": -0.5}, ValueError, "'rotor_torque_factor' parameter"),
        ({"mass": -1.0}, ValueError, "'mass' parameter of Quadrotor3DParams must be"),
        ({"render_mode": "rgb"}, ValueError, "'render_mode' parameter of Quadrotor3DEnv"),
        ({"start_std": [0.1] * 6}, ValueError, "'start_std' parameter of Quadrotor3DEnv"),
        ({"max_episode_steps": 0}, ValueError, "'max_episode_steps' parameter"),
    ],
)
def test_bad_constructor_arguments(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        Quadrotor3DEnv(**kwargs)
