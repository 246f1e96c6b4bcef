"""Which training episodes run as one compiled call, and the call's plumbing.

:func:`compiled_episode` runs an episode of :func:`flexhdp.mlac.episode.run_episode` through
:func:`~flexhdp.mlac.episode_kernel.episode_steps` where the kernels reproduce every part of it,
and returns None otherwise, for the Python loop: an env other than flexhdp's own plants behind
``gymnasium.make``'s wrappers (:func:`~flexhdp.envs.compiled.compiled_plant`), a task whose reward
is not exactly :class:`~flexhdp.envs.QuadraticReward` or whose pure dynamics are not the env's
own, the global plant model, ``update_order = "paper"``, the look-ahead, imagined or mirrored
transitions, an actor short of k samples (``act`` then draws random actions) and a recorded
episode (the trajectory is the loop's).

The exploration's draws are made before the call from the agent's stream, as many as the
longest episode could use; afterwards the stream is put back and advanced by the draws the
episode used, so it stands where the loop would have left it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from flexhdp._validation import describe, fail
from flexhdp.envs.compiled import CompiledPlant, compiled_plant
from flexhdp.llr import LLR
from flexhdp.llr.records import VIEW_N_LIVE
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.episode_kernel import episode_steps
from flexhdp.mlac.learn_kernel import (
    BAD_ACTOR_QUERY,
    BAD_MODEL_QUERY,
    BAD_PLANT,
    EPISODE_DONE,
    NEED_SLOT,
    EpisodeConstants,
)
from flexhdp.mlac.learning import fail_step
from flexhdp.mlac.targets import terms_before_updates, value_at_measured
from flexhdp.mlac.task import quadratic_weights

__all__ = ["compiled_episode"]

#: An episode's return, steps, the TD errors and states it recorded.
CompiledRun = tuple[float, int, np.ndarray, np.ndarray]


def _constants(agent: MLACAgent, env: gym.Env[Any, Any], observe: bool) -> EpisodeConstants | None:
    """What the kernel's steps share, or None where the Python loop must run the episode."""
    plant = compiled_plant(env)
    weights = quadratic_weights(agent.task.reward_function)
    transition = agent.task.transition
    if (
        plant is None
        or weights is None
        or not isinstance(agent.model, LLR)
        or (transition is not None and not _own_dynamics(transition, plant))
        or len(agent.actor) < agent.actor.k
    ):
        return None
    # the parts of the step MLACAgent chose when it was built, and this episode's settings
    if not (
        agent._lookahead is None
        and agent._imagining is None
        and agent._mirror is None
        and agent._gradient_terms is terms_before_updates
    ):
        return None
    v, settings = agent._vars, agent._settings
    explore = (settings.exploration_fraction * v.a_half, v.a_low, v.a_high)
    rates = (
        agent.gamma,
        agent.alpha_critic,
        agent.alpha_actor,
        agent.gamma * agent.lambda_,
        agent.task.dt,
        agent.eps_pm,
    )
    switches = (
        agent._learn_actor,
        agent._learn_critic,
        agent._counterfactual,
        agent._v_next is value_at_measured,
        transition is not None,
        observe,
    )
    return (
        (v.s_idx, v.a_idx, v.m_idx),
        v.next_state_arrays(),
        weights,
        v.zero_action,
        explore,
        settings.exploration_interval,
        rates,
        switches,
        agent.actor_step_bound,
        plant,
    )


def _own_dynamics(transition: Any, plant: CompiledPlant) -> bool:
    """Whether the task's pure dynamics are the transition of a plant with the same kernel,
    parameters and attitude as ``plant`` (the env's own, or a copy's: a copied agent's task
    holds its copy of the env)."""
    owner = getattr(transition, "__self__", None)
    if owner is None or transition != getattr(owner, "transition", None):
        return False
    own = compiled_plant(owner)
    return (
        own is not None
        and own[0] == plant[0]
        and own[2] == plant[2]
        and np.array_equal(own[1], plant[1])
    )


def compiled_episode(
    agent: MLACAgent, env: gym.Env[Any, Any], s_0: np.ndarray, observe: bool
) -> CompiledRun | None:
    """The episode from ``s_0`` as one compiled call (a few where a memory fills up):
    ``(return, steps, TD errors, states)`` as :func:`~flexhdp.mlac.episode.run_episode` records
    them; None where the Python loop must run it."""
    k = _constants(agent, env, observe)
    if k is None:
        return None
    horizon, n_s = k[9][3], s_0.shape[0]
    rng = agent.rng
    stream = rng.bit_generator.state
    draws = rng.standard_normal((max(0, (horizon - 1) // k[5]), k[0][1].shape[0]))
    seen = np.empty((horizon if observe else 0, n_s))
    deltas = np.empty(horizon if observe else 0)
    carry = (np.ascontiguousarray(s_0, dtype=np.float64), 0, 0.0, 0, False, float("nan"))
    model = agent.model
    assert isinstance(model, LLR)  # _constants made sure
    status = NEED_SLOT
    while status == NEED_SLOT:
        # fresh views each call: each has a free slot, and settling may have rebuilt an index
        views = (agent.actor.kernel_view(), agent.critic.kernel_view(), model.kernel_view())
        status, carry, added, n_live = episode_steps(views, k, carry, draws, seen, deltas)
        for memory, n, live in zip(
            (agent.actor, agent.critic, model),
            added,
            (views[0][VIEW_N_LIVE], n_live, views[2][VIEW_N_LIVE]),
            strict=True,
        ):
            memory.settle(n, live)
    # the agent's stream as the loop leaves it: the draws the episode used, and no more
    rng.bit_generator.state = stream
    rng.standard_normal((carry[3], draws.shape[1]))
    agent.td_error = carry[5]
    if status != EPISODE_DONE:
        _failed(agent, env, status, carry)
    _, t, total, _, terminal, _ = carry
    if not observe:
        return total, t, np.array([]), np.array([])
    n = t - int(terminal)  # the step from the out-of-bounds state is not recorded
    return total, t, deltas[:n].copy(), seen[:n].copy()


def _failed(agent: MLACAgent, env: gym.Env[Any, Any], status: int, carry: Any) -> None:
    """Raise the error the Python loop raises at the step ``carry`` stands at."""
    s_t, t = carry[0], carry[1]
    if status == BAD_PLANT:
        # the step again up to the plant, which raises its own error (the ages the kernel reset
        # are reset again, to the same 0; the stream stands at this step's draw)
        step = agent.act(s_t)
        a_exec = step.action if carry[4] else agent.explore(step.action, t)
        for a in (a_exec, step.action):  # the executed step, then the counterfactual one
            env.unwrapped.transition(s_t, a)  # type: ignore[attr-defined]
        fail("action", "MLACAgent.learn", "a step the plant takes", describe(a_exec))
    if status in (BAD_ACTOR_QUERY, BAD_MODEL_QUERY):
        fail("x", "LLR.query", "finite", describe(s_t))
    fail_step(status, (s_t,))
