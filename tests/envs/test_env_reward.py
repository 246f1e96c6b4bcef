"""QuadraticReward (paper eq. 18) on its own."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexhdp.envs import QuadraticReward
from flexhdp.envs.quadrotor2d import paper_reward

WS = np.array([0, 10, 0, 0.449165, 7, 0.3])
WA = np.array([3.551383, 4.983189])
SD = np.array([0, -10, 0, 0, 0, 0.0])


def test_value_matches_the_formula() -> None:
    rho = QuadraticReward(SD, WS, WA)
    rng = np.random.default_rng(0)
    for _ in range(20):
        s = rng.normal(size=6) * 3
        a = rng.uniform(-1, 1, size=2)
        e = SD - s
        expected = -0.5 * (e @ np.diag(WS) @ e + a @ np.diag(WA) @ a)
        assert rho(s, a) == pytest.approx(expected, rel=1e-13)
        assert isinstance(rho(s, a), float)


def test_paper_reward_at_the_start() -> None:
    rho = paper_reward()
    assert rho([0, -9, 0, 0, 0, 0], [0, 0]) == -5.0
    assert rho(SD, [0, 0]) == 0.0
    assert rho(SD, [1, 0]) == pytest.approx(-0.5 * 3.551383)


def test_gradients_match_finite_differences() -> None:
    rho = QuadraticReward(SD, WS, WA)
    s = np.array([0.2, -8.5, 0.4, -0.3, 0.1, 0.7])
    a = np.array([0.3, -0.1])
    h = 1e-6
    fd_a = [(rho(s, a + h * d) - rho(s, a - h * d)) / (2 * h) for d in np.eye(2)]
    fd_s = [(rho(s + h * d, a) - rho(s - h * d, a)) / (2 * h) for d in np.eye(6)]
    np.testing.assert_allclose(rho.action_gradient(s, a), fd_a, atol=1e-7)
    np.testing.assert_allclose(rho.action_gradient(s, a), -WA * a, rtol=1e-15)
    np.testing.assert_allclose(rho.state_gradient(s, a), fd_s, atol=1e-6)


def test_subset() -> None:
    rho = QuadraticReward(SD, WS, WA)
    sub = rho.subset([1, 3], [0])
    s = np.array([0.5, -9.0, 0.1, 0.2, 0.3, 0.4])
    a = np.array([0.2, 0.1])
    expected = -0.5 * (10 * 1.0 + 0.449165 * 0.04 + 3.551383 * 0.04)
    assert sub(s[[1, 3]], a[[0]]) == pytest.approx(expected)
    with pytest.raises(ValueError, match="'state_indices'"):
        rho.subset([6], [0])
    with pytest.raises(ValueError, match="'action_indices'"):
        rho.subset([0], [])


def test_weights_are_read_only_copies() -> None:
    ws = WS.copy()
    rho = QuadraticReward(SD, ws, WA)
    ws[1] = 0.0
    assert rho.Ws[1] == 10.0
    with pytest.raises(ValueError):
        rho.Ws[1] = 1.0
    assert rho.n_states == 6 and rho.n_actions == 2
    assert "QuadraticReward(" in repr(rho)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((SD, WS[:5], WA), "Ws"),
        ((SD, -WS, WA), "Ws"),
        ((SD, WS, [math.nan, 1.0]), "Wa"),
        ((SD, WS, [-1.0, 1.0]), "Wa"),
        (([], [], WA), "s_desired"),
        ((np.zeros((2, 3)), WS, WA), "s_desired"),
    ],
)
def test_bad_weights(args: tuple[object, object, object], name: str) -> None:
    with pytest.raises(ValueError, match=f"The '{name}' parameter of QuadraticReward must be"):
        QuadraticReward(*args)  # type: ignore[arg-type]


def test_weights_of_the_wrong_type() -> None:
    with pytest.raises(TypeError, match="The 'Wa' parameter of QuadraticReward must be"):
        QuadraticReward(SD, WS, "heavy")


def test_bad_shapes_on_call() -> None:
    rho = QuadraticReward(SD, WS, WA)
    with pytest.raises(ValueError, match=r"'s' parameter.*shape \(6,\)"):
        rho(np.zeros(5), np.zeros(2))
    with pytest.raises(ValueError, match=r"'a' parameter.*shape \(2,\)"):
        rho.action_gradient(np.zeros(6), np.zeros(1))
