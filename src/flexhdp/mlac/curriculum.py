"""The flexible curriculum: phases that change the agent's variable set between episodes.

Paper Section IV (state and action space expansion of the LLR memories), Section IV.B (positions
come with their rates; the plant model is emptied because its samples are ground truth; a hold
lets the plant model recover before the actor learns again) and Section V.C (the FFA schedule).
A phase is data (:class:`flexhdp.config.PhaseConfig`); applying it before its first episode runs,
in the order of the original code (spec mlac_llr.md section 5.3):

a. set k, capacities and tolerances of the phase;
b. for each change in order: set its capacities, add or remove the variable in all three
   memories (emptying the plant model, or keeping its samples by ``model_on_expansion``,
   :mod:`flexhdp.mlac.model_expansion`), purge all memories;
c. clear the critic's traces (the insertion thresholds follow n_inputs inside the LLR).

From its start episode on, the phase's exploration interval j holds, and the first
``hold_episodes`` episodes of the phase are run with the policy held.

The rules that need the environment (every variable exists, positions come with their rates)
are checked once, when a :class:`Curriculum` is built for its task; the rest when the
configuration is built.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import fail
from flexhdp.config import CurriculumConfig, PhaseConfig, VariableChange
from flexhdp.config.curriculum import track_change
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum_protocol import EpisodePlan
from flexhdp.mlac.decision import Decision
from flexhdp.mlac.settings import EpisodeSettings, MemorySettings
from flexhdp.mlac.task import TaskSpec

__all__ = ["Curriculum", "apply_change", "apply_phase", "check_names"]


class Curriculum:
    """Schedule of phases over the episodes of one trial, checked against its task; a
    :class:`~flexhdp.mlac.curriculum_protocol.CurriculumProtocol`.

    Parameters
    ----------
    config : CurriculumConfig
        Initial variables, initial exploration interval and the phases. What needs no
        environment (start episodes, variables added twice, k above a capacity) is checked when
        the configuration is built.
    task : TaskSpec
        The task the phases change the variables of.

    Raises
    ------
    ValueError
        If a phase references a variable the task lacks, or leaves a position without its rate
        (Section IV.B). The message names the phase and the field.

    Notes
    -----
    Episodes are numbered from 1. The initial variable set is phase 1; ``config.phases[i]`` is
    phase i + 2.
    """

    def __init__(
        self, config: CurriculumConfig, task: TaskSpec, *, model_inputs: str = "rates"
    ) -> None:
        _validate(config, task, pairs=model_inputs == "rates")
        self.config = config
        self.task = task
        self._starts = {ph.start_episode: ph for ph in config.phases}

    @property
    def states(self) -> tuple[str, ...]:
        """Active states in the first episode."""
        return self.config.states

    @property
    def actions(self) -> tuple[str, ...]:
        """Active actions in the first episode."""
        return self.config.actions

    def phase_number(self, episode: int) -> int:
        """Phase (1 = the initial variable set) in which 1-based ``episode`` runs."""
        number = 1
        for i, ph in enumerate(self.config.phases):
            if episode >= ph.start_episode:
                number = i + 2
        return number

    def exploration_interval(self, episode: int) -> int:
        """Exploration interval j in force during ``episode``."""
        j = self.config.exploration_interval
        for ph in self.config.phases:
            if episode >= ph.start_episode and ph.exploration_interval is not None:
                j = ph.exploration_interval
        return j

    def exploration_fraction(self, episode: int) -> float | None:
        """The exploration fraction a phase sets for ``episode`` (None: the agent's own)."""
        fraction = None
        for ph in self.config.phases:
            if episode >= ph.start_episode and ph.exploration_fraction is not None:
                fraction = ph.exploration_fraction
        return fraction

    def holds(self, episode: int) -> bool:
        """Whether the policy is held during ``episode`` (the first hold_episodes of a phase)."""
        return any(
            ph.start_episode <= episode < ph.start_episode + ph.hold_episodes
            for ph in self.config.phases
        )

    def starts_phase(self, episode: int) -> bool:
        """Whether a phase begins with ``episode``."""
        return episode in self._starts

    def apply_phase(self, agent: MLACAgent, episode: int, rng: np.random.Generator) -> None:
        """Apply the phase that begins with ``episode`` to ``agent`` (steps a-c of the module)."""
        apply_phase(agent, self._starts[episode], rng, self.config.model_on_expansion)

    def settings(
        self, agent: MLACAgent, episode: int, episodes: int | None = None
    ) -> EpisodeSettings:
        """The hold and exploration of ``episode`` (the agent's own fraction where no phase
        sets one), on the configuration's exploration schedule over ``episodes`` (None: the
        episode is the last)."""
        return EpisodeSettings.of(
            agent.config,
            exploration_interval=self.exploration_interval(episode),
            exploration_fraction=self.exploration_fraction(episode),
            hold=self.holds(episode),
            episode=episode,
            episodes=episodes,
        )

    # CurriculumProtocol: the automatic curriculum needs the evidence of every episode and may
    # hand back another agent; scripted phases need neither.
    records_steps = False
    decisions: tuple[Decision, ...] = ()

    def begin_episode(
        self, agent: MLACAgent, episode: int, rng: np.random.Generator, remaining: int
    ) -> EpisodePlan:
        """Apply the phase that begins with ``episode``, if any; the agent trains on."""
        if self.starts_phase(episode):
            self.apply_phase(agent, episode, rng)
        settings = self.settings(agent, episode, episode + remaining - 1)
        return EpisodePlan(agent, settings, self.phase_number(episode))

    def end_episode(
        self,
        episode: int,
        episode_return: float,
        td_errors: NDArray[np.float64],
        states: NDArray[np.float64],
    ) -> None:
        """Nothing: the phases do not depend on how learning goes."""


def apply_phase(
    agent: MLACAgent,
    phase: PhaseConfig,
    rng: np.random.Generator,
    model_on_expansion: str | None = None,
) -> None:
    """Apply one phase to an agent: k, capacities, tolerances, then each change and a purge.

    ``model_on_expansion`` is the curriculum's way for the plant model's samples at every
    addition (None: each change's ``empty_model``; :mod:`flexhdp.mlac.model_expansion`)."""
    agent.set_memories(MemorySettings(phase.k, phase.capacity, phase.tolerance))
    for change in phase.changes:
        agent.set_memories(MemorySettings(capacity=change.capacity))
        apply_change(agent, change, rng, model_on_expansion)
        if change.purge:
            agent.purge(rng)
    agent.critic.clear_traces()


def apply_change(
    agent: MLACAgent,
    change: VariableChange,
    rng: np.random.Generator,
    model_on_expansion: str | None = None,
) -> None:
    """Add or remove one state or action variable in all three memories (Section IV.A); an
    addition keeps or empties the plant model's samples by ``model_on_expansion``."""
    if change.op == "add_state":
        # key_space: the original draws the new key column x / w directly, so its spread in
        # the variable's unit is std * w
        w = agent.config.scales.get(change.variable, 1.0) if change.key_space else 1.0
        agent.add_state(
            change.variable,
            method=change.method or "clone",
            mean=change.mean * w,
            std=change.std * w,
            n_clones=change.n_clones,
            empty_model=change.empty_model,
            model_expansion=model_on_expansion,
            rng=rng,
        )
    elif change.op == "add_action":
        agent.add_action(
            change.variable,
            method=change.method or "gauss",
            mean=change.mean,
            std=change.std,
            n_clones=change.n_clones,
            empty_model=change.empty_model,
            model_expansion=model_on_expansion,
            rng=rng,
        )
    elif change.op == "remove_state":
        agent.remove_state(change.variable, empty_model=change.empty_model)
    elif change.op == "remove_action":
        agent.remove_action(change.variable, empty_model=change.empty_model)
    else:  # pragma: no cover - rejected by the configuration
        expected = "one of add_state, add_action, remove_state, remove_action"
        fail("op", "apply_change", expected, change.op)


def _validate(config: CurriculumConfig, task: TaskSpec, *, pairs: bool) -> None:
    """The rules that need the task: every variable exists, and with ``pairs`` (the plant model
    sees only rates) every position comes with its rate."""
    active = {"state": list(config.states), "action": list(config.actions)}
    names = {"state": task.state_names, "action": task.action_names}
    check_names("The initial phase (curriculum.states)", active["state"], names["state"], "state")
    check_names(
        "The initial phase (curriculum.actions)", active["action"], names["action"], "action"
    )
    if pairs:
        _check_rates("The initial phase (curriculum.states)", active["state"], task)
    for i, ph in enumerate(config.phases):
        where = f"Phase '{ph.name}' (curriculum.phases[{i}])"
        for j, ch in enumerate(ph.changes):
            kind = "state" if ch.is_state else "action"
            check_names(f"{where}, change {j} ('variable')", [ch.variable], names[kind], kind)
            # the configuration's own rule (it refused a name added twice or not there)
            param = f"phases.{i}.changes.{j}.variable"
            track_change(active, ch, param, "Curriculum", ph.name)
        if pairs:
            _check_rates(where, active["state"], task)


def check_names(where: str, names: list[str], known: tuple[str, ...], kind: str) -> None:
    for name in names:
        if name not in known:
            raise ValueError(
                f"{where}: the {kind} {name!r} does not exist in the environment (its {kind}s: "
                f"{', '.join(known)})."
            )


def _check_rates(where: str, states: list[str], task: TaskSpec) -> None:
    for name in states:
        rate = task.rate_of.get(name)
        if rate is not None and rate not in states:
            raise ValueError(
                f"{where}: the position {name!r} is active without its rate {rate!r}; Section IV.B "
                "requires positions to come with their rates (the policy gradient reaches the "
                "actor only through rates); with agent.model_inputs = 'rates_and_unpaired' they "
                "may come one by one."
            )
