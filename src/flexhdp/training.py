"""One training trial of (flexible) LLR-MLAC, in the order of the paper's Algorithm 1.

:func:`train` runs the episodes of one trial for a given agent, environment and curriculum;
:func:`run_trial` builds all three from an :class:`~flexhdp.config.ExperimentConfig` and a seed
and is the single entry point of the experiment runner and the tuner. A trial is a pure function
of (config, seed): every random number comes from Generators derived from the seed.

Episode numbers are 1-based (as in the paper); the arrays of :class:`TrialResult` are indexed
from 0, so ``returns[i]`` is episode ``i + 1``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_instance, check_int, fail
from flexhdp.config import ExperimentConfig
from flexhdp.greedy import evaluation_episodes
from flexhdp.held_out.flights import fly_from_starts
from flexhdp.held_out.log import HeldOutLog
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum_protocol import CurriculumProtocol
from flexhdp.mlac.decision import Decision
from flexhdp.mlac.episode import Episode, run_episode
from flexhdp.results.trial_result import HELD_OUT_CURVES, TrialResult
from flexhdp.trial_state import check_mlac_config, next_episodes, start_trial

__all__ = ["run_trial", "train"]


def train(
    agent: MLACAgent,
    env: gym.Env[Any, Any],
    curriculum: CurriculumProtocol,
    episodes: int,
    rng: np.random.Generator,
    *,
    record_episodes: Iterable[int] = (),
    env_seed: int | None = None,
    evaluation_env: gym.Env[Any, Any] | None = None,
    evaluation_interval: int = 1,
    evaluation_seed: int = 0,
    held_out: HeldOutLog | None = None,
    first_episode: int = 1,
    last_episode: int | None = None,
    after_episode: Callable[[int, MLACAgent], None] | None = None,
) -> TrialResult:
    """Train ``agent`` on ``env`` for ``episodes`` episodes following ``curriculum``.

    Parameters
    ----------
    agent : MLACAgent
        The agent, built over the curriculum's initial variables.
    env : gymnasium.Env
        The environment (Box spaces); must be the one ``agent.task`` describes.
    curriculum : CurriculumProtocol
        Phases of the variable set (:class:`~flexhdp.mlac.curriculum.Curriculum`), or the
        automatic curriculum (which may go on with a copy of ``agent``: the agent passed in is
        then not the one trained last), built for a task with the variables of ``agent.task``.
    episodes : int
        Number of episodes (>= 1).
    rng : numpy.random.Generator
        Source of the expansion draws and the purges.
    record_episodes : iterable of int
        1-based episodes whose trajectories are kept.
    env_seed : int, optional
        Seed of the first ``env.reset`` (later resets continue the env's own stream).
    evaluation_env : gymnasium.Env, optional
        A second instance of ``env`` for the greedy evaluation (none without it).
    evaluation_interval : int, default 1
        Measure the greedy return after every n-th episode and after the last (0: never).
    evaluation_seed : int, default 0
        Seed of every evaluation's reset, so each starts from the same s0.
    held_out : HeldOutLog, optional
        The held-out evaluation: after its due episodes the greedy policy is flown from its
        starts on its own env (none without it).
    first_episode, last_episode : int, optional
        Run only the episodes ``first_episode .. last_episode`` (default 1 .. ``episodes``,
        which stays the budget the curriculum and the evaluations read), as a trial continued
        from its :class:`TrialState` does, with the same numbers as the uninterrupted trial.
    after_episode : callable, optional
        ``after_episode(episode, agent)`` after each episode, with the agent that trained in it.

    Returns
    -------
    TrialResult
        The episodes ``first_episode .. last_episode``.
    """
    last = _check_train(agent, curriculum, episodes, first_episode, last_episode)
    _check_evaluation_env(env, evaluation_env)
    check_int(evaluation_interval, "evaluation_interval", "train", low=0)
    record = {int(e) for e in record_episodes}
    measure = _Measurements(
        evaluation_env, evaluation_interval, evaluation_seed, held_out, episodes
    )
    curves = _Curves(last - first_episode + 1)
    trajectories: dict[int, dict[str, NDArray[np.float64]]] = {}
    for episode in range(first_episode, last + 1):
        i = episode - first_episode
        started = time.perf_counter()
        # Algorithm 1 l.3-7: expand the function approximators at a phase boundary, then purge;
        # an automatic curriculum may also go on with another agent (a try, or a revert).
        plan = curriculum.begin_episode(agent, episode, rng, episodes - episode + 1)
        agent = plan.agent
        # l.8-10: t = 0, z_0 = 0 (with the episode's hold and exploration), choose s_0.
        agent.begin_episode(plan.settings)
        s_0, _ = env.reset(seed=env_seed if episode == 1 else None)
        run = run_episode(agent, env, s_0, episode in record, curriculum.records_steps)
        # end of episode: purge all memories (max age, then eq. 15)
        agent.purge(rng)
        curriculum.end_episode(episode, run.episode_return, run.td_errors, run.states)
        # the policy the next episode starts with, measured without exploration or learning
        curves.greedy[i] = measure(episode, agent)
        curves.store(i, run, agent, plan.phase)
        if run.trajectory is not None:
            trajectories[episode] = run.trajectory
        curves.wall[i] = time.perf_counter() - started
        if after_episode is not None:
            after_episode(episode, agent)
    return curves.result(agent, trajectories, curriculum.decisions, held_out, first_episode, last)


def _greedy_from_s0(env: gym.Env[Any, Any], agent: MLACAgent, s0: NDArray[np.float64]) -> float:
    """:func:`flexhdp.greedy.greedy_return` of the agent's greedy policy, flown from ``s0`` by
    :func:`~flexhdp.held_out.fly_from_starts` (summed as ``greedy_return`` sums it, and compiled
    where it can be)."""
    flight = fly_from_starts(
        env, agent.greedy_action, [s0], reward=agent.reward, transition=agent.task.transition
    )
    return float(flight.returns[0])


class _Measurements:
    """The greedy return and the held-out flights after the episodes they are due."""

    def __init__(
        self,
        env: gym.Env[Any, Any] | None,
        interval: int,
        seed: int,
        held_out: HeldOutLog | None,
        episodes: int,
    ) -> None:
        self.env, self.seed, self.held_out = env, seed, held_out
        self.due = evaluation_episodes(episodes, interval) if env is not None else frozenset()
        # the s0 of env.reset(seed=seed), drawn once: a reset with the same seed gives the
        # same state (Gymnasium's contract), and a reseeding costs about as much as a flight's
        # Python around it
        self._s0: NDArray[np.float64] | None = None

    def __call__(self, episode: int, agent: MLACAgent) -> float:
        """Measure what is due after ``episode``; the greedy return (NaN where not due)."""
        greedy = float("nan")
        if episode in self.due:
            assert self.env is not None
            if self._s0 is None:
                self._s0, _ = self.env.reset(seed=self.seed)
            greedy = _greedy_from_s0(self.env, agent, self._s0)
        if self.held_out is not None and self.held_out.due(episode):
            self.held_out.measure(episode, agent.greedy_action, agent.reward, agent.task.transition)
        return greedy


class _Curves:
    """A trial's per-episode arrays, filled episode by episode."""

    def __init__(self, n: int) -> None:
        self.returns = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.sizes = {name: np.zeros(n, dtype=np.int64) for name in ("actor", "critic", "model")}
        self.wall = np.zeros(n)
        self.phase = np.zeros(n, dtype=np.int64)
        self.greedy = np.full(n, np.nan)

    def store(self, i: int, run: Episode, agent: MLACAgent, phase: int) -> None:
        """Episode ``i`` (0-based in the arrays): its return, steps, memory sizes and phase."""
        self.returns[i] = run.episode_return
        self.steps[i] = run.steps
        for name, mem in agent.memories().items():
            self.sizes[name][i] = len(mem)
        self.phase[i] = phase

    def result(
        self,
        agent: MLACAgent,
        trajectories: dict[int, dict[str, NDArray[np.float64]]],
        decisions: tuple[Decision, ...],
        held_out: HeldOutLog | None,
        first: int,
        last: int,
    ) -> TrialResult:
        """The trial's record of the episodes ``first .. last``."""
        return TrialResult(
            returns=self.returns,
            steps=self.steps,
            memory_sizes=self.sizes,
            wall_time=self.wall,
            phase=self.phase,
            greedy_returns=self.greedy,
            trajectories=trajectories,
            state_names=tuple(agent.task.state_names),
            action_names=tuple(agent.task.action_names),
            decisions=decisions,
            **(_held_out_fields(held_out, first, last) if held_out is not None else {}),
        )


def _held_out_fields(held_out: HeldOutLog, first: int, last: int) -> dict[str, Any]:
    """The log's fields over the episodes ``first .. last`` of its trial."""
    fields = held_out.fields()
    for name in (*HELD_OUT_CURVES, "evaluation_time"):
        fields[name] = fields[name][first - 1 : last]
    return fields


def _check_train(
    agent: MLACAgent,
    curriculum: CurriculumProtocol,
    episodes: int,
    first: int,
    last: int | None,
) -> int:
    """Refuse what :func:`train` cannot run; the last episode to run."""
    check_int(episodes, "episodes", "train", low=1)
    last = episodes if last is None else last
    check_int(first, "first_episode", "train", low=1)
    check_int(last, "last_episode", "train", low=first, high=episodes)
    names = (agent.task.state_names, agent.task.action_names)
    built_for = (curriculum.task.state_names, curriculum.task.action_names)
    if built_for != names:
        fail("curriculum", "train", f"built for the agent's variables {names}", built_for)
    return last


def _check_evaluation_env(env: gym.Env[Any, Any], evaluation_env: gym.Env[Any, Any] | None) -> None:
    """Refuse an evaluation env that is not a second instance: its seeded resets would reseed
    the training env's stream."""
    if evaluation_env is None:
        return
    check_instance(evaluation_env, "evaluation_env", "train", gym.Env)
    if evaluation_env.unwrapped is getattr(env, "unwrapped", env):
        fail("evaluation_env", "train", "a second instance of env, not env itself", evaluation_env)


def run_trial(
    config: ExperimentConfig,
    seed: np.random.SeedSequence,
    *,
    record_episodes: Iterable[int] | None = None,
) -> TrialResult:
    """Run one trial of ``config``: :func:`~flexhdp.trial_state.start_trial`, then :func:`train`
    on all its episodes (:func:`~flexhdp.trial_state.next_episodes`).

    A pure function of (config, seed): the agent's Generator (random initial actions,
    exploration), the trial's Generator (expansions, purges), the env's reset seed and the
    greedy evaluation's reset seed are all named children of ``seed`` (:mod:`flexhdp.seeds`).
    The greedy evaluation (``config.evaluation_interval``) runs on a second env and changes
    nothing else. ``record_episodes``: 1-based episodes to record (default
    ``config.record_episodes``).
    """
    check_mlac_config(config, "run_trial")
    check_instance(seed, "seed", "run_trial", np.random.SeedSequence)
    state = start_trial(config, seed)
    try:
        with next_episodes(state, record_episodes=record_episodes, owner="run_trial") as arguments:
            return train(**arguments)
    finally:
        state.close()
