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
from flexhdp.greedy import evaluation_episodes, greedy_return
from flexhdp.held_out.log import HeldOutLog
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.auto_curriculum import AutoCurriculum
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.results.trial_result import HELD_OUT_CURVES, TrialResult
from flexhdp.trial_state import check_mlac_config, next_episodes, start_trial

__all__ = ["run_trial", "train"]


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
    evaluate = (
        evaluation_episodes(episodes, evaluation_interval) if evaluation_env is not None else ()
    )
    terminal_step = agent.task.transition is not None
    n = last - first_episode + 1
    returns = np.zeros(n)
    steps = np.zeros(n, dtype=np.int64)
    sizes = {name: np.zeros(n, dtype=np.int64) for name in ("actor", "critic", "model")}
    wall = np.zeros(n)
    phase = np.zeros(n, dtype=np.int64)
    greedy = np.full(n, np.nan)
    trajectories: dict[int, dict[str, NDArray[np.float64]]] = {}

    observe = curriculum.records_steps
    for episode in range(first_episode, last + 1):
        i = episode - first_episode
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
            greedy[i] = greedy_return(
                evaluation_env,  # type: ignore[arg-type]
                agent.greedy_action,
                agent.reward,
                agent.task.transition,
                evaluation_seed,
            )
        if held_out is not None and held_out.due(episode):
            held_out.measure(episode, agent.greedy_action, agent.reward, agent.task.transition)
        returns[i] = episode_return
        steps[i] = t
        for name, mem in agent.memories().items():
            sizes[name][i] = len(mem)
        phase[i] = curriculum.phase_number(episode)
        if keep:
            trajectories[episode] = {
                "states": np.array(visited),
                "actions": np.array(executed),
                "policy_actions": np.array(policy),
            }
        wall[i] = time.perf_counter() - started
        if after_episode is not None:
            after_episode(episode, agent)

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
        **(_held_out_fields(held_out, first_episode, last) if held_out is not None else {}),
    )


def _held_out_fields(held_out: HeldOutLog, first: int, last: int) -> dict[str, Any]:
    """The log's fields over the episodes ``first .. last`` of its trial."""
    fields = held_out.fields()
    for name in (*HELD_OUT_CURVES, "evaluation_time"):
        fields[name] = fields[name][first - 1 : last]
    return fields


def _check_train(
    agent: MLACAgent,
    curriculum: Curriculum | AutoCurriculum,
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
