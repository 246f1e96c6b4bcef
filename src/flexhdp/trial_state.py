"""A trial of MLAC before and between its episodes: what (config, seed) builds for it.

:func:`start_trial` builds a trial's :class:`TrialState` (env, greedy-evaluation env, task,
curriculum, agent and generators, every random stream a named child of the trial's seed,
:mod:`flexhdp.seeds`); :func:`next_episodes` gives :func:`flexhdp.training.train` its arguments
for the state's next episodes. :func:`flexhdp.training.run_trial` runs all of a trial's
episodes through them and :func:`flexhdp.agents.continue_trial` some, so a trial saved and
continued runs the very code of an uninterrupted one. :func:`check_config` builds the same
without training, for a study's checks before its first file.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from flexhdp._validation import check_instance, check_int, fail, type_name
from flexhdp.config import ExperimentConfig
from flexhdp.envs import make_from_config
from flexhdp.greedy import evaluation_episodes
from flexhdp.held_out.log import HeldOutLog
from flexhdp.held_out.starts import held_out_starts
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.auto_curriculum import AutoCurriculum
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.mlac.task import TaskSpec
from flexhdp.seeds import Child, child_int, child_rng

__all__ = [
    "TrialState",
    "check_config",
    "check_mlac_config",
    "held_out_log",
    "next_episodes",
    "start_trial",
]


def _check_config_type(config: Any, owner: str) -> None:
    if not isinstance(config, ExperimentConfig):
        hint = (
            " (build one from a dict with flexhdp.config.config_from_dict)"
            if isinstance(config, dict)
            else ""
        )
        expected = f"an ExperimentConfig, e.g. flexhdp.config.load_config('paper-ffa'){hint}"
        fail("config", owner, expected, type_name(config), TypeError)


def check_mlac_config(config: Any, owner: str) -> None:
    """Refuse anything but an ExperimentConfig of the MLAC agent (a baseline's runs elsewhere),
    naming ``owner``."""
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
    check_mlac_config(config, "check_config")
    env = make_from_config(config.env)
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
    assert config.agent is not None and config.curriculum is not None  # check_mlac_config
    task = TaskSpec.from_env(env) if task is None else task
    # the phases, or [curriculum.auto]: the agent picks its variables from a pool
    kind = Curriculum if config.curriculum.auto is None else AutoCurriculum
    curriculum = kind(config.curriculum, task, model_inputs=config.agent.model_inputs)
    agent = MLACAgent(task, config.agent, curriculum.states, curriculum.actions, rng=agent_rng)
    return task, curriculum, agent


@dataclass(eq=False)
class TrialState:
    """A trial between two episodes: all that its next episode starts from. :func:`start_trial`
    builds it, :func:`flexhdp.agents.continue_trial` runs episodes on it, and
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
    """The state of a trial of ``config`` before its first episode, as
    :func:`flexhdp.training.run_trial` builds it.

    ``env`` and ``task`` replace the configured env (no greedy or held-out evaluation then) and
    the task read from it: an environment of one's own (:meth:`TaskSpec.from_env`)."""
    check_mlac_config(config, "start_trial")
    check_instance(seed, "seed", "start_trial", np.random.SeedSequence)
    own = env is not None
    env = make_from_config(config.env) if env is None else env
    eval_env = make_from_config(config.env) if config.evaluation_interval and not own else None
    try:
        _, curriculum, agent = _build(config, env, child_rng(seed, Child.LEARNER), task)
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
        rng=child_rng(seed, Child.TRIAL),
        env_seed=child_int(seed, Child.ENV_RESET),
        evaluation_seed=child_int(seed, Child.EVALUATION),
        own_env=own,
    )


@contextmanager
def next_episodes(
    state: TrialState,
    until: int | None = None,
    *,
    record_episodes: Iterable[int] | None = None,
    after_episode: Callable[[int, MLACAgent], None] | None = None,
    owner: str = "continue_trial",
) -> Iterator[dict[str, Any]]:
    """:func:`flexhdp.training.train`'s arguments for the episodes ``state.episodes_done + 1 ..
    until`` (default and at least: the budget), keeping ``state`` up to date after each episode.

    The held-out log they fly on is open inside the ``with`` block and closed after it.
    """
    last = state.budget if until is None else check_int(until, "until", owner)
    if last <= state.episodes_done:
        expected = f"an episode after the {state.episodes_done} the trial has run"
        fail("until", owner, expected, last)
    state.budget = max(state.budget, last)

    def keep(episode: int, agent: MLACAgent) -> None:
        state.agent, state.episodes_done = agent, episode
        if after_episode is not None:
            after_episode(episode, agent)

    config = state.config
    held_out = None if state.own_env else held_out_log(config, state.budget)
    try:
        yield {
            "agent": state.agent,
            "env": state.env,
            "curriculum": state.curriculum,
            "episodes": state.budget,
            "rng": state.rng,
            "record_episodes": (
                config.record_episodes if record_episodes is None else record_episodes
            ),
            "env_seed": state.env_seed,
            "evaluation_env": state.evaluation_env,
            "evaluation_interval": config.evaluation_interval,
            "evaluation_seed": state.evaluation_seed,
            "held_out": held_out,
            "first_episode": state.episodes_done + 1,
            "last_episode": last,
            "after_episode": keep,
        }
    finally:
        if held_out is not None:
            held_out.close()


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
    return HeldOutLog(make_from_config(config.env), starts, budget, due)
