"""Greedy flights from many starts: one policy flown from each held-out start, learning off.

:func:`fly_from_starts` is the held-out counterpart of :func:`flexhdp.greedy.greedy_return`
and sums each flight exactly as it does (the task's rho on the policy action; one more step at
the out-of-bounds state where the task has pure dynamics), so a held-out return from s0 is the
greedy return. Everything that judges a policy on the held-out starts (a trial, the SB3
baselines' callback, the references, ``flexhdp fly``) goes through this one function, and it
alone decides how they are flown: the MLAC agent's greedy policy on flexhdp's 2D quadrotor by
the compiled flight of :mod:`flexhdp.held_out.compiled` (the same numbers), every other policy
and env by the Python loop here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexhdp._types import Policy, Reward, Transition
from flexhdp._validation import check_array, check_instance
from flexhdp.held_out.compiled import compiled_flights

__all__ = ["StartFlights", "fly_from_starts"]


_OWNER = "fly_from_starts"


@dataclass(frozen=True, eq=False)
class StartFlights:
    """One policy's greedy flights from M starts.

    Attributes
    ----------
    starts : ndarray, shape (M, n_s)
        The start states flown from.
    returns : ndarray, shape (M,)
        Each flight's return, summed as :func:`flexhdp.greedy.greedy_return` sums it.
    steps : ndarray of int, shape (M,)
        Steps flown (the episode length unless the flight left the bounds).
    out_of_bounds : ndarray of bool, shape (M,)
        Whether the flight ended in the env's termination (left the bounds, a crash).
    states : tuple of ndarray or None
        Each flight's states (steps + 1, n_s) when asked for (``record_states=True``).
    """

    starts: NDArray[np.float64]
    returns: NDArray[np.float64]
    steps: NDArray[np.int64]
    out_of_bounds: NDArray[np.bool_]
    states: tuple[NDArray[np.float64], ...] | None = None

    @property
    def mean(self) -> float:
        """The held-out mean: the mean return over the starts."""
        return float(np.mean(self.returns))

    @property
    def worst(self) -> float:
        """The worst start's return."""
        return float(np.min(self.returns))

    @property
    def out_of_bounds_share(self) -> float:
        """The share of flights that left the bounds, in [0, 1]."""
        return float(np.mean(self.out_of_bounds))

    @property
    def crashed(self) -> bool:
        """Whether any flight left the bounds."""
        return bool(np.any(self.out_of_bounds))


def _fly(
    env: gym.Env[Any, Any],
    policy: Policy,
    start: NDArray[np.float64],
    reward: Reward | None,
    transition: Transition | None,
    keep: list[NDArray[np.float64]] | None,
) -> tuple[float, int, bool]:
    """One flight from ``start``: (return, steps, out of bounds); states appended to ``keep``."""
    s_t, _ = env.reset(options={"state": start})
    s_t = np.asarray(s_t, dtype=np.float64)
    if keep is not None:
        keep.append(s_t)
    total, t = 0.0, 0
    while True:
        a_t = policy(s_t)
        s_tp1, r_tp1, terminated, truncated, _ = env.step(a_t)
        total += reward(s_t, a_t) if reward is not None else float(r_tp1)
        t += 1
        s_tp1 = np.asarray(s_tp1, dtype=np.float64)
        if keep is not None:
            keep.append(s_tp1)
        if terminated:
            if transition is not None and reward is not None:
                # counted as in training and in greedy_return: the step at the out-of-bounds state
                total += reward(s_tp1, policy(s_tp1))
            return total, t, True
        if truncated:
            return total, t, False
        s_t = s_tp1


def fly_from_starts(
    env: gym.Env[Any, Any],
    policy: Policy,
    starts: ArrayLike,
    *,
    reward: Reward | None = None,
    transition: Transition | None = None,
    record_states: bool = False,
) -> StartFlights:
    """Fly ``policy`` greedily on ``env`` from each of ``starts``.

    Parameters
    ----------
    env : gymnasium.Env
        An env whose ``reset(options={"state": s})`` starts from ``s`` (flexhdp's do); a
        separate instance from any training env, as it is reset for every start.
    policy : callable
        ``policy(s) -> a`` over the full state and action vectors; it must change nothing
        (e.g. :meth:`flexhdp.mlac.MLACAgent.greedy_action`).
    starts : array_like, shape (M, n_s)
        The starts, e.g. :func:`flexhdp.held_out.held_out_starts`.
    reward : callable, optional
        ``reward(s, a) -> float``, the task's rho; None: the reward ``env.step`` returns.
    transition : callable, optional
        ``transition(s, a) -> s'``; with it (and ``reward``) the out-of-bounds step counts.
    record_states : bool
        Keep each flight's states (for figures).

    Returns
    -------
    StartFlights
    """
    check_instance(env, "env", _OWNER, gym.Env)
    arr = np.array(check_array(starts, "starts", _OWNER, (-1, -1)), dtype=np.float64)
    compiled = compiled_flights(env, policy, arr, reward, transition, record_states)
    if compiled is not None:
        returns, steps, crashed, states = compiled
        return StartFlights(
            starts=arr, returns=returns, steps=steps, out_of_bounds=crashed, states=states
        )
    m = arr.shape[0]
    returns = np.empty(m)
    steps = np.empty(m, dtype=np.int64)
    crashed = np.zeros(m, dtype=bool)
    kept: list[NDArray[np.float64]] = []
    for i in range(m):
        keep: list[NDArray[np.float64]] | None = [] if record_states else None
        returns[i], steps[i], crashed[i] = _fly(env, policy, arr[i], reward, transition, keep)
        if keep is not None:
            kept.append(np.array(keep))
    return StartFlights(
        starts=arr,
        returns=returns,
        steps=steps,
        out_of_bounds=crashed,
        states=tuple(kept) if record_states else None,
    )
