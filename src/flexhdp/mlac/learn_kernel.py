"""The learning step of :mod:`flexhdp.mlac.episode_kernel`'s compiled episode: ``learn`` on the
memories' kernel views.

:func:`learn_step` is :meth:`MLACAgent.learn <flexhdp.mlac.agent.MLACAgent.learn>`'s steps 2-10
and 12 for the agents the compiled episode runs (an LLR plant model, a quadratic reward, the
policy gradient's terms from the memories before the updates), in its order: the reward, the
learning transition (:mod:`flexhdp.mlac.transition`), the plant model's prediction and insertion
(:mod:`flexhdp.mlac.learning`), the critic's part (:func:`~flexhdp.mlac.step_kernels.critic_step`),
the actor's (:func:`~flexhdp.mlac.step_kernels.actor_step`) and the model's ageing. Each helper is
its Python counterpart operation for operation, so the numbers are the same bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._types import Array, Index
from flexhdp.envs.compiled import CompiledPlant, plant_step
from flexhdp.envs.reward import quadratic_reward_kernel
from flexhdp.llr._updates import add_scalar
from flexhdp.llr.kernels import ADDED, try_insert
from flexhdp.llr.records import (
    ARR_AGES,
    FIT_K,
    VIEW_COUNT,
    VIEW_FIT,
    VIEW_INDEX,
    VIEW_INSERT,
    VIEW_MAP,
    VIEW_N_LIVE,
    VIEW_SAMPLES,
    MemoryView,
)
from flexhdp.mlac.equations import squared_norm
from flexhdp.mlac.step_kernels import (
    BAD_SAMPLE,
    STEP_DONE,
    actor_step,
    critic_step,
    next_state_kernel,
    query,
    reset_neighbours,
)
from flexhdp.mlac.task import RewardWeights
from flexhdp.mlac.variables import NextStateArrays

__all__ = [
    "BAD_ACTOR_QUERY",
    "BAD_MODEL_QUERY",
    "BAD_PLANT",
    "EPISODE_DONE",
    "NEED_SLOT",
    "EpisodeConstants",
    "learn_step",
]

# What a call returns as its status, beside step_kernels' failure codes of the critic's and the
# actor's part (BAD_STATE, BAD_NEXT_STATE, BAD_TARGET, BAD_INCREMENT, BAD_SAMPLE, STALE_QUERY).
#: The episode ended: the env terminated (after the step from the out-of-bounds state) or
#: truncated.
EPISODE_DONE = 0
#: A memory has no free slot for the next step: settle the samples and call again.
NEED_SLOT = 21
#: The plant rejected the state or the action of the returned step (nothing of it learned).
BAD_PLANT = 22
#: The actor's query at s_t was not finite.
BAD_ACTOR_QUERY = 23
#: The plant model's query was not finite.
BAD_MODEL_QUERY = 24

#: What every step of an episode shares, in this order: the active indices ``(s_idx, a_idx,
#: m_idx)``; :meth:`ActiveVariables.next_state_arrays
#: <flexhdp.mlac.variables.ActiveVariables.next_state_arrays>`; the quadratic reward's weights;
#: the full action with every inactive action at 0; the exploration ``(sigma, low, high)`` over
#: the active actions and its interval j; ``(gamma, alpha_cr, alpha_ac, gamma lambda, dt,
#: eps_pm)``; the switches ``(actor learns, critic learns, counterfactual transition, TD target
#: at the measured state, the step from the out-of-bounds state, record the steps)``; the actor's
#: step bound; the plant (:data:`~flexhdp.envs.compiled.CompiledPlant`).
EpisodeConstants = tuple[
    tuple[Index, Index, Index],
    NextStateArrays,
    RewardWeights,
    Array,
    tuple[Array, Array, Array],
    int,
    tuple[float, float, float, float, float, float],
    tuple[bool, bool, bool, bool, bool, bool],
    Array,
    CompiledPlant,
]


@numba.njit(cache=True)
def _wrap(next_state: NextStateArrays, d: Array) -> Array:
    # ActiveVariables.wrap, element for element
    _, _, p_idx, p_len, p_low = next_state
    for r in range(p_idx.shape[0]):
        i = p_idx[r]
        d[i] = np.mod(d[i] - p_low[r], p_len[r]) + p_low[r]
    return d


@numba.njit(cache=True)
def _model_input(s_full: Array, m_idx: Index, a: Array) -> Array:
    # ActiveVariables.model_input: the model's input states of s_t, then the active action
    n_m = m_idx.shape[0]
    x = np.empty(n_m + a.shape[0])
    for i in range(n_m):
        x[i] = s_full[m_idx[i]]
    x[n_m:] = a
    return x


@numba.njit(cache=True)
def _same(a_exec: Array, a_t: Array) -> bool:
    # transition.same_action: equal entry by entry (numba has no all() over a generator)
    for i in range(a_t.shape[0]):  # noqa: SIM110
        if a_exec[i] != a_t[i]:
            return False
    return True


@numba.njit(cache=True)
def _insert_model_sample(
    model: MemoryView,
    next_state: NextStateArrays,
    x_l: Array,
    q_idx: Index,
    q_dist: Array,
    s_hat_l: Array,
    s: Array,
    s_true: Array,
    eps_pm: float,
) -> int:
    # learning.insert_model_sample (step 8): the insertion kernel's status, or REJECTED (0)
    count = model[VIEW_COUNT]
    if not (
        count < model[VIEW_FIT][FIT_K] or squared_norm(_wrap(next_state, s_hat_l - s_true)) > eps_pm
    ):
        return 0
    return try_insert(
        model[VIEW_SAMPLES],
        model[VIEW_INDEX],
        count,
        model[VIEW_MAP],
        model[VIEW_INSERT],
        x_l,
        _wrap(next_state, s_true - s),
        False,
        True,
        q_idx,
        q_dist,
    )


@numba.njit(cache=True)
def _learning_transition(
    k: EpisodeConstants, s_full: Array, a_full: Array, a_exec: Array, s_tp1: Array
) -> tuple[int, bool, Array, float, float]:
    # steps 2-3: (status, the learning action is a_t, s'_true, r_{t+1}, r_l), as
    # MLACAgent.learn's reward and transition.learning_transition's strategies
    s_desired, ws, wa = k[2]
    counterfactual, plant = k[7][2], k[9]
    r_tp1 = quadratic_reward_kernel(s_full, a_full, s_desired, ws, wa)
    if _same(a_exec, a_full):
        return STEP_DONE, True, s_tp1, r_tp1, r_tp1
    if counterfactual:
        s_next = plant_step(plant[0], s_full, a_full, plant[1], plant[2])
        status = STEP_DONE if s_next.shape[0] > 0 else BAD_PLANT
        return status, True, s_next, r_tp1, r_tp1
    return (
        STEP_DONE,
        False,
        s_tp1,
        r_tp1,
        quadratic_reward_kernel(s_full, a_exec, s_desired, ws, wa),
    )


@numba.njit(cache=True)
def _predict(
    model: MemoryView,
    k: EpisodeConstants,
    s_full: Array,
    a: Array,
    a_exec: Array,
    policy_action: bool,
) -> tuple[int, Array, Array, Array, Index, Array, Array]:
    # step 5, as learning.predict: (status, d s_hat' / d x, s_hat', then the learning action's
    # model input, neighbours, distances and s_hat')
    (s_idx, a_idx, m_idx), next_state = k[0], k[1]
    s = s_full[s_idx]
    x_pm = _model_input(s_full, m_idx, a)
    status, value, jac_pm, idx, dist = query(model, x_pm)
    if status >= 0:
        reset_neighbours(model, idx)
    s_hat = next_state_kernel(next_state, s, value)
    if status < 0 or policy_action:
        return status, jac_pm, s_hat, x_pm, idx, dist, s_hat
    x_l = _model_input(s_full, m_idx, a_exec[a_idx])
    status, value_l, _, idx, dist = query(model, x_l)
    return status, jac_pm, s_hat, x_l, idx, dist, next_state_kernel(next_state, s, value_l)


@numba.njit(cache=True)
def _learn_values(
    actor: MemoryView,
    critic: MemoryView,
    k: EpisodeConstants,
    s: Array,
    a: Array,
    a_full: Array,
    q_ac: tuple[Index, Array],
    targets: tuple[Array, Array, Array, bool],
    g_model: Array,
    r_l: float,
) -> tuple[int, float, bool, bool, int]:
    # MLACAgent._learn_values after the model's sample: the critic's part, then the actor's
    # (eq. 4 from the terms before the updates); (status, delta, actor added, critic added,
    # the critic's n_live)
    gamma, alpha_critic, alpha_actor, trace_decay, dt, _ = k[6]
    s_hat, s_hat_l, s_true, policy_action = targets
    td_real = k[7][3]
    at = s_true if td_real else s_hat_l  # V' where config.td_target says
    dv_next = np.empty((1, s.shape[0]))
    status, delta, added_critic, n_live = critic_step(
        critic,
        s,
        s_hat,
        at,
        td_real or not policy_action,
        r_l,
        gamma,
        alpha_critic,
        trace_decay,
        dt,
        dv_next,
    )
    if status != STEP_DONE or not k[7][0]:
        return status, delta, False, added_critic, n_live
    g_reward = (-k[2][2] * a_full)[k[0][1]]
    status, added_actor = actor_step(
        actor,
        s,
        a,
        q_ac[0],
        q_ac[1],
        g_reward,
        gamma,
        dv_next[0],
        g_model,
        alpha_actor,
        k[8],
        dt,
    )
    return status, delta, added_actor, added_critic, n_live


@numba.njit(cache=True)
def learn_step(
    views: tuple[MemoryView, MemoryView, MemoryView],
    k: EpisodeConstants,
    s_full: Array,
    a: Array,
    a_full: Array,
    a_exec: Array,
    q_ac: tuple[Index, Array],
    s_tp1: Array,
) -> tuple[int, float, float, tuple[bool, bool, bool], int]:
    # MLACAgent.learn, steps 2-10 and 12: (status, r_{t+1}, delta, samples added, critic n_live)
    actor, critic, model = views
    s_idx, m_idx = k[0][0], k[0][2]
    n_live = critic[VIEW_N_LIVE]
    none = (False, False, False)
    status, policy_action, s_next, r_tp1, r_l = _learning_transition(
        k, s_full, a_full, a_exec, s_tp1
    )
    if status != STEP_DONE:
        return status, r_tp1, np.nan, none, n_live
    status, jac_pm, s_hat, x_l, idx_l, dist_l, s_hat_l = _predict(
        model, k, s_full, a, a_exec, policy_action
    )
    if status < 0:
        return BAD_MODEL_QUERY, r_tp1, np.nan, none, n_live
    # 8. the plant model's sample
    s, s_true = s_full[s_idx], s_next[s_idx]
    inserted = _insert_model_sample(model, k[1], x_l, idx_l, dist_l, s_hat_l, s, s_true, k[6][5])
    if inserted < 0:
        return BAD_SAMPLE, r_tp1, np.nan, none, n_live
    added_model = inserted == ADDED
    delta, added_actor, added_critic = np.nan, False, False
    if k[7][1]:  # the critic learns (a hold may freeze it with the actor)
        targets = (s_hat, s_hat_l, s_true, policy_action)
        g_model = jac_pm[:, m_idx.shape[0] :]
        status, delta, added_actor, added_critic, n_live = _learn_values(
            actor, critic, k, s, a, a_full, q_ac, targets, g_model, r_l
        )
        if status != STEP_DONE:
            return status, r_tp1, delta, (added_actor, added_critic, added_model), n_live
    # 12. the plant model's ageing
    add_scalar(model[VIEW_SAMPLES][ARR_AGES], model[VIEW_COUNT] + int(added_model), k[6][4])
    return STEP_DONE, r_tp1, delta, (added_actor, added_critic, added_model), n_live
