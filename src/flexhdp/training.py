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
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_instance, check_int, fail, type_name
from flexhdp.config import ExperimentConfig
from flexhdp.envs import make as make_registered_env
from flexhdp.greedy import evaluation_episodes, greedy_return
from flexhdp.held_out.log import HeldOutLog
from flexhdp.held_out.starts import held_out_starts
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.auto_curriculum import AutoCurriculum
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.mlac.curriculum_protocol import CurriculumProtocol
from flexhdp.mlac.decision import Decision
from flexhdp.mlac.episode import Episode, run_episode
from flexhdp.mlac.task import TaskSpec
from flexhdp.results.trial_result import TrialResult
from flexhdp.results.trials import HELD_OUT_CURVES

__all__ = [
    "TrialResult",
    "TrialState",
    "check_config",
    "child_seed",
    "continue_trial",
    "held_out_log",
    "make_env",
    "run_trial",
    "start_trial",
    "train",
]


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
    last = _check_train(agent, curriculum, episodes, first_episode, last_episode, evaluation_env)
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

    def __call__(self, episode: int, agent: MLACAgent) -> float:
        """Measure what is due after ``episode``; the greedy return (NaN where not due)."""
        greedy = float("nan")
        if episode in self.due:
            assert self.env is not None
            transition = agent.task.transition
            greedy = greedy_return(
                self.env, agent.greedy_action, agent.reward, transition, self.seed
            )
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
    evaluation_env: gym.Env[Any, Any] | None,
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
    if evaluation_env is not None:
        check_instance(evaluation_env, "evaluation_env", "train", gym.Env)
    return last


def make_env(config: ExperimentConfig) -> gym.Env[Any, Any]:
    """``gymnasium.make`` of the configured env id with its kwargs (registers flexhdp's envs).

    Made by :func:`flexhdp.envs.make`, so that ``env.kwargs.max_episode_steps`` sets the
    episode length of flexhdp's environments and of their ``TimeLimit`` wrapper alike.

    Raises
    ------
    ValueError
        If ``config.env.id`` is not a registered environment id (the message names
        ``env.id``).
    """
    _check_config_type(config, "make_env")
    return make_registered_env(
        config.env.id, param="env.id", disable_env_checker=True, **config.env.kwargs
    )


def _check_config_type(config: Any, owner: str) -> None:
    if not isinstance(config, ExperimentConfig):
        hint = (
            " (build one from a dict with flexhdp.config.config_from_dict)"
            if isinstance(config, dict)
            else ""
        )
        expected = f"an ExperimentConfig, e.g. flexhdp.config.load_config('paper-ffa'){hint}"
        fail("config", owner, expected, type_name(config), TypeError)


def _check_mlac_config(config: Any, owner: str) -> None:
    """``config`` is an ExperimentConfig of the MLAC agent (a baseline's runs elsewhere)."""
    _check_config_type(config, owner)
    if config.baseline is not None:
        expected = (
            "a configuration of the MLAC agent ([agent] and [curriculum]); a baseline's trial "
            "is flexhdp.baselines.run_baseline_trial, which run_study picks by itself"
        )
        fail("config", owner, expected, f"the {config.baseline.algorithm} baseline {config.name!r}")


def check_config(config: ExperimentConfig) -> TaskSpec:
    """Build what a trial of ``config`` builds (environment, curriculum, agent), without training.

    Every error a trial would raise before its first episode is raised here, so that a study
    can refuse a configuration before it writes anything.

    Returns
    -------
    TaskSpec
        The task of the configured environment.

    Raises
    ------
    TypeError, ValueError
        On an unknown env id or env keyword, a curriculum that names variables the environment
        lacks, missing scales, and the like.
    """
    _check_mlac_config(config, "check_config")
    env = make_env(config)
    try:
        task = _build(config, env, np.random.default_rng(0))[0]
        if config.evaluation is not None:
            # a start distribution that does not fit the env is refused before any trial
            held_out_starts(env, config.evaluation)
        return task
    finally:
        env.close()


def _build(
    config: ExperimentConfig,
    env: gym.Env[Any, Any],
    agent_rng: np.random.Generator,
    task: TaskSpec | None = None,
) -> tuple[TaskSpec, Curriculum | AutoCurriculum, MLACAgent]:
    """The task (``task``, or read from ``env``), curriculum (checked against the task) and
    agent of ``config`` on ``env``."""
    assert config.agent is not None and config.curriculum is not None  # _check_mlac_config
    task = TaskSpec.from_env(env) if task is None else task
    # the phases, or [curriculum.auto]: the agent picks its variables from a pool
    kind = Curriculum if config.curriculum.auto is None else AutoCurriculum
    curriculum = kind(config.curriculum, task, model_inputs=config.agent.model_inputs)
    agent = MLACAgent(task, config.agent, curriculum.states, curriculum.actions, rng=agent_rng)
    return task, curriculum, agent


def child_seed(seed: np.random.SeedSequence, i: int) -> np.random.SeedSequence:
    """Child ``i`` of a trial's seed: 0 the learner, 1 the trial's Generator, 2 the env's reset
    seed, 3 the greedy evaluation's reset seed (the same scheme for MLAC and the baselines)."""
    # Children derived from the spawn key rather than seed.spawn(), which would advance the
    # SeedSequence's counter and make a second call with the same object differ.
    return np.random.SeedSequence(
        entropy=seed.entropy, spawn_key=(*seed.spawn_key, i), pool_size=seed.pool_size
    )


