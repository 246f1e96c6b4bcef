"""The pitch representation switch: unwrapped (default) or folded as in the original code."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.envs import Quadrotor2DEnv, Quadrotor2DParams
from flexhdp.envs.quadrotor2d_dynamics import step

S0 = np.array([0.0, -9.0, 0.0, 0.0, 0.0, 0.0])
UNWRAPPED = Quadrotor2DParams()
FOLDED = Quadrotor2DParams(pitch="folded")


def _rollout(params: Quadrotor2DParams, a: np.ndarray, n: int) -> np.ndarray:
    states = [S0]
    for _ in range(n):
        states.append(step(states[-1], a, params))
    return np.array(states)


def test_default_is_unwrapped() -> None:
    assert UNWRAPPED.pitch == "unwrapped"
    assert Quadrotor2DEnv().params.pitch == "unwrapped"


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_folded_step_is_arcsin_of_the_unwrapped_pitch(integrator: str) -> None:
    rng = np.random.default_rng(3)
    unwrapped = Quadrotor2DParams(integrator=integrator)
    folded = Quadrotor2DParams(integrator=integrator, pitch="folded")
    for _ in range(50):
        s = np.array([0.0, -9.0, *rng.normal(0, 2, 2), rng.uniform(-1.5, 1.5), rng.normal(0, 8)])
        a = rng.uniform([-1, -0.3], [1, 0.3])
        ref = step(s, a, unwrapped)
        got = step(s, a, folded)
        np.testing.assert_array_equal(got[[0, 1, 2, 3, 5]], ref[[0, 1, 2, 3, 5]])
        assert got[4] == pytest.approx(math.asin(math.sin(ref[4])), abs=1e-15)


def test_folded_pitch_reflects_at_the_vertical() -> None:
    # a2 > 0 pitches nose-up for good (spec §8.7): the plain plant goes past pi/2 and tumbles,
    # the folded one reflects and stays in [-pi/2, pi/2] while the rate keeps its sign
    a = np.array([0.0, 0.05])
    plain = _rollout(UNWRAPPED, a, 40)
    fold = _rollout(FOLDED, a, 40)
    assert plain[:, 4].max() > math.pi / 2 + 0.5
    assert np.all(np.abs(fold[:, 4]) <= math.pi / 2)
    first = int(np.argmax(plain[:, 4] > math.pi / 2))
    # identical until the first crossing, reflected at it
    np.testing.assert_allclose(fold[:first], plain[:first], atol=1e-12)
    assert fold[first, 4] == pytest.approx(math.pi - plain[first, 4], abs=1e-12)
    assert fold[first, 5] == plain[first, 5] > 0.0
    # afterwards the attitude differs, so does the motion
    assert not np.allclose(fold[-1, :4], plain[-1, :4], atol=1e-3)


def test_env_step_and_transition_use_the_pitch_mode() -> None:
    env = gym.make("flexhdp/Quadrotor2D-v0", pitch="folded")
    inner = env.unwrapped
    assert isinstance(inner, Quadrotor2DEnv) and inner.params == FOLDED
    s = np.array([0.0, -9.0, 0.5, 0.0, 1.56, 3.0])
    a = np.array([0.2, 0.3])
    np.testing.assert_array_equal(inner.transition(s, a), step(s, a, FOLDED))
    assert inner.transition(s, a)[4] < math.pi / 2 < step(s, a, UNWRAPPED)[4]
    env.reset(options={"state": s})
    s_tp1, *_ = env.step(a)
    np.testing.assert_array_equal(s_tp1, step(s, a, FOLDED))
    env.close()
    assert not np.array_equal(FOLDED.as_array(), UNWRAPPED.as_array())


def test_bad_pitch_mode() -> None:
    with pytest.raises(
        ValueError,
        match=r"The 'pitch' parameter of Quadrotor2DParams must be one of 'unwrapped', 'folded'\. "
        r"Got 'wrapped' instead\.",
    ):
        Quadrotor2DParams(pitch="wrapped")
