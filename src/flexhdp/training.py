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
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_instance, check_int, fail, type_name
from flexhdp.config import ExperimentConfig
from flexhdp.envs import make as make_registered_env
from flexhdp.evaluation import evaluation_episodes, greedy_return
from flexhdp.held_out.log import HeldOutLog
from flexhdp.held_out.starts import held_out_starts
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.auto_curriculum import AutoCurriculum
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.mlac.task import TaskSpec
from flexhdp.results.trials import HELD_OUT_CURVES

__all__ = [
    "TrialResult",
    "check_config",
    "child_seed",
    "held_out_log",
    "make_env",
    "run_trial",
    "train",
]


@dataclass(frozen=True, eq=False)
class TrialResult:
    """Per-episode record of one trial.

    Attributes
    ----------
    returns : ndarray, shape (episodes,)
        Episode return: sum of rho(s_t, a_t) over the visited steps, with the unperturbed policy
        action a_t (spec mlac_llr.md section 4).
    steps : ndarray of int, shape (episodes,)
        Steps learned from in each episode. An episode that leaves the state bounds ends after
        the step taken at the out-of-bounds state (as in the original code), when the task has
        pure dynamics; otherwise at the transition that left the bounds.
    memory_sizes : dict of str to ndarray of int, shape (episodes,)
        Sizes of the "actor", "critic" and "model" memories after the end-of-episode purge.
    wall_time : ndarray, shape (episodes,)
        Wall-clock time of each episode [s], including its curriculum changes, purge and greedy
        evaluation.
    phase : ndarray of int, shape (episodes,)
        Curriculum phase of each episode (1 = the initial variable set).
    trajectories : dict of int to dict of str to ndarray
        For each recorded 1-based episode: "states" (T + 1, n_s), "actions" (T, n_a) executed
        (with exploration), "policy_actions" (T, n_a) unperturbed, all over the full state and
        action vectors.
    state_names, action_names : tuple of str
        Names of the full state and action vectors.
    greedy_returns : ndarray, shape (episodes,)
        The greedy return measured after the episode (:mod:`flexhdp.evaluation`), NaN after the
        episodes with no evaluation (all NaN when not given).
    decisions : tuple of dict
        The automatic curriculum's decisions (:data:`flexhdp.mlac.auto_curriculum.
        DECISION_FIELDS`); empty for a scripted one.
    held_out_mean, held_out_worst, held_out_out_of_bounds : ndarray, shape (episodes,)
        The held-out evaluation after the episode (:mod:`flexhdp.held_out`): the mean return
        over the held-out starts, the worst start's and the share of flights out of bounds;
        NaN after the episodes with none (all NaN without an ``[evaluation]`` table).
    evaluation_time : ndarray, shape (episodes,)
        Seconds of each episode's ``wall_time`` spent on the held-out flights (zeros without).
    held_out_starts : ndarray, shape (M, n_s)
        The held-out starts; held_out_returns (M,) and held_out_crashes (M,) bool: the last
        evaluated policy's return and out-of-bounds flag from each (empty without);
        held_out_flights (M, T + 1, n_s): the final policy's flights, NaN after an early end.
    """

    returns: NDArray[np.float64]
    steps: NDArray[np.int64]
    memory_sizes: dict[str, NDArray[np.int64]]
    wall_time: NDArray[np.float64]
    phase: NDArray[np.int64]
    trajectories: dict[int, dict[str, NDArray[np.float64]]] = field(default_factory=dict)
    state_names: tuple[str, ...] = ()
    action_names: tuple[str, ...] = ()
    greedy_returns: NDArray[np.float64] = None  # type: ignore[assignment]  # see __post_init__
    decisions: tuple[dict[str, Any], ...] = ()
    held_out_mean: NDArray[np.float64] = None  # type: ignore[assignment]  # see __post_init__
    held_out_worst: NDArray[np.float64] = None  # type: ignore[assignment]
    held_out_out_of_bounds: NDArray[np.float64] = None  # type: ignore[assignment]
    evaluation_time: NDArray[np.float64] = None  # type: ignore[assignment]
    held_out_starts: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0)))
    held_out_returns: NDArray[np.float64] = field(default_factory=lambda: np.empty(0))
    held_out_crashes: NDArray[np.bool_] = field(default_factory=lambda: np.empty(0, dtype=bool))
    held_out_flights: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0, 0)))

    def __post_init__(self) -> None:
        # a learner of its own (a trial_fn of the study runner) may measure no greedy return
        for name in ("greedy_returns", *HELD_OUT_CURVES):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(self.returns.shape, np.nan))
        if self.evaluation_time is None:
            object.__setattr__(self, "evaluation_time", np.zeros(self.returns.shape))


