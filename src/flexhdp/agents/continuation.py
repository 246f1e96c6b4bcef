"""A trial continued from its state: more episodes of a :class:`~flexhdp.trial_state.TrialState`.

The state comes from :func:`~flexhdp.trial_state.start_trial` or from a saved agent
(:func:`flexhdp.agents.load_trial`); the episodes run through the same
:func:`~flexhdp.trial_state.next_episodes` as :func:`flexhdp.training.run_trial`'s, so a trial
run in parts gives the numbers of the uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from flexhdp.mlac.agent import MLACAgent
from flexhdp.results.trial_result import TrialResult
from flexhdp.training import train
from flexhdp.trial_state import TrialState, next_episodes

__all__ = ["continue_trial"]


def continue_trial(
    state: TrialState,
    until: int | None = None,
    *,
    record_episodes: Iterable[int] | None = None,
    after_episode: Callable[[int, MLACAgent], None] | None = None,
) -> TrialResult:
    """Run the episodes ``state.episodes_done + 1 .. until`` (default and at least: the budget).

    ``record_episodes``: 1-based episodes to record (default ``state.config.record_episodes``);
    ``after_episode(episode, agent)`` after each episode, with the agent that trained in it.
    """
    with next_episodes(
        state, until, record_episodes=record_episodes, after_episode=after_episode
    ) as arguments:
        return train(**arguments)
