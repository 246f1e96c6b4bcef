"""The SB3 callback that turns a baseline's training into a trial's per-episode record.

Imported only when a baseline trains (:func:`flexhdp.baselines.train_baseline`): its base
class comes from Stable-Baselines3, the optional ``[baselines]`` extra.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Collection

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback

from flexhdp.baselines.wrappers import BaselineEnv

__all__ = ["EpisodeLog"]


class EpisodeLog(BaseCallback):
    """Per episode: training return and steps (from the Monitor), greedy return, wall time.

    SB3 calls :meth:`_on_step` after every env step, before the algorithm learns from it. At
    the step that ends an episode the policy is the one SB3 would hand back had training
    stopped there (``StopTrainingOnMaxEpisodes`` stops at exactly that point), and that policy
    is the one the greedy evaluation measures. The evaluation runs on its own env and calls
    only ``predict(..., deterministic=True)``, which draws no random numbers, so the training is
    the same with or without it.

    Parameters
    ----------
    wrapped : BaselineEnv
        The training env's wrappers (the Monitor's returns, the recorder's flights).
    episodes : int
        Episodes of the trial.
    evaluate : collection of int
        1-based episodes after which ``greedy`` is called.
    greedy : callable
        ``greedy() -> float``, the greedy return of the model as it stands.
    record : collection of int
        1-based episodes whose flights are kept.
    held_out : (due, fly), optional
        The held-out evaluation: ``due(episode) -> bool`` and ``fly(episode)``, which flies
        the model as it stands from the held-out starts (like ``greedy``, it only predicts).
    """

    def __init__(
        self,
        wrapped: BaselineEnv,
        episodes: int,
        evaluate: Collection[int],
        greedy: Callable[[], float],
        record: Collection[int],
        *,
        held_out: tuple[Callable[[int], bool], Callable[[int], None]] | None = None,
    ) -> None:
        super().__init__(verbose=0)
        self.wrapped = wrapped
        self.evaluate = frozenset(evaluate)
        self.record = frozenset(record)
        self.greedy = greedy
        self.held_out = held_out
        self.returns = np.zeros(episodes)
        self.steps = np.zeros(episodes, dtype=np.int64)
        self.wall_time = np.zeros(episodes)
        self.greedy_returns = np.full(episodes, np.nan)
        self.trajectories: dict[int, dict[str, NDArray[np.float64]]] = {}
        self.done = 0
        self._policy_actions: list[NDArray[np.float64]] = []
        self._policy: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None
        self._clock = 0.0

    def _on_training_start(self) -> None:
        self._policy = self.wrapped.policy(self.model)
        self._clock = time.perf_counter()

    def _on_step(self) -> bool:
        episode = self.done + 1
        if episode > len(self.returns):  # pragma: no cover - StopTrainingOnMaxEpisodes stops first
            return False
        if episode in self.record:
            # The deterministic action at the state this step acted on, under the policy that
            # chose the executed action (nothing has been learned from the step yet).
            assert self._policy is not None
            self._policy_actions.append(self._policy(self._state_before_step()))
        if not bool(self.locals["dones"][0]):
            return True
        i = episode - 1
        self.returns[i] = self.wrapped.monitor.get_episode_rewards()[-1]
        self.steps[i] = self.wrapped.monitor.get_episode_lengths()[-1]
        if episode in self.evaluate:
            self.greedy_returns[i] = self.greedy()
        if self.held_out is not None and self.held_out[0](episode):
            self.held_out[1](episode)
        if episode in self.record:
            flight = self.wrapped.recorder.last_episode
            self.trajectories[episode] = {
                "states": flight["states"],
                "actions": flight["actions"],
                "policy_actions": np.array(self._policy_actions),
            }
            self._policy_actions = []
        self.done = episode
        now = time.perf_counter()
        self.wall_time[i] = now - self._clock
        self._clock = now
        return True

    def _state_before_step(self) -> NDArray[np.float64]:
        """The raw state the step that just ran acted on (kept across the env's auto-reset)."""
        state = self.wrapped.recorder.acted_on
        assert state is not None
        return state
