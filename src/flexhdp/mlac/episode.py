"""One episode of an MLAC agent on a Gymnasium environment: Algorithm 1 l.11-29.

:func:`run_episode` runs the steps from a reset state until the environment terminates or
truncates: :meth:`~flexhdp.mlac.agent.MLACAgent.act`, ``explore``, the env's step and
:meth:`~flexhdp.mlac.agent.MLACAgent.learn`, and on termination the step from the
out-of-bounds state (:meth:`~flexhdp.mlac.agent.MLACAgent.terminal_step`). What happens between
episodes (the curriculum, the purge, the evaluations) is :func:`flexhdp.training.train`'s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.compiled_episode import compiled_episode

__all__ = ["Episode", "run_episode"]


@dataclass(frozen=True, slots=True)
class Episode:
    """What one episode gives: its return and steps, the evidence an automatic curriculum
    reads (each step's TD error and state; empty unless it records steps) and the trajectory
    (None unless the episode is recorded)."""

    episode_return: float
    steps: int
    td_errors: NDArray[np.float64]
    states: NDArray[np.float64]
    trajectory: dict[str, NDArray[np.float64]] | None


class _Trajectory:
    """The visited states, executed and policy actions of a recorded episode."""

    def __init__(self, s_0: NDArray[np.float64]) -> None:
        self.visited: list[NDArray[np.float64]] = [s_0]
        self.executed: list[NDArray[np.float64]] = []
        self.policy: list[NDArray[np.float64]] = []

    def add(
        self, s_next: NDArray[np.float64], a_exec: NDArray[np.float64], a_t: NDArray[np.float64]
    ) -> None:
        self.visited.append(s_next)
        self.executed.append(a_exec)
        self.policy.append(a_t)

    def arrays(self) -> dict[str, NDArray[np.float64]]:
        return {
            "states": np.array(self.visited),
            "actions": np.array(self.executed),
            "policy_actions": np.array(self.policy),
        }


def run_episode(
    agent: MLACAgent, env: gym.Env[Any, Any], s_0: Any, keep: bool, observe: bool
) -> Episode:
    """Algorithm 1 l.11-29 from ``s_0``: the steps until the env terminates or truncates (one
    compiled call where :func:`~flexhdp.mlac.compiled_episode.compiled_episode` can run them,
    with the same numbers)."""
    s_t = np.asarray(s_0, dtype=np.float64)
    if not keep:
        run = compiled_episode(agent, env, s_t, observe)
        if run is not None:
            return Episode(*run, None)
    trace = _Trajectory(s_t) if keep else None
    seen, deltas = [], []
    episode_return = 0.0
    t = 0
    while True:
        step = agent.act(s_t)  # l.12: a_t = pi(s_t)
        a_exec = agent.explore(step.action, t)  # l.27: perturb every j-th step
        s_tp1, _, terminated, truncated, _ = env.step(a_exec)  # l.28: transition
        s_tp1 = np.asarray(s_tp1, dtype=np.float64)
        # l.13-26: TD error, critic, plant model and actor updates, ageing, trace decay
        episode_return += agent.learn(step, a_exec, s_tp1)
        if observe:
            seen.append(s_t)
            deltas.append(agent.td_error)
        t += 1
        if trace is not None:
            trace.add(s_tp1, a_exec, step.action)
        if terminated:
            # The original code learns from the out-of-bounds state too and counts its reward
            # before it ends the episode (spec 4.13); that step needs the pure dynamics.
            if agent.task.transition is not None:
                episode_return += _terminal_step(agent, s_tp1, trace)
                t += 1
            break
        if truncated:
            break
        s_t = s_tp1
    trajectory = None if trace is None else trace.arrays()
    return Episode(episode_return, t, np.array(deltas), np.array(seen), trajectory)


def _terminal_step(
    agent: MLACAgent, s_end: NDArray[np.float64], trace: _Trajectory | None
) -> float:
    """The reward of the step from the out-of-bounds state ``s_end`` (spec 4.13), learned from
    with the pure dynamics (:meth:`MLACAgent.terminal_step`)."""
    end = agent.terminal_step(s_end)
    if trace is not None:
        trace.add(end.next_state, end.action, end.action)
    return end.reward
