"""Compiled greedy flights: an LLR actor's greedy policy flown on a compiled plant in one call.

:func:`flexhdp.held_out.fly_from_starts` flies a policy through the env's Python ``step``, one
call into compiled code per query and per plant step. For the MLAC agent's greedy policy on
flexhdp's own plants (the 2D and the 3D quadrotor, the motor pendulum) every part of a step is
a compiled kernel already, so here one numba call flies all the starts (from the states the
env's ``reset`` starts from):

- the actor's query on the active states, by :func:`flexhdp.llr.kernels.knn_fit` on the
  actor's own records (:meth:`flexhdp.llr.approximator.LLR.query_records`), read-only as
  :meth:`flexhdp.mlac.MLACAgent.greedy_action` (no age reset);
- the action assembly: the actor's outputs at the active actions, the others at their value in
  :attr:`flexhdp.mlac.MLACAgent.greedy_action_template`;
- the plant step, by the env's own transition kernel (:mod:`flexhdp.envs.compiled`: the
  finiteness check, clipping to the Box, the control step:
  :func:`~flexhdp.envs.quadrotor2d_dynamics.transition_kernel`, its 3D counterpart,
  :func:`~flexhdp.envs.pendulum.pendulum_transition_kernel`) on the env's packed parameters;
- the reward, the task's rho by :func:`~flexhdp.envs.reward.quadratic_reward_kernel` on the
  policy action, and the sum, in the order :func:`flexhdp.greedy.greedy_return` adds;
- the termination test (the hover bounds; the pendulum has none) and the truncation at the
  episode length.

The same kernels on the same records in the same order: the flights are bit for bit those of
the Python loop (``tests/held_out/test_compiled_flights.py``). :func:`compiled_flights` decides
which flights it can fly and returns None for every other case (another env or wrapper, another
policy, the env's own reward, a render mode, an actor with fewer than k samples, a query or a
step the kernels reject), and the Python loop flies those.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numba
import numpy as np
from numpy.typing import NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._types import Policy, Reward, Transition
from flexhdp.envs.compiled import compiled_plant, out_of_bounds, plant_step
from flexhdp.envs.reward import QuadraticReward, quadratic_reward_kernel
from flexhdp.llr.kernels import knn_fit

__all__ = ["compiled_flights"]

#: Status of a compiled flight: every flight flown, or a query or step the kernels rejected (the
#: Python loop then flies the starts and raises the error the user should see).
_DONE, _REJECTED = 0, 1

Flights = tuple[
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.bool_],
    tuple[NDArray[np.float64], ...] | None,
]


#: A flight's scratch arrays, allocated once per flight rather than at every step (an
#: allocation in compiled code costs about 40 ns, and a step of 3-4 us made six of them beside
#: the query's own): the query's ``(xq, value, jac, idx, dist)`` and the full action ``a``.
Scratch = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.float64],
]


@numba.njit(cache=True)
def _scratch(actor: Any, s_idx: NDArray[np.int64], a_idx: NDArray[np.int64], n_a: int) -> Scratch:
    """The scratch arrays of :func:`_greedy_action` for this actor."""
    _, _, count, _, _, k = actor
    kk = k if k < count else count
    xq = np.empty(s_idx.shape[0])
    return (
        xq,
        np.empty(a_idx.shape[0]),
        np.empty((a_idx.shape[0], xq.shape[0])),
        np.empty(kk, np.int64),
        np.empty(kk),
        np.empty(n_a),
    )


@numba.njit(cache=True)
def _greedy_action(
    actor: Any,
    s: NDArray[np.float64],
    s_idx: NDArray[np.int64],
    a_idx: NDArray[np.int64],
    template: NDArray[np.float64],
    scratch: Scratch,
) -> bool:
    """pi(s) as :meth:`MLACAgent.greedy_action`, into the scratch's action; False where the
    query is rejected."""
    samples, index, count, fmap, settings, _ = actor
    xq, value, jac, idx, dist, a = scratch
    for i in range(s_idx.shape[0]):
        xq[i] = s[s_idx[i]]
    if knn_fit(samples, index, count, fmap, settings, xq, value, jac, idx, dist) < 0:
        return False
    a[:] = template
    for j in range(a_idx.shape[0]):
        a[a_idx[j]] = value[j]
    return True


@numba.njit(cache=True)
def _fly_one(
    actor: Any,
    policy: Any,
    plant: Any,
    s0: NDArray[np.float64],
    states: NDArray[np.float64],
) -> tuple[float, int, bool, int]:
    """One flight from ``s0``: (return, steps, out of bounds, status); states into ``states``."""
    s_idx, a_idx, template, s_desired, ws, wa, extra_step = policy
    kind, tp, euler, horizon = plant
    scratch = _scratch(actor, s_idx, a_idx, template.shape[0])
    a = scratch[5]
    s = s0.copy()
    states[0] = s
    total, t = 0.0, 0
    while True:
        if not _greedy_action(actor, s, s_idx, a_idx, template, scratch):
            return total, t, False, _REJECTED
        s_next = plant_step(kind, s, a, tp, euler)
        if s_next.shape[0] == 0:
            return total, t, False, _REJECTED
        total += quadratic_reward_kernel(s, a, s_desired, ws, wa)
        t += 1
        states[t] = s_next
        if out_of_bounds(kind, s_next):
            if extra_step:
                if not _greedy_action(actor, s_next, s_idx, a_idx, template, scratch):
                    return total, t, True, _REJECTED
                total += quadratic_reward_kernel(s_next, a, s_desired, ws, wa)
            return total, t, True, _DONE
        if t >= horizon:
            return total, t, False, _DONE
        s = s_next


@numba.njit(cache=True)
def _fly_all(
    actor: Any,
    policy: Any,
    plant: Any,
    starts: NDArray[np.float64],
    returns: NDArray[np.float64],
    steps: NDArray[np.int64],
    crashed: NDArray[np.bool_],
    states: NDArray[np.float64],
) -> int:
    """Every start's flight into the output arrays; the first rejection stops them."""
    for i in range(starts.shape[0]):
        returns[i], steps[i], crashed[i], status = _fly_one(
            actor, policy, plant, starts[i], states[i]
        )
        if status != _DONE:
            return status
    return _DONE


