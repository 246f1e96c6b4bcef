"""What an agent is told between steps, each as one frozen record.

:class:`EpisodeSettings` is what holds for one episode: whether the policy is held (Section
IV.B) and the exploration of Section V.D (every j-th step perturbed by a fraction of the
action limits). A curriculum's episode plan carries it, and
:meth:`MLACAgent.begin_episode <flexhdp.mlac.agent.MLACAgent.begin_episode>` takes it in one
call; :func:`scheduled_fraction` is the one place where an exploration schedule
(``agent.exploration_decay`` or ``agent.exploration_final_fraction``) turns the episode's
fraction into the one it runs with, and :func:`scheduled_learning_scale` the one place where
``agent.learning_final_scale`` anneals the learning rates. :class:`MemorySettings` is what a
phase changes in the memories (k, capacities and insertion tolerances, the plant model's being
eps_pm), given to :meth:`MLACAgent.set_memories <flexhdp.mlac.agent.MLACAgent.set_memories>`.
Nothing outside the agent sets its attributes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType

from flexhdp._validation import check_bool, check_int, check_real, fail
from flexhdp.config import MEMORY_NAMES, AgentConfig, CurriculumConfig

__all__ = ["EpisodeSettings", "MemorySettings", "scheduled_fraction", "scheduled_learning_scale"]

_OWNER = "EpisodeSettings"


def _schema_interval() -> int:
    """The first phase's exploration interval when a configuration leaves it out: the schema's
    default, read from the schema so that it is written down once."""
    default = {f.name: f.default for f in fields(CurriculumConfig)}["exploration_interval"]
    assert isinstance(default, int)
    return default


@dataclass(frozen=True, slots=True)
class EpisodeSettings:
    """The settings of one episode.

    Parameters
    ----------
    exploration_interval : int
        j: the steps t > 0 with t mod j == 0 are perturbed (>= 1).
    exploration_fraction : float
        The perturbation's standard deviation as a fraction of each action's half range (>= 0).
    hold : bool, default False
        Hold the policy (after an expansion, Section IV.B): what it freezes is
        ``agent.hold_freezes`` ("actor_critic": only the plant model learns; "actor": the critic
        learns on).
    imagine : bool, default True
        Whether the steps imagine transitions (with ``[agent.imagination]``: False before its
        ``start_episode``); without the table nothing is imagined either way.
    learning_scale : float, default 1.0
        What the actor's and critic's rates and the actor's step limit are multiplied by in
        this episode, in (0, 1] (``agent.learning_final_scale``'s annealing; 1: the
        configuration's own).
    """

    exploration_interval: int
    exploration_fraction: float
    hold: bool = False
    imagine: bool = True
    learning_scale: float = 1.0

    def __post_init__(self) -> None:
        check_int(self.exploration_interval, "exploration_interval", _OWNER, low=1)
        check_real(self.exploration_fraction, "exploration_fraction", _OWNER, low=0.0)
        check_bool(self.hold, "hold", _OWNER)
        check_bool(self.imagine, "imagine", _OWNER)
        check_real(
            self.learning_scale, "learning_scale", _OWNER, low=0.0, high=1.0, low_inclusive=False
        )

    @classmethod
    def of(
        cls,
        config: AgentConfig,
        *,
        exploration_interval: int | None = None,
        exploration_fraction: float | None = None,
        hold: bool = False,
        episode: int | None = None,
        episodes: int | None = None,
    ) -> EpisodeSettings:
        """Settings from ``config`` where an argument is None: its exploration fraction, and
        the exploration interval of a curriculum that leaves it out.

        With the 1-based ``episode`` of ``episodes`` (a curriculum's plan gives both), the
        fraction follows the configuration's exploration schedule (:func:`scheduled_fraction`)
        and the episode imagines from ``[agent.imagination] start_episode`` on.
        """
        fraction = exploration_fraction
        if fraction is None:
            fraction = config.exploration_fraction
        imagine = True
        learning_scale = 1.0
        if episode is not None:
            fraction = scheduled_fraction(config, fraction, episode, episodes or episode)
            imagine = config.imagination is None or episode >= config.imagination.start_episode
            learning_scale = scheduled_learning_scale(config, episode, episodes or episode)
        return cls(
            exploration_interval=_schema_interval()
            if exploration_interval is None
            else exploration_interval,
            exploration_fraction=fraction,
            hold=hold,
            imagine=imagine,
            learning_scale=learning_scale,
        )


def scheduled_fraction(config: AgentConfig, fraction: float, episode: int, episodes: int) -> float:
    """The exploration fraction of 1-based ``episode`` of ``episodes`` under the schedule of
    ``config``, from the episode's own ``fraction`` (the agent's, or its phase's).

    ``exploration_decay`` d: ``fraction * d ** (episode - 1)`` (exponential). Or
    ``exploration_final_fraction`` f: linear from ``fraction`` at episode 1 to f at the last
    (a one-episode run explores with f). Neither: ``fraction`` itself, unchanged.
    """
    check_int(episode, "episode", "scheduled_fraction", low=1)
    check_int(episodes, "episodes", "scheduled_fraction", low=episode)
    if config.exploration_decay is not None:
        return fraction * config.exploration_decay ** (episode - 1)
    final = config.exploration_final_fraction
    if final is None:
        return fraction
    return _linear(fraction, final, episode, episodes)


def scheduled_learning_scale(config: AgentConfig, episode: int, episodes: int) -> float:
    """The learning rates' scale in 1-based ``episode`` of ``episodes``: linear from 1 at the
    first episode to ``config.learning_final_scale`` at the last (a one-episode run learns at the
    final scale); 1 throughout without it.
    """
    check_int(episode, "episode", "scheduled_learning_scale", low=1)
    check_int(episodes, "episodes", "scheduled_learning_scale", low=episode)
    final = config.learning_final_scale
    if final is None:
        return 1.0
    return _linear(1.0, final, episode, episodes)


def _linear(first: float, final: float, episode: int, episodes: int) -> float:
    """From ``first`` at episode 1 to ``final`` at the last, linearly (``final`` in a one-episode
    run); exact at both ends."""
    progress = 1.0 if episodes == 1 else (episode - 1) / (episodes - 1)
    return (1.0 - progress) * first + progress * final


def _frozen(values: Mapping[str, object], param: str) -> Mapping[str, object]:
    unknown = sorted(set(values) - set(MEMORY_NAMES))
    if unknown:
        fail(param, "MemorySettings", f"a mapping over {', '.join(MEMORY_NAMES)}", dict(values))
    return MappingProxyType(dict(values))


@dataclass(frozen=True)
class MemorySettings:
    """k, capacity and insertion tolerance per memory, each only for the memories named.

    Keys are ``"actor"``, ``"critic"``, ``"model"``. The model's tolerance is eps_pm, the
    squared prediction error above which the plant model takes a sample (spec mlac_llr.md 3.2);
    the actor's and critic's are the LLR's own insertion tolerances. The agent applies k, then
    the capacities, then the tolerances (a phase's order, spec 5.3 a).
    """

    k: Mapping[str, int] = field(default_factory=dict)
    capacity: Mapping[str, int] = field(default_factory=dict)
    tolerance: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("k", "capacity", "tolerance"):
            object.__setattr__(self, name, _frozen(getattr(self, name), name))