@dataclass(eq=False)
class TrialState:
    """A trial between two episodes: all that its next episode starts from. :func:`start_trial`
    builds it, :func:`continue_trial` runs episodes on it, and
    :mod:`flexhdp.agents` saves and loads it (a saved agent is this state). ``env`` is the
    trial's own (its generator carries on from episode to episode), ``evaluation_env`` the
    greedy evaluation's (or None); ``agent`` the one that trained last (an automatic
    curriculum may swap it); ``rng`` the trial's generator (expansions, purges); ``budget``
    the trial's episodes, which the curriculum and the evaluation schedule read
    (``config.episodes`` unless continued past it); ``own_env`` whether ``env`` was passed in.
    """

    config: ExperimentConfig
    env: gym.Env[Any, Any]
    evaluation_env: gym.Env[Any, Any] | None
    agent: MLACAgent
    curriculum: Curriculum | AutoCurriculum
    rng: np.random.Generator
    env_seed: int
    evaluation_seed: int
    episodes_done: int = 0
    budget: int = 0
    own_env: bool = False

    def __post_init__(self) -> None:
        if not self.budget:
            self.budget = self.config.episodes

    def close(self) -> None:
        """Close the envs."""
        self.env.close()
        if self.evaluation_env is not None:
            self.evaluation_env.close()


def start_trial(
    config: ExperimentConfig,
    seed: np.random.SeedSequence,
    *,
    env: gym.Env[Any, Any] | None = None,
    task: TaskSpec | None = None,
) -> TrialState:
    """The state of a trial of ``config`` before its first episode, as :func:`run_trial` builds it.

    ``env`` and ``task`` replace the configured env (no greedy or held-out evaluation then) and
    the task read from it: an environment of one's own (:meth:`TaskSpec.from_env`)."""
    _check_mlac_config(config, "start_trial")
    check_instance(seed, "seed", "start_trial", np.random.SeedSequence)
    own = env is not None
    env = make_env(config) if env is None else env
    eval_env = make_env(config) if config.evaluation_interval and not own else None
    try:
        _, curriculum, agent = _build(config, env, np.random.default_rng(child_seed(seed, 0)), task)
    except BaseException:
        if not own:
            env.close()
        if eval_env is not None:
            eval_env.close()
        raise
    return TrialState(
        config=config,
        env=env,
        evaluation_env=eval_env,
        agent=agent,
        curriculum=curriculum,
        rng=np.random.default_rng(child_seed(seed, 1)),
        env_seed=int(child_seed(seed, 2).generate_state(1)[0]),
        evaluation_seed=int(child_seed(seed, 3).generate_state(1)[0]),
        own_env=own,
    )


def continue_trial(
    state: TrialState,
    until: int | None = None,
    *,
    record_episodes: Iterable[int] | None = None,
    after_episode: Callable[[int, MLACAgent], None] | None = None,
) -> TrialResult:
    """Run the episodes ``state.episodes_done + 1 .. until`` (default and at least: the budget)."""
    last = state.budget if until is None else check_int(until, "until", "continue_trial")
    if last <= state.episodes_done:
        expected = f"an episode after the {state.episodes_done} the trial has run"
        fail("until", "continue_trial", expected, last)
    state.budget = max(state.budget, last)

    def keep(episode: int, agent: MLACAgent) -> None:
        state.agent, state.episodes_done = agent, episode
        if after_episode is not None:
            after_episode(episode, agent)

    config = state.config
    held_out = None if state.own_env else held_out_log(config, state.budget)
    try:
        return train(
            state.agent,
            state.env,
            state.curriculum,
            state.budget,
            state.rng,
            record_episodes=config.record_episodes if record_episodes is None else record_episodes,
            env_seed=state.env_seed,
            evaluation_env=state.evaluation_env,
            evaluation_interval=config.evaluation_interval,
            evaluation_seed=state.evaluation_seed,
            held_out=held_out,
            first_episode=state.episodes_done + 1,
            last_episode=last,
            after_episode=keep,
        )
    finally:
        if held_out is not None:
            held_out.close()


def run_trial(
    config: ExperimentConfig,
    seed: np.random.SeedSequence,
    *,
    record_episodes: Iterable[int] | None = None,
) -> TrialResult:
    """Run one trial of ``config``: :func:`start_trial`, then :func:`continue_trial` to the end.

    A pure function of (config, seed): the agent's Generator (random initial actions,
    exploration), the trial's Generator (expansions, purges), the env's reset seed and the
    greedy evaluation's reset seed are all derived from ``seed``. The greedy evaluation
    (``config.evaluation_interval``) runs on a second env and changes nothing else.
    ``record_episodes``: 1-based episodes to record (default ``config.record_episodes``).
    """
    _check_mlac_config(config, "run_trial")
    check_instance(seed, "seed", "run_trial", np.random.SeedSequence)
    state = start_trial(config, seed)
    try:
        return continue_trial(state, record_episodes=record_episodes)
    finally:
        state.close()


def held_out_log(config: ExperimentConfig, episodes: int | None = None) -> HeldOutLog | None:
    """The held-out evaluation of ``config``'s ``[evaluation]`` table, on an env of its own,
    over ``episodes`` (default ``config.episodes``).

    None without the table. The starts come from the table's seed alone, so every trial (and
    every agent on the same env) is flown from the same ones.
    """
    table = config.evaluation
    if table is None:
        return None
    budget = config.episodes if episodes is None else episodes
    starts = held_out_starts(config, table)
    due = evaluation_episodes(budget, table.interval)
    return HeldOutLog(make_env(config), starts, budget, due)
