"""Dynamic programming on the pendulum grid: the backup, the periodic angle, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexhdp.envs import MotorPendulumEnv, PendulumParams
from flexhdp.envs.pendulum import pendulum_reward
from flexhdp.reference import greedy_actions, pendulum_value_iteration

SMALL = {"n_theta": 36, "n_rate": 21, "rate_limit": 10.0, "n_actions": 7}


@pytest.fixture(scope="module")
def small():
    return pendulum_value_iteration(PendulumParams(), pendulum_reward(), 5, **SMALL)


def test_the_grid_and_the_last_value_function(small):
    assert small.horizon == 5 and small.values.shape == (6, 36, 21)
    assert small.thetas[0] == -math.pi and small.thetas[1] - small.thetas[0] == pytest.approx(
        math.pi / 18
    )
    assert small.rates[[0, -1]].tolist() == [-10.0, 10.0]
    assert small.voltages[[0, -1]].tolist() == [-3.0, 3.0]
    assert np.all(small.values[5] == 0.0)


def test_each_backup_is_the_best_one_step_lookahead(small):
    # V_t at a grid point, recomputed from V_{t+1} by the env's own transition and reward
    env = MotorPendulumEnv()
    reward = pendulum_reward()
    for t, i, j in [(4, 0, 10), (3, 7, 3), (0, 20, 15), (2, 35, 20)]:
        s = np.array([small.thetas[i], small.rates[j]])
        best = max(
            reward(s, [u]) + small.value(t + 1, env.transition(s, np.array([u])))
            for u in small.voltages
        )
        # the same operations in another order: equal up to rounding
        assert small.values[t, i, j] == pytest.approx(best, rel=1e-12, abs=1e-9)


def test_more_steps_to_go_never_earn_more(small):
    # every reward is <= 0 and the interpolation is a convex combination, so V_t >= V_{t-1}
    assert np.all(np.diff(small.values, axis=0) >= -1e-9)
    # upright at rest is an equilibrium that costs nothing
    assert small.value(0, [0.0, 0.0]) == pytest.approx(0.0, abs=1e-9)


def test_the_angle_axis_is_periodic(small):
    d_theta = 2.0 * math.pi / 36
    for theta in (-3.0, 0.4, 3.1):
        assert small.value(2, [theta + 2.0 * math.pi, 1.3]) == pytest.approx(
            small.value(2, [theta, 1.3]), abs=1e-9
        )
    # halfway between the last grid angle and -pi (= pi): the mean of the two columns
    mid = small.value(1, [math.pi - 0.5 * d_theta, small.rates[4]])
    assert mid == pytest.approx(0.5 * (small.values[1, -1, 4] + small.values[1, 0, 4]))


def test_beyond_the_rate_grid_the_edge_value_is_taken(small):
    assert small.value(1, [0.3, 50.0]) == pytest.approx(small.value(1, [0.3, 10.0]))


def test_greedy_actions_are_on_the_voltage_grid(small):
    actions = greedy_actions(small, PendulumParams(), pendulum_reward(), [math.pi, 0.0])
    assert actions.shape == (5, 1)
    assert set(actions[:, 0]) <= set(small.voltages.tolist())


def test_bad_input_names_the_parameter():
    params, reward = PendulumParams(), pendulum_reward()
    with pytest.raises(ValueError, match=r"'n_theta' parameter of pendulum_value_iteration .*>= 8"):
        pendulum_value_iteration(params, reward, 5, n_theta=4)
    with pytest.raises(ValueError, match="'horizon' parameter of pendulum_value_iteration"):
        pendulum_value_iteration(params, reward, 0)
    with pytest.raises(ValueError, match="'rate_limit' parameter of pendulum_value_iteration"):
        pendulum_value_iteration(params, reward, 5, rate_limit=0.0)
    with pytest.raises(ValueError, match="'n_actions' parameter of pendulum_value_iteration"):
        pendulum_value_iteration(params, reward, 5, n_actions=1)
    with pytest.raises(TypeError, match="'params' parameter of pendulum_value_iteration"):
        pendulum_value_iteration({"dt": 0.03}, reward, 5)
    with pytest.raises(TypeError, match="'reward' parameter of pendulum_value_iteration"):
        pendulum_value_iteration(params, lambda s, a: 0.0, 5)
    vf = pendulum_value_iteration(params, reward, 2, **SMALL)
    with pytest.raises(ValueError, match=r"'t' parameter of PendulumValueFunction.value .*<= 2"):
        vf.value(3, [0.0, 0.0])
    with pytest.raises(ValueError, match=r"'s' parameter of PendulumValueFunction\.value"):
        vf.value(0, [0.0, 0.0, 1.0])