def train(
    agent: MLACAgent,
    env: gym.Env[Any, Any],
    curriculum: Curriculum | AutoCurriculum,
    episodes: int,
    rng: np.random.Generator,
    *,
    record_episodes: Iterable[int] = (),
    env_seed: int | None = None,
    evaluation_env: gym.Env[Any, Any] | None = None,
    evaluation_interval: int = 1,
    evaluation_seed: int = 0,
    held_out: HeldOutLog | None = None,
) -> TrialResult:
    """Train ``agent`` on ``env`` for ``episodes`` episodes following ``curriculum``.

    Parameters
    ----------
    agent : MLACAgent
        The agent, built over the curriculum's initial variables.
    env : gymnasium.Env
        The environment (Box spaces); must be the one ``agent.task`` describes.
    curriculum : Curriculum or AutoCurriculum
        Phases of the variable set, or the automatic curriculum (which may go on with a copy
        of ``agent``: the agent passed in is then not the one trained last), built for a task
        with the variables of ``agent.task``.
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

    Returns
    -------
    TrialResult
    """
    check_int(episodes, "episodes", "train", low=1)
    names = (agent.task.state_names, agent.task.action_names)
    built_for = (curriculum.task.state_names, curriculum.task.action_names)
    if built_for != names:
        fail("curriculum", "train", f"built for the agent's variables {names}", built_for)
    check_int(evaluation_interval, "evaluation_interval", "train", low=0)
    if evaluation_env is not None:
        check_instance(evaluation_env, "evaluation_env", "train", gym.Env)
    record = {int(e) for e in record_episodes}
    held = held_out or HeldOutLog.disabled(episodes)
    evaluate = (
        evaluation_episodes(episodes, evaluation_interval) if evaluation_env is not None else ()
    )
    terminal_step = agent.task.transition is not None
    returns = np.zeros(episodes)
    steps = np.zeros(episodes, dtype=np.int64)
    sizes = {name: np.zeros(episodes, dtype=np.int64) for name in ("actor", "critic", "model")}
    wall = np.zeros(episodes)
    phase = np.zeros(episodes, dtype=np.int64)
    greedy = np.full(episodes, np.nan)
    trajectories: dict[int, dict[str, NDArray[np.float64]]] = {}

    observe = curriculum.records_steps
    for episode in range(1, episodes + 1):
        started = time.perf_counter()
        # Algorithm 1 l.3-7: expand the function approximators at a phase boundary, then purge;
        # an automatic curriculum may also go on with another agent (a try, or a revert).
        agent = curriculum.begin_episode(agent, episode, rng, episodes - episode + 1)
        agent.set_hold(curriculum.holds(episode))
        agent.exploration_interval = curriculum.exploration_interval(episode)
        fraction = curriculum.exploration_fraction(episode)
        agent.exploration_fraction = (
            agent.config.exploration_fraction if fraction is None else fraction
        )
        # l.8-10: t = 0, z_0 = 0, choose s_0.
        agent.start_episode()
        s_t, _ = env.reset(seed=env_seed if episode == 1 else None)
        s_t = np.asarray(s_t, dtype=np.float64)
        keep = episode in record
        visited, executed, policy = [s_t], [], []
        seen, deltas = [], []  # the evidence an automatic curriculum reads
        episode_return = 0.0
        t = 0
        while True:
            a_t = agent.act(s_t)  # l.12: a_t = pi(s_t)
            a_exec = agent.explore(a_t, t)  # l.27: perturb every j-th step
            s_tp1, _, terminated, truncated, _ = env.step(a_exec)  # l.28: transition
            s_tp1 = np.asarray(s_tp1, dtype=np.float64)
            # l.13-26: TD error, critic, plant model and actor updates, ageing, trace decay
            r_tp1 = agent.learn(s_t, a_t, a_exec, s_tp1)
            episode_return += r_tp1
            if observe:
                seen.append(s_t)
                deltas.append(agent.td_error)
            t += 1
            if keep:
                visited.append(s_tp1)
                executed.append(a_exec)
                policy.append(a_t)
            if truncated and not terminated:
                break
            if terminated:
                # The original code learns from the out-of-bounds state too and counts its
                # reward before it ends the episode (spec 4.13). That last step has no executed
                # transition, so it needs the pure dynamics.
                if terminal_step:
                    a_t = agent.act(s_tp1)
                    s_end = agent.task.transition(s_tp1, a_t)  # type: ignore[misc]
                    episode_return += agent.learn(s_tp1, a_t, a_t, s_end)
                    t += 1
                    if keep:
                        visited.append(s_end)
                        executed.append(a_t)
                        policy.append(a_t)
                break
            s_t = s_tp1
        # end of episode: purge all memories (max age, then eq. 15)
        agent.purge(rng)
        curriculum.end_episode(episode, episode_return, np.array(deltas), np.array(seen))
        # the policy the next episode starts with, measured without exploration or learning
        if episode in evaluate:
            greedy[episode - 1] = greedy_return(
                evaluation_env,  # type: ignore[arg-type]
                agent.greedy_action,
                agent.reward,
                agent.task.transition,
                evaluation_seed,
            )
        held.after_episode(episode, agent.greedy_action, agent.reward, agent.task.transition)
        returns[episode - 1] = episode_return
        steps[episode - 1] = t
        for name, mem in agent.memories().items():
            sizes[name][episode - 1] = len(mem)
        phase[episode - 1] = curriculum.phase_number(episode)
        if keep:
            trajectories[episode] = {
                "states": np.array(visited),
                "actions": np.array(executed),
                "policy_actions": np.array(policy),
            }
        wall[episode - 1] = time.perf_counter() - started

    return TrialResult(
        returns=returns,
        steps=steps,
        memory_sizes=sizes,
        wall_time=wall,
        phase=phase,
        greedy_returns=greedy,
        trajectories=trajectories,
        state_names=tuple(agent.task.state_names),
        action_names=tuple(agent.task.action_names),
        decisions=curriculum.decisions,
        **held.fields(),
    )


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
    config: ExperimentConfig, env: gym.Env[Any, Any], agent_rng: np.random.Generator
) -> tuple[TaskSpec, Curriculum | AutoCurriculum, MLACAgent]:
    """The task, curriculum (checked against the task) and agent of ``config`` on ``env``."""
    assert config.agent is not None and config.curriculum is not None  # _check_mlac_config
    task = TaskSpec.from_env(env)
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


