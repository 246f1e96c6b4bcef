"""Finite-horizon dynamic programming for the motor pendulum on a (theta, thetadot) grid.

The pendulum's state is two-dimensional, so its optimal value can be computed on a grid rather
than only bounded from below by an optimiser. Backward value iteration over the T steps of an
episode,

    V_T(s) = 0,    V_t(s) = max_u [rho(s, u) + V_{t+1}(f(s, u))],

runs on a regular grid of the wrapped angle (periodic, [-pi, pi)) and the rate (a closed interval
that must contain the rates of a swing-up) with a regular grid of voltages in the action box.
V_{t+1} between grid points is bilinear in (theta, thetadot); a successor faster than the rate
grid takes the value of its edge. The plant f is the environment's own compiled one-step map
(:func:`flexhdp.envs.pendulum.pendulum_step_kernel`) and does not depend on t, so every
successor and its interpolation weights are computed once and each backward step is only a
gather and a maximum.

V_0 at the start state is an estimate of the optimal return with an interpolation and an action
grid error; :func:`greedy_actions` turns the value functions into an action sequence by a
one-step lookahead at the states the environment actually reaches, whose return is achieved.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._validation import check_int, check_real, check_vector, fail
from flexhdp.envs.pendulum import PendulumParams, pendulum_step_kernel
from flexhdp.envs.reward import QuadraticReward

__all__ = [
    "N_ACTIONS",
    "N_RATE",
    "N_THETA",
    "RATE_LIMIT",
    "PendulumValueFunction",
    "greedy_actions",
    "pendulum_value_iteration",
]

_OWNER = "pendulum_value_iteration"

#: The default grid: 1 degree in angle, 0.1 rad/s in rate over [-20, 20] rad/s, 0.1 V in
#: voltage (8.8 million successors). An optimal swing-up from hanging down stays below 12 rad/s
#: and one step changes the rate by at most 6.2 rad/s, so no successor of a state on it leaves
#: the rate grid.
N_THETA, N_RATE, RATE_LIMIT, N_ACTIONS = 360, 401, 20.0, 61


@numba.njit(cache=True, inline="always")
def _cell(
    theta: float, rate: float, grid: NDArray[np.float64], n_theta: int, n_rate: int
) -> tuple[int, int, float, float]:
    """Lower grid corner (i, j) and fractions (fx, fy) of a state; ``grid`` holds
    [theta_0, d_theta, rate_0, d_rate]."""
    x = (theta - grid[0]) / grid[1]
    fl = math.floor(x)
    fx = x - fl
    i = int(fl) % n_theta  # the angle axis is periodic
    y = (rate - grid[2]) / grid[3]
    # beyond the rate grid the edge value is taken (the grid is chosen to contain the motion)
    y = min(max(y, 0.0), n_rate - 1.0)
    j = min(math.floor(y), n_rate - 2)
    return i, j, fx, y - j


@numba.njit(cache=True, inline="always")
def _bilinear(v: NDArray[np.float64], i: int, j: int, fx: float, fy: float, n_theta: int) -> float:
    i1 = i + 1 if i + 1 < n_theta else 0
    return (1.0 - fx) * ((1.0 - fy) * v[i, j] + fy * v[i, j + 1]) + fx * (
        (1.0 - fy) * v[i1, j] + fy * v[i1, j + 1]
    )


@numba.njit(cache=True)
def _successors(
    thetas: NDArray[np.float64],
    rates: NDArray[np.float64],
    voltages: NDArray[np.float64],
    p: NDArray[np.float64],
    grid: NDArray[np.float64],
) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float64], NDArray[np.float64]]:
    n_theta, n_rate, n_u = thetas.shape[0], rates.shape[0], voltages.shape[0]
    ci = np.empty((n_theta, n_rate, n_u), dtype=np.int32)
    cj = np.empty((n_theta, n_rate, n_u), dtype=np.int32)
    fx = np.empty((n_theta, n_rate, n_u))
    fy = np.empty((n_theta, n_rate, n_u))
    s = np.empty(2)
    a = np.empty(1)
    for i in range(n_theta):
        for j in range(n_rate):
            s[0] = thetas[i]
            s[1] = rates[j]
            for k in range(n_u):
                a[0] = voltages[k]
                nxt = pendulum_step_kernel(s, a, p)
                ci[i, j, k], cj[i, j, k], fx[i, j, k], fy[i, j, k] = _cell(
                    nxt[0], nxt[1], grid, n_theta, n_rate
                )
    return ci, cj, fx, fy


@numba.njit(cache=True)
def _backup(
    v_next: NDArray[np.float64],
    ci: NDArray[np.int32],
    cj: NDArray[np.int32],
    fx: NDArray[np.float64],
    fy: NDArray[np.float64],
    state_reward: NDArray[np.float64],
    action_reward: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    n_theta, n_rate, n_u = ci.shape
    for i in range(n_theta):
        for j in range(n_rate):
            best = -np.inf
            for k in range(n_u):
                q = action_reward[k] + _bilinear(
                    v_next, ci[i, j, k], cj[i, j, k], fx[i, j, k], fy[i, j, k], n_theta
                )
                best = max(best, q)
            out[i, j] = state_reward[i, j] + best


@numba.njit(cache=True)
def _interpolate(
    v: NDArray[np.float64], theta: float, rate: float, grid: NDArray[np.float64]
) -> float:
    n_theta, n_rate = v.shape
    i, j, fx, fy = _cell(theta, rate, grid, n_theta, n_rate)
    return _bilinear(v, i, j, fx, fy, n_theta)


@dataclass(frozen=True)
class PendulumValueFunction:
    """Result of :func:`pendulum_value_iteration`.

    Attributes
    ----------
    thetas : ndarray, shape (n_theta,)
        Angle grid, -pi + i 2 pi / n_theta (periodic).
    rates : ndarray, shape (n_rate,)
        Rate grid from -rate_limit to rate_limit [rad/s].
    voltages : ndarray, shape (n_actions,)
        Action grid from -u_max to u_max [V].
    values : ndarray, shape (T+1, n_theta, n_rate)
        V_t on the grid; ``values[T]`` is zero.
    wall_time : float
        Seconds spent.
    """

    thetas: NDArray[np.float64]
    rates: NDArray[np.float64]
    voltages: NDArray[np.float64]
    values: NDArray[np.float64]
    wall_time: float

    @property
    def horizon(self) -> int:
        """T, the number of steps."""
        return int(self.values.shape[0] - 1)

    @property
    def _grid(self) -> NDArray[np.float64]:
        return np.array(
            [
                self.thetas[0],
                2.0 * math.pi / self.thetas.shape[0],
                self.rates[0],
                self.rates[1] - self.rates[0],
            ]
        )

    def value(self, t: int, s: ArrayLike) -> float:
        """V_t at state ``s`` (2,), bilinear between the grid points.

        Parameters
        ----------
        t : int
            Step, 0 <= t <= T.
        s : array_like, shape (2,)
            (theta, thetadot); the angle need not be wrapped.
        """
        owner = "PendulumValueFunction.value"
        t = check_int(t, "t", owner, low=0, high=self.horizon)
        s_arr = check_vector(s, "s", owner, size=2)
        return float(_interpolate(self.values[t], s_arr[0], s_arr[1], self._grid))


def pendulum_value_iteration(
    params: PendulumParams,
    reward: QuadraticReward,
    horizon: int,
    *,
    n_theta: int = N_THETA,
    n_rate: int = N_RATE,
    rate_limit: float = RATE_LIMIT,
    n_actions: int = N_ACTIONS,
) -> PendulumValueFunction:
    """Backward value iteration over ``horizon`` steps on a (theta, thetadot) grid.

    Parameters
    ----------
    params : PendulumParams
        The plant (integrator and u_max included).
    reward : QuadraticReward
        The reward on (theta, thetadot) and the voltage, on the state before the transition.
    horizon : int
        T >= 1.
    n_theta : int
        Angle grid points over [-pi, pi) (>= 8).
    n_rate : int
        Rate grid points over [-rate_limit, rate_limit] (>= 3).
    rate_limit : float
        Largest rate on the grid [rad/s] (> 0); it must exceed the rates of the motion the
        value function is used for.
    n_actions : int
        Voltage grid points over [-u_max, u_max] (>= 2).

    Returns
    -------
    PendulumValueFunction
    """
    if not isinstance(params, PendulumParams):
        fail("params", _OWNER, "a PendulumParams", type(params).__name__, TypeError)
    if not isinstance(reward, QuadraticReward) or (reward.n_states, reward.n_actions) != (2, 1):
        fail("reward", _OWNER, "a QuadraticReward on 2 states and 1 action", reward, TypeError)
    horizon = check_int(horizon, "horizon", _OWNER, low=1)
    n_theta = check_int(n_theta, "n_theta", _OWNER, low=8)
    n_rate = check_int(n_rate, "n_rate", _OWNER, low=3)
    n_actions = check_int(n_actions, "n_actions", _OWNER, low=2)
    rate_limit = check_real(rate_limit, "rate_limit", _OWNER, low=0.0, low_inclusive=False)
    t0 = time.perf_counter()
    thetas = -math.pi + np.arange(n_theta, dtype=np.float64) * (2.0 * math.pi / n_theta)
    rates = np.linspace(-rate_limit, rate_limit, n_rate)
    voltages = np.linspace(-params.u_max, params.u_max, n_actions)
    grid = np.array([thetas[0], 2.0 * math.pi / n_theta, rates[0], rates[1] - rates[0]])
    sd = np.asarray(reward.s_desired, dtype=np.float64)
    ws = np.asarray(reward.Ws, dtype=np.float64)
    wa = float(np.asarray(reward.Wa, dtype=np.float64)[0])
    # rho = -1/2 (Ws e^T e + Wa u^2) splits into a state and an action part
    state_reward = -0.5 * (
        ws[0] * (sd[0] - thetas[:, None]) ** 2 + ws[1] * (sd[1] - rates[None, :]) ** 2
    )
    action_reward = -0.5 * wa * voltages**2
    ci, cj, fx, fy = _successors(thetas, rates, voltages, params.as_array(), grid)
    values = np.zeros((horizon + 1, n_theta, n_rate))
    for t in range(horizon - 1, -1, -1):
        _backup(values[t + 1], ci, cj, fx, fy, state_reward, action_reward, values[t])
    return PendulumValueFunction(thetas, rates, voltages, values, time.perf_counter() - t0)


def greedy_actions(
    value_function: PendulumValueFunction,
    params: PendulumParams,
    reward: QuadraticReward,
    s0: ArrayLike,
) -> NDArray[np.float64]:
    """The action sequence of the one-step lookahead on the value functions, from ``s0``.

    At each step t the voltage on the grid that maximises rho(s_t, u) + V_{t+1}(f(s_t, u)) is
    taken at the exact state s_t (not a grid point), and s_{t+1} = f(s_t, u) follows by the
    same one-step map the environment steps with.

    Returns
    -------
    ndarray, shape (T, 1)
    """
    s = check_vector(s0, "s0", "greedy_actions", size=2)
    p = params.as_array()
    grid = value_function._grid
    wa = float(np.asarray(reward.Wa, dtype=np.float64)[0])
    horizon = value_function.horizon
    actions = np.empty((horizon, 1))
    a = np.empty(1)
    for t in range(horizon):
        best, best_u, best_next = -np.inf, 0.0, s
        for u in value_function.voltages:
            a[0] = u
            nxt = pendulum_step_kernel(s, a, p)
            q = -0.5 * wa * u * u + _interpolate(value_function.values[t + 1], nxt[0], nxt[1], grid)
            if q > best:
                best, best_u, best_next = q, float(u), nxt
        actions[t, 0] = best_u
        s = best_next
    return actions
