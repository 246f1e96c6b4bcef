"""A trial's held-out curves: what the held-out evaluation measured after each episode.

MLAC's training loop and the SB3 baselines' callback both keep one :class:`HeldOutLog`: they
ask it whether an episode is due (:meth:`HeldOutLog.due`) and hand it the greedy policy
(:meth:`HeldOutLog.measure`), which it flies from the held-out starts on its own env. The
flights read nothing from the training's random streams and change nothing the training
sees, so a trial's training numbers are the same with or without them. The time they take is
kept per episode, to state the evaluation's share of a trial's CPU time.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexhdp.held_out.flights import Policy, Reward, StartFlights, Transition, fly_from_starts

__all__ = ["HeldOutLog"]


class HeldOutLog:
    """Per-episode held-out measurements of one trial (NaN after the episodes not evaluated).

    Parameters
    ----------
    env : gymnasium.Env or None
        An env of its own for the flights (reset from each start); None for a log that
        measures nothing (:meth:`disabled`).
    starts : ndarray, shape (M, n_s)
    episodes : int
        Episodes of the trial.
    due : collection of int
        1-based episodes after which the starts are flown
        (:func:`flexhdp.greedy.evaluation_episodes`).

    Attributes
    ----------
    mean, worst, out_of_bounds, time : ndarray, shape (episodes,)
        Held-out mean, worst start's return, share of flights out of bounds, and the seconds
        the flights took.
    last : StartFlights or None
        The flights of the last evaluated episode (the final policy's, at the end); those of
        the last due episode keep their states, for the figures.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any] | None,
        starts: NDArray[np.float64],
        episodes: int,
        due: frozenset[int] | set[int],
    ) -> None:
        self.env, self.starts, self._due = env, starts, frozenset(due)
        self.mean = np.full(episodes, np.nan)
        self.worst = np.full(episodes, np.nan)
        self.out_of_bounds = np.full(episodes, np.nan)
        self.time = np.zeros(episodes)
        self.last: StartFlights | None = None
        self._final = max(self._due, default=0)

    @classmethod
    def disabled(cls, episodes: int) -> HeldOutLog:
        """A log that measures nothing (no ``[evaluation]`` table): its fields are the
        defaults of a trial without a held-out evaluation."""
        return cls(None, np.empty((0, 0)), episodes, frozenset())

    def after_episode(
        self,
        episode: int,
        policy: Policy,
        reward: Reward | None = None,
        transition: Transition | None = None,
    ) -> None:
        """:meth:`measure` after ``episode`` if it is due; nothing otherwise."""
        if self.due(episode):
            self.measure(episode, policy, reward, transition)

    def close(self) -> None:
        """Close the flights' env."""
        if self.env is not None:
            self.env.close()

    def due(self, episode: int) -> bool:
        """Whether the starts are flown after 1-based ``episode``."""
        return episode in self._due

    def measure(
        self,
        episode: int,
        policy: Policy,
        reward: Reward | None = None,
        transition: Transition | None = None,
    ) -> StartFlights:
        """Fly ``policy`` from the starts after ``episode`` and record the numbers."""
        assert self.env is not None, "a disabled log has no due episode"
        started = time.perf_counter()
        flights = fly_from_starts(
            self.env,
            policy,
            self.starts,
            reward=reward,
            transition=transition,
            record_states=episode == self._final,
        )
        i = episode - 1
        self.mean[i], self.worst[i] = flights.mean, flights.worst
        self.out_of_bounds[i] = flights.out_of_bounds_share
        self.time[i] = time.perf_counter() - started
        self.last = flights
        return flights

    def fields(self) -> dict[str, Any]:
        """The :class:`flexhdp.results.TrialResult` fields of the log."""
        last = self.last
        return {
            "held_out_mean": self.mean,
            "held_out_worst": self.worst,
            "held_out_out_of_bounds": self.out_of_bounds,
            "evaluation_time": self.time,
            "held_out_returns": np.empty(0) if last is None else last.returns,
            "held_out_crashes": np.empty(0, dtype=bool) if last is None else last.out_of_bounds,
            "held_out_starts": np.empty((0, 0)) if last is None else np.array(last.starts),
            "held_out_flights": _padded(last),
        }


def _padded(flights: StartFlights | None) -> NDArray[np.float64]:
    """The flights' states as one (M, T + 1, n_s) array, NaN after a flight that ended early."""
    if flights is None or flights.states is None:
        return np.empty((0, 0, 0))
    longest = max(s.shape[0] for s in flights.states)
    out = np.full((len(flights.states), longest, flights.starts.shape[1]), np.nan)
    for i, states in enumerate(flights.states):
        out[i, : states.shape[0]] = states
    return out
