"""What the training loop asks of a curriculum, declared once: :class:`CurriculumProtocol`.

:func:`flexhdp.training.train` runs the episodes of a trial with one curriculum; the scripted
phases (:class:`~flexhdp.mlac.curriculum.Curriculum`) and the automatic curriculum
(:class:`~flexhdp.mlac.auto_curriculum.AutoCurriculum`) both implement this protocol, and
nothing else of either is read outside its module. Before each episode ``begin_episode`` returns
an :class:`EpisodePlan`: the agent that trains in it (an automatic curriculum may go on with a
copy: a try, or a revert), the :class:`~flexhdp.mlac.settings.EpisodeSettings` it runs with and
the phase it counts in. After the episode ``end_episode`` gets its return and, where
``records_steps``, every step's TD error and state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.decision import Decision
from flexhdp.mlac.settings import EpisodeSettings
from flexhdp.mlac.task import TaskSpec

__all__ = ["CurriculumProtocol", "EpisodePlan"]


@dataclass(frozen=True, slots=True)
class EpisodePlan:
    """One episode as the curriculum plans it.

    Attributes
    ----------
    agent : MLACAgent
        The agent that trains in the episode (the one passed in, or a copy of it).
    settings : EpisodeSettings
        Its hold and exploration in the episode (``agent.begin_episode(plan.settings)``).
    phase : int
        The phase the episode counts in (1: the initial variables), the trial's ``phase`` curve.
    """

    agent: MLACAgent
    settings: EpisodeSettings
    phase: int


class CurriculumProtocol(Protocol):
    """A curriculum, as :func:`flexhdp.training.train` and a trial's construction use it."""

    @property
    def task(self) -> TaskSpec:
        """The task whose variables the curriculum changes (an agent's must be the same)."""

    @property
    def states(self) -> tuple[str, ...]:
        """The active states in the first episode (what the agent is built over)."""

    @property
    def actions(self) -> tuple[str, ...]:
        """The active actions in the first episode."""

    @property
    def records_steps(self) -> bool:
        """Whether :meth:`end_episode` needs every step's TD error and state."""

    @property
    def decisions(self) -> tuple[Decision, ...]:
        """Every decision so far (none for scripted phases)."""

    def begin_episode(
        self, agent: MLACAgent, episode: int, rng: np.random.Generator, remaining: int
    ) -> EpisodePlan:
        """Change the agent as due before 1-based ``episode`` (phases, expansions, purges, drawing
        from ``rng``), with ``remaining`` episodes left in the trial, this one included."""

    def end_episode(
        self,
        episode: int,
        episode_return: float,
        td_errors: NDArray[np.float64],
        states: NDArray[np.float64],
    ) -> None:
        """The episode's return and, where :attr:`records_steps`, its steps' TD errors and full
        states (empty arrays otherwise)."""