def _reset_starts(env: gym.Env[Any, Any], starts: NDArray[np.float64]) -> NDArray[np.float64]:
    """The states the env starts from at ``starts`` (its ``reset`` may normalise them: the
    pendulum wraps the angle, the 3D quadrotor normalises a quaternion)."""
    return np.array([env.reset(options={"state": s})[0] for s in starts], dtype=np.float64)


def _greedy_owner(policy: Policy, reward: Reward | None) -> Any:
    """The MLAC agent whose ``greedy_action`` ``policy`` is, summed with its own rho through
    ``reward`` over a quadratic task reward; None otherwise."""
    owner = getattr(policy, "__self__", None)
    if owner is None or reward is None:
        return None
    needed = ("greedy_action", "greedy_action_template", "actor", "reward", "task")
    if not all(hasattr(owner, name) for name in needed):
        return None
    if policy != owner.greedy_action or reward != owner.reward:
        return None
    if type(getattr(owner.task, "reward_function", None)) is not QuadraticReward:
        return None  # a subclass may sum otherwise than the kernel
    if len(owner.actor) < owner.actor.k:
        return None  # the constant policy of an actor short of k samples: the Python loop
    return owner


def compiled_flights(
    env: gym.Env[Any, Any],
    policy: Policy,
    starts: NDArray[np.float64],
    reward: Reward | None,
    transition: Transition | None,
    record_states: bool,
) -> Flights | None:
    """The greedy flights of :func:`~flexhdp.held_out.fly_from_starts`, compiled, where they
    can be: ``(returns, steps, out_of_bounds, states or None)``; None where the Python loop
    must fly them (the arguments are those of ``fly_from_starts``, ``starts`` an (M, n_s)
    float64 array)."""
    plant = compiled_plant(env)
    owner = _greedy_owner(policy, reward)
    if plant is None or owner is None or starts.shape[0] == 0:
        return None
    rho: QuadraticReward = owner.task.reward_function
    actor = (*owner.actor.query_records(), owner.actor.k)
    active = (owner.state_indices, owner.action_indices, owner.greedy_action_template)
    weights = (rho.s_desired, rho.Ws, rho.Wa, transition is not None)
    s0 = _reset_starts(env, starts)
    m, horizon = s0.shape[0], plant[3]
    returns, steps, crashed = np.empty(m), np.empty(m, dtype=np.int64), np.zeros(m, dtype=bool)
    states = np.empty((m, horizon + 1, s0.shape[1]))
    status = _fly_all(actor, (*active, *weights), plant, s0, returns, steps, crashed, states)
    if status != _DONE:
        return None
    kept = tuple(states[i, : steps[i] + 1].copy() for i in range(m)) if record_states else None
    return returns, steps, crashed, kept
