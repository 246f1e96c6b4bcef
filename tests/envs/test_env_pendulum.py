"""MotorPendulumEnv: hand-derived facts of the dynamics, wrapping, reward, Gymnasium conformance."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from flexhdp.envs import ModelBasedTask, MotorPendulumEnv, PendulumParams
from flexhdp.envs.pendulum import (
    pendulum_derivative,
    pendulum_reward,
    pendulum_step,
    wrap_angle,
)

ENV_ID = "flexhdp/MotorPendulum-v0"
P = PendulumParams()
J, M, L, B, K, R, G = 1.91e-4, 0.055, 0.042, 3e-6, 0.0536, 9.5, 9.81
NORMALISE_HINT = "we recommend using a symmetric and normalized space"


def test_constants() -> None:
    assert (P.inertia, P.mass, P.length, P.damping) == (J, M, L, B)
    assert (P.torque_constant, P.resistance, P.gravity) == (K, R, G)
    assert (P.dt, P.substeps, P.u_max) == (0.03, 10, 3.0)
    assert P.viscous_coefficient == pytest.approx(B + K**2 / R, rel=1e-15)
    # Underactuated: the motor cannot hold the weight horizontal.
    assert K * P.u_max / R < M * G * L


def test_upright_and_hanging_equilibria() -> None:
    np.testing.assert_array_equal(pendulum_derivative([0.0, 0.0], [0.0], P), [0.0, 0.0])
    np.testing.assert_array_equal(pendulum_step([0.0, 0.0], [0.0], P), [0.0, 0.0])
    np.testing.assert_allclose(pendulum_derivative([math.pi, 0.0], [0.0], P), 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("s", "u", "expected"),
    [
        ((math.pi / 2, 0.0), 0.0, M * G * L / J),  # 118.64 rad/s^2, falls away from upright
        ((-math.pi / 2, 0.0), 0.0, -M * G * L / J),
        ((0.0, 0.0), 3.0, K / R * 3.0 / J),  # 88.62 rad/s^2 of motor authority
        ((0.0, 1.0), 0.0, -(B + K**2 / R) / J),  # friction plus back-EMF damping
        ((0.4, -2.0), -1.5, (M * G * L * math.sin(0.4) + 2.0 * (B + K**2 / R) - 1.5 * K / R) / J),
    ],
)
def test_angular_acceleration_by_hand(s: tuple[float, float], u: float, expected: float) -> None:
    f = pendulum_derivative(s, [u], P)
    assert f[0] == s[1]
    assert f[1] == pytest.approx(expected, rel=1e-12)


def test_numbers_by_hand() -> None:
    assert abs(M * G * L / J - 118.6445) < 1e-4
    assert abs(K / R * 3.0 / J - 88.6195) < 1e-4


def test_rk4_substeps_match_a_fine_reference() -> None:
    from scipy.integrate import solve_ivp

    s = np.array([2.5, -4.0])
    u = np.array([2.0])
    ref = solve_ivp(
        lambda _t, y: pendulum_derivative(y, u, P),
        (0.0, 0.03),
        s,
        rtol=1e-13,
        atol=1e-13,
        method="DOP853",
    ).y[:, -1]
    err10 = np.max(np.abs(pendulum_step(s, u, P) - ref))
    err5 = np.max(np.abs(pendulum_step(s, u, PendulumParams(substeps=5)) - ref))
    assert err10 < 1e-7
    # Fourth order: halving the substep divides the error by about 2^4.
    assert 12.0 < err5 / err10 < 20.0


@pytest.mark.parametrize(
    ("theta", "wrapped"),
    [
        (0.0, 0.0),
        (math.pi, -math.pi),
        (-math.pi, -math.pi),
        (3 * math.pi / 2, -math.pi / 2),
        (-3 * math.pi / 2, math.pi / 2),
        (7 * math.pi + 0.1, -math.pi + 0.1),
        (1.0, 1.0),
    ],
)
def test_wrap_angle(theta: float, wrapped: float) -> None:
    w = wrap_angle(theta)
    assert -math.pi <= w < math.pi
    assert w == pytest.approx(wrapped, abs=1e-12)


def test_step_wraps_the_angle() -> None:
    s = np.array([math.pi - 0.01, 5.0])
    s1 = pendulum_step(s, [0.0], P)
    assert -math.pi <= s1[0] < 0.0  # passed through +pi and came out near -pi
    s2 = np.array([-math.pi + 0.01, -5.0])
    assert pendulum_step(s2, [0.0], P)[0] > 0.0


def test_reward() -> None:
    rho = pendulum_reward()
    rng = np.random.default_rng(0)
    for _ in range(10):
        theta, thetadot, u = rng.uniform(-3, 3, size=3)
        expected = -(5 * theta**2 + 0.1 * thetadot**2 + u**2)
        assert rho([theta, thetadot], [u]) == pytest.approx(expected, rel=1e-14)
        np.testing.assert_allclose(rho.action_gradient([theta, thetadot], [u]), [-2 * u])


def test_check_env_only_the_volt_scale_hint(checker_warnings) -> None:
    msgs = checker_warnings(lambda: gym.make(ENV_ID).unwrapped)
    # The Box is in volts as in the original benchmark; Gymnasium only suggests normalising it.
    assert all(NORMALISE_HINT in m for m in msgs), msgs
    assert len(msgs) <= 1


def test_episode() -> None:
    env = MotorPendulumEnv()
    assert isinstance(env, ModelBasedTask)
    assert env.state_names == ("theta", "thetadot")
    assert env.action_names == ("u",)
    assert env.rate_of == {"theta": "thetadot"}
    assert env.dt == 0.03
    np.testing.assert_array_equal(env.action_space.low, [-3.0])
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs, [-math.pi, 0.0])  # (pi, 0) wrapped to [-pi, pi)
    assert info == {}
    total = 0.0
    for t in range(1, 101):
        s_t = env.state
        obs, r, terminated, truncated, _ = env.step(np.array([5.0]))  # clipped to 3 V
        assert r == pytest.approx(pendulum_reward()(s_t, [3.0]), rel=1e-15)
        assert -math.pi <= obs[0] < math.pi
        assert not terminated
        assert truncated == (t == 100)
        total += r
    assert r == pytest.approx(-(5 * s_t[0] ** 2 + 0.1 * s_t[1] ** 2 + 9.0))
    assert env.is_out_of_bounds(obs) is False
    # The first reward at the start is -(5 pi^2 + u^2).
    env.reset()
    _, r0, _, _, _ = env.step([1.0])
    assert r0 == pytest.approx(-(5 * math.pi**2 + 1.0))


def test_constant_voltage_cannot_swing_up() -> None:
    # A constant 3 V settles the weight at a tilted equilibrium, never upright.
    env = MotorPendulumEnv(max_episode_steps=1000)
    env.reset()
    for _ in range(1000):
        obs, *_ = env.step([3.0])
    assert abs(obs[1]) < 1e-3
    equilibrium = math.asin(-K * 3.0 / R / (M * G * L))  # sin(theta) = -K u / (R m g l)
    assert abs(wrap_angle(obs[0] - (math.pi - equilibrium))) < 1e-3


def test_transition_equals_step_and_is_pure() -> None:
    env = MotorPendulumEnv()
    obs, _ = env.reset(seed=1)
    env.action_space.seed(1)
    for _ in range(30):
        a = env.action_space.sample() * 1.5
        before = env.state
        predicted = env.transition(obs, a)
        np.testing.assert_array_equal(env.state, before)
        obs, *_ = env.step(a)
        np.testing.assert_array_equal(predicted, obs)


def test_same_seed_same_rollout() -> None:
    def run(seed: int) -> np.ndarray:
        env = MotorPendulumEnv()
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(100):
            out.append(env.step(env.action_space.sample())[0])
        return np.array(out)

    np.testing.assert_array_equal(run(4), run(4))
    assert not np.array_equal(run(4), run(5))


def test_reset_to_a_given_state_wraps_it() -> None:
    env = MotorPendulumEnv()
    obs, _ = env.reset(options={"state": [3 * math.pi / 2, 1.0]})
    np.testing.assert_allclose(obs, [-math.pi / 2, 1.0])


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_bad_input(bad: float) -> None:
    env = MotorPendulumEnv()
    env.reset()
    with pytest.raises(ValueError, match="The 'action' parameter of MotorPendulumEnv"):
        env.step([bad])
    with pytest.raises(ValueError, match="The 'state' parameter of MotorPendulumEnv"):
        env.transition([bad, 0.0], [0.0])
    with pytest.raises(ValueError, match=r"'action'.*shape \(1,\)"):
        env.step([0.0, 0.0])
    with pytest.raises(ValueError, match="'s' parameter must contain only finite"):
        pendulum_step([0.0, bad], [0.0], P)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"inertia": 0.0}, "inertia"),
        ({"mass": -0.055}, "mass"),
        ({"dt": 0.0}, "dt"),
        ({"substeps": 0}, "substeps"),
        ({"u_max": 0.0}, "u_max"),
        ({"resistance": math.nan}, "resistance"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
    ],
)
def test_bad_parameters(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=f"The '{name}' parameter of"):
        MotorPendulumEnv(**kwargs)  # type: ignore[arg-type]


def test_unknown_argument() -> None:
    with pytest.raises(TypeError, match="'voltage'"):
        MotorPendulumEnv(voltage=3.0)
    with pytest.raises(TypeError, match="'substeps' parameter of PendulumParams must be an int"):
        PendulumParams(substeps=2.5)  # type: ignore[arg-type]


def test_kwargs_through_make() -> None:
    env = gym.make(ENV_ID, u_max=2.0, substeps=20)
    inner = env.unwrapped
    assert isinstance(inner, MotorPendulumEnv)
    assert inner.params.substeps == 20
    np.testing.assert_array_equal(inner.action_space.high, [2.0])
    env.close()
