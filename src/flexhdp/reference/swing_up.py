"""The motor pendulum's optimal swing-up: dynamic programming and direct shooting, cross-checked.

The pendulum's state is two-dimensional, so its optimal return from the start state can be
computed two independent ways:

* **dynamic programming** (:mod:`flexhdp.reference.value_iteration`): backward value iteration
  over the T steps on a fine (theta, thetadot) grid with a fine voltage grid. Its V_0(s_0) is an
  estimate of the optimum with a grid error; its one-step-lookahead policy, run on the exact
  plant, gives an action sequence with an achieved return.
* **direct shooting** (:func:`flexhdp.reference.ilqr.solve_ilqr`): box-limited iterative LQR
  over the T voltages on the compiled plant (:class:`flexhdp.reference.plants.PendulumPlant`),
  started from the DP policy's sequence, from two energy-pumping swing-ups (one each way) and
  from bang-bang guesses, which need no grid at all. Plain gradient descent on the voltages
  (L-BFGS-B with the adjoint gradient, as for the quadrotor) does not move here: the optimal
  path balances the pendulum upright for the last 2.25 s, where a change of an early voltage
  grows about 1e10-fold, and its first line search fails. iLQR searches with feedback and
  returns an open-loop sequence all the same.

The optimum reported is the best *achieved* return (the shooting's best end point, which is
never worse than its DP start). The DP value is the cross-check: the two come from different
approximations (a grid and an interpolated value function against a local optimiser on the
exact plant), so their agreement within the DP grid's error says neither is far off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_int, fail
from flexhdp.envs.pendulum import P_J, P_MGL, MotorPendulumEnv, pendulum_step_kernel
from flexhdp.reference.adjoint import OpenLoopSolution
from flexhdp.reference.ilqr import solve_ilqr
from flexhdp.reference.plants import PendulumPlant
from flexhdp.reference.value_iteration import (
    N_ACTIONS,
    N_RATE,
    N_THETA,
    RATE_LIMIT,
    PendulumValueFunction,
    greedy_actions,
    pendulum_value_iteration,
)

__all__ = [
    "BANG_BANG_SWITCHES",
    "DP_TOLERANCE",
    "SwingUpOptimum",
    "bang_bang_actions",
    "energy_pump_actions",
    "swing_up_optimum",
]


#: (first, second) of the bang-bang starts of the shooting (:func:`bang_bang_actions`).
BANG_BANG_SWITCHES: tuple[tuple[int, int], ...] = ((2, 12), (3, 12), (3, 14))

#: Largest relative gap |V_0(s_0) - optimal| / |optimal| accepted on the default DP grid. The
#: gap is the grid's interpolation and voltage-grid error and shrinks four- to ninefold per halving
#: of the spacings (measured: 1.8 % on 90 x 101 x 16 points, 0.20 % on 180 x 201 x 31, 0.05 % on
#: the default 360 x 401 x 61), so ten times the measured gap means a defect, not the grid.
DP_TOLERANCE = 0.005


@dataclass(frozen=True)
class SwingUpOptimum:
    """Result of :func:`swing_up_optimum`.

    Attributes
    ----------
    solution : OpenLoopSolution
        The best open-loop sequence found by shooting (``actions``, ``objective``, ``starts``).
    value_function : PendulumValueFunction
        The DP value functions V_0 .. V_T on the grid.
    dp_value : float
        V_0(s_0), the DP estimate of the optimal return.
    dp_policy_actions : ndarray, shape (T, 1)
        The DP one-step-lookahead policy's actions from s_0 (a start of the shooting).
    dp_policy_return : float
        Their return on the exact plant.
    largest_successor_rate : float
        max |thetadot| of the successors of the states of ``solution`` under the voltage
        limits: the value function never needs the rate grid's edge there when this is below
        its ``rate_limit``.
    """

    solution: OpenLoopSolution
    value_function: PendulumValueFunction
    dp_value: float
    dp_policy_actions: NDArray[np.float64]
    dp_policy_return: float
    largest_successor_rate: float


def energy_pump_actions(task: MotorPendulumEnv, direction: float) -> NDArray[np.float64]:
    """A closed-loop swing-up, recorded as an open-loop guess: pump, then catch.

    Far from upright the full voltage is applied along the rate, which adds energy fastest
    (dE/dt = thetadot (K/R) u - (b + K^2/R) thetadot^2), until the energy
    E = J thetadot^2 / 2 + m g l cos(theta) reaches that of rest upright; at rest it pushes
    towards ``direction``. Within 0.5 rad of upright a PD law u = -(10 theta + thetadot)
    catches it.

    Parameters
    ----------
    task : MotorPendulumEnv
    direction : float
        +1 or -1: the way of the first push.

    Returns
    -------
    ndarray, shape (T, 1)
    """
    if direction not in (1.0, -1.0):
        fail("direction", "energy_pump_actions", "+1 or -1", direction)
    p = task.params.as_array()
    u_max = task.params.u_max
    inertia, mgl = p[P_J], p[P_MGL]
    s = task.initial_state.copy()
    actions = np.empty((task.max_episode_steps, 1))
    for t in range(task.max_episode_steps):
        if math.cos(s[0]) > math.cos(0.5):
            u = -(10.0 * s[0] + s[1])
        elif 0.5 * inertia * s[1] ** 2 + mgl * math.cos(s[0]) >= mgl:
            u = 0.0
        else:
            u = u_max * (math.copysign(1.0, s[1]) if s[1] != 0.0 else direction)
        actions[t, 0] = min(max(u, -u_max), u_max)
        s = pendulum_step_kernel(s, actions[t], p)
    return actions


def bang_bang_actions(task: MotorPendulumEnv, first: int, second: int) -> NDArray[np.float64]:
    """A two-switch guess: -u_max for ``first`` steps, +u_max for ``second`` steps, then catch.

    The first push swings the pendulum back so that the second, the other way, takes it over
    the top: the shape of an optimal swing-up, with no knowledge of its switching times. After
    the pushes the voltage is zero except within 0.5 rad of upright, where the PD law
    u = -(10 theta + thetadot) of :func:`energy_pump_actions` catches it.

    Returns
    -------
    ndarray, shape (T, 1)
    """
    owner = "bang_bang_actions"
    first = check_int(first, "first", owner, low=0)
    second = check_int(second, "second", owner, low=0)
    p = task.params.as_array()
    u_max = task.params.u_max
    s = task.initial_state.copy()
    actions = np.zeros((task.max_episode_steps, 1))
    for t in range(task.max_episode_steps):
        if t < first:
            u = -u_max
        elif t < first + second:
            u = u_max
        elif math.cos(s[0]) > math.cos(0.5):
            u = -(10.0 * s[0] + s[1])
        else:
            u = 0.0
        actions[t, 0] = min(max(u, -u_max), u_max)
        s = pendulum_step_kernel(s, actions[t], p)
    return actions


def swing_up_optimum(
    task: MotorPendulumEnv,
    *,
    n_theta: int = N_THETA,
    n_rate: int = N_RATE,
    rate_limit: float = RATE_LIMIT,
    n_actions: int = N_ACTIONS,
    value_function: PendulumValueFunction | None = None,
) -> SwingUpOptimum:
    """The optimal swing-up of ``task`` from its start state over its episode, two ways.

    Parameters
    ----------
    task : MotorPendulumEnv
        The unwrapped environment: its plant, reward, start state and ``max_episode_steps``.
    n_theta, n_rate, rate_limit, n_actions
        The DP grid (:func:`flexhdp.reference.value_iteration.pendulum_value_iteration`).
    value_function : PendulumValueFunction, optional
        A value function already computed for this plant, reward and horizon (the DP does not
        depend on the start, so the optima from many starts share one); None: computed here.

    Returns
    -------
    SwingUpOptimum
    """
    if not isinstance(task, MotorPendulumEnv):
        fail("task", "swing_up_optimum", "a MotorPendulumEnv", type(task).__name__, TypeError)
    reward = task.reward_function
    horizon = task.max_episode_steps
    s0 = task.initial_state.copy()
    vf = value_function or pendulum_value_iteration(
        task.params,
        reward,
        horizon,
        n_theta=n_theta,
        n_rate=n_rate,
        rate_limit=rate_limit,
        n_actions=n_actions,
    )
    dp_actions = greedy_actions(vf, task.params, reward, s0)
    plant = PendulumPlant(task.params.as_array())
    guesses = {
        "dp-policy": dp_actions,
        "energy-pump+": energy_pump_actions(task, 1.0),
        "energy-pump-": energy_pump_actions(task, -1.0),
        **{
            f"bang-bang {n1}/{n2}": bang_bang_actions(task, n1, n2) for n1, n2 in BANG_BANG_SWITCHES
        },
    }
    solution = solve_ilqr(
        plant,
        s0,
        reward.s_desired,
        reward.Ws,
        reward.Wa,
        horizon=horizon,
        action_low=[-task.params.u_max],
        action_high=[task.params.u_max],
        initial_guesses=guesses,
        periodic=(True, False),
    )
    states = plant.rollout(s0, dp_actions)
    dp_return = float(sum(reward(states[t], dp_actions[t]) for t in range(horizon)))
    # the rate change of a step is monotone in the voltage, so the limits bound it
    u_max = task.params.u_max
    edge = max(
        abs(float(plant.rollout(s, np.array([[u]]))[1, 1]))
        for s in solution.states[:-1]
        for u in (-u_max, u_max)
    )
    return SwingUpOptimum(
        solution=solution,
        value_function=vf,
        dp_value=vf.value(0, s0),
        dp_policy_actions=dp_actions,
        dp_policy_return=dp_return,
        largest_successor_rate=edge,
    )
