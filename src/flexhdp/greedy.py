"""Greedy evaluation: the return of the unperturbed policy, with learning off.

The paper's learning curves (its Fig. 6-7) are training returns: each episode's sum of
rho(s_t, a_t) while the agent explores and learns. The exploration displaces the trajectory, and
the policy changes during the episode, so a training return measures the learner rather than the
policy it holds. The greedy return measures the policy: one rollout from s0 of the deterministic
policy, with nothing learned or changed (for MLAC, :meth:`flexhdp.mlac.MLACAgent.greedy_action`:
no insertion, age reset or trace change), summed like a training return:

- the reward is the task's rho(s_t, a_t) on the policy action;
- an episode that leaves the state bounds counts one more step at the out-of-bounds state when
  the task has pure dynamics, as training does (:func:`flexhdp.training.train`);
- the rollout runs on its own environment instance, reset with the same seed every time, so it
  starts from the same s0 each time and draws nothing from the training's random streams.

An agent without learning (a baseline, a fixed controller) is evaluated the same way through its
policy function, which makes the greedy returns of different agents comparable. On an
environment without the task's rho (a plain Gymnasium env), ``reward=None`` sums the rewards
the environment returns, which on flexhdp's environments are the same numbers.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from flexhdp._types import Policy, Reward, Transition

__all__ = ["evaluation_episodes", "greedy_return"]


def evaluation_episodes(episodes: int, interval: int) -> frozenset[int]:
    """The 1-based episodes after which a greedy return is measured.

    Every ``interval``-th episode and the last one (so a trial always ends with one); none when
    ``interval`` is 0.
    """
    if interval == 0:
        return frozenset()
    return frozenset({*range(interval, episodes + 1, interval), episodes})


def greedy_return(
    env: gym.Env[Any, Any],
    policy: Policy,
    reward: Reward | None,
    transition: Transition | None,
    seed: int,
) -> float:
    """The return of one rollout of ``policy`` on ``env`` from ``env.reset(seed=seed)``.

    Parameters
    ----------
    env : gymnasium.Env
        A separate instance of the training environment (its own random stream).
    policy : callable
        ``policy(s) -> a`` over the full state and action vectors; it must change nothing.
    reward : callable or None
        ``reward(s, a) -> float``, the task's rho; None: the reward ``env.step`` returns.
    transition : callable or None
        ``transition(s, a) -> s'``, the pure dynamics; with them (and ``reward``) the
        out-of-bounds state's step is counted, as in training.
    seed : int
        Seed of the reset, the same in every evaluation of a trial.

    Returns
    -------
    float
        Sum of rho(s_t, pi(s_t)) over the visited steps.
    """
    s_t, _ = env.reset(seed=seed)
    s_t = np.asarray(s_t, dtype=np.float64)
    total = 0.0
    while True:
        a_t = policy(s_t)
        s_tp1, r_tp1, terminated, truncated, _ = env.step(a_t)
        total += reward(s_t, a_t) if reward is not None else float(r_tp1)
        if terminated:
            if transition is not None and reward is not None:
                s_end = np.asarray(s_tp1, dtype=np.float64)
                total += reward(s_end, policy(s_end))
            return total
        if truncated:
            return total
        s_t = np.asarray(s_tp1, dtype=np.float64)