def run_trial(
    config: ExperimentConfig,
    seed: np.random.SeedSequence,
    *,
    record_episodes: Iterable[int] | None = None,
) -> TrialResult:
    """Run one trial of ``config``: build env, agent and curriculum, then :func:`train`.

    A pure function of (config, seed): the agent's Generator (random initial actions,
    exploration), the trial's Generator (expansions, purges), the env's reset seed and the
    greedy evaluation's reset seed are all derived from ``seed``. The greedy evaluation
    (``config.evaluation_interval``) runs on a second env and changes nothing else.

    Parameters
    ----------
    config : ExperimentConfig
    seed : numpy.random.SeedSequence
        The trial's seed.
    record_episodes : iterable of int, optional
        1-based episodes to record; ``config.record_episodes`` when None.

    Returns
    -------
    TrialResult
    """
    _check_mlac_config(config, "run_trial")
    check_instance(seed, "seed", "run_trial", np.random.SeedSequence)
    env = make_env(config)
    eval_env = make_env(config) if config.evaluation_interval else None
    held_out = held_out_log(config)
    try:
        _, curriculum, agent = _build(config, env, np.random.default_rng(child_seed(seed, 0)))
        train_rng = np.random.default_rng(child_seed(seed, 1))
        env_seed = int(child_seed(seed, 2).generate_state(1)[0])
        return train(
            agent,
            env,
            curriculum,
            config.episodes,
            train_rng,
            record_episodes=config.record_episodes if record_episodes is None else record_episodes,
            env_seed=env_seed,
            evaluation_env=eval_env,
            evaluation_interval=config.evaluation_interval,
            evaluation_seed=int(child_seed(seed, 3).generate_state(1)[0]),
            held_out=held_out,
        )
    finally:
        env.close()
        if eval_env is not None:
            eval_env.close()
        if held_out is not None:
            held_out.close()


def held_out_log(config: ExperimentConfig) -> HeldOutLog | None:
    """The held-out evaluation of ``config``'s ``[evaluation]`` table, on an env of its own.

    None without the table. The starts come from the table's seed alone, so every trial (and
    every agent on the same env) is flown from the same ones.
    """
    table = config.evaluation
    if table is None:
        return None
    starts = held_out_starts(config, table)
    due = evaluation_episodes(config.episodes, table.interval)
    return HeldOutLog(make_env(config), starts, config.episodes, due)
