"""The imagined transitions of one real step as one compiled call (``[agent.imagination]``).

:meth:`Imagination.run <flexhdp.mlac.imagination.Imagination.run>` makes ``per_step`` (and
``at_target``) imagined transitions after each real step. In Python each one is about six
queries and updates of the three memories, each a dispatch into compiled code, with the Python
between them: in ``flexhdp-ffa-any-start`` they took most of a trial. Where the agent has the
paper's plant model (an LLR memory), a quadratic reward (eq. 18, every flexhdp task's) and the
policy gradient's terms from the memories before the updates (``update_order = "code"``), all of
them run here, in :func:`imagined_transitions`, on the memories' kernel views, with the kernels
the real step uses: the LLR's query and insertion, the step's equations, the look-ahead
(:func:`~flexhdp.mlac.lookahead.lookahead_kernel`) and the actor's update
(:func:`~flexhdp.mlac.step_kernels.actor_step`). The imagined states are drawn before the call,
from the same stream in the same order.

A transition may add a sample to the actor and to the critic. The later queries of the same call
see it: the kernel queries the memory at its new count (:func:`~flexhdp.llr.records.
view_at_count`), and the neighbour index's buffer reaches to the count, so every answer is the
one the Python loop gets after the memory settled the sample (the index changes the speed of a
search, never its result). A memory has free slots for the samples only up to its arrays' size;
the call stops before a transition that might need another, and the caller settles and calls
again from there. The arithmetic is the Python loop's, operation for operation, so the numbers
are the same bit for bit (the look-ahead's products are BLAS's either way).
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._types import Array, Index
from flexhdp.envs.reward import quadratic_reward_kernel
from flexhdp.llr._updates import UPDATED, add_rows_clip
from flexhdp.llr.kernels import ADDED
from flexhdp.llr.records import (
    ARR_AGES,
    ARR_Y,
    FIT_K,
    VIEW_BOUNDS,
    VIEW_COUNT,
    VIEW_FIT,
    VIEW_SAMPLES,
    MemoryView,
    view_at_count,
)
from flexhdp.mlac.equations import critic_increment, td_error
from flexhdp.mlac.lookahead import lookahead_kernel
from flexhdp.mlac.step_kernels import (
    BAD_INCREMENT,
    BAD_SAMPLE,
    STEP_DONE,
    actor_step,
    fit_at,
    insert_by_tolerance,
    next_state_kernel,
    query,
)
from flexhdp.mlac.task import RewardWeights
from flexhdp.mlac.variables import NextStateArrays

__all__ = [
    "BAD_ACTOR_QUERY",
    "BAD_CRITIC_QUERY",
    "BAD_LOOKAHEAD",
    "BAD_MODEL_QUERY",
    "BAD_NEXT_VALUE",
    "Rates",
    "imagined_transitions",
]

# Failure codes beside step_kernels' STEP_DONE, BAD_INCREMENT, BAD_SAMPLE and STALE_QUERY (which
# the actor's update returns): the query whose input was not finite.
#: The actor's query at s~.
BAD_ACTOR_QUERY = 11
#: The plant model's query at (s~, a~).
BAD_MODEL_QUERY = 12
#: The critic's query at s~'.
BAD_NEXT_VALUE = 13
#: The critic's query at s~.
BAD_CRITIC_QUERY = 14
#: A query of the look-ahead's later steps.
BAD_LOOKAHEAD = 15

#: (gamma, alpha_cr, alpha_ac): the discount and the episode's learning rates.
Rates = tuple[float, float, float]
#: What every transition of a step shares, in this order: the real step's full state s_t (the
#: inactive states of every s~); :meth:`Lookahead.kernel_indices
#: <flexhdp.mlac.lookahead.Lookahead.kernel_indices>` (without a look-ahead its pairs may be
#: empty); :meth:`ActiveVariables.next_state_arrays
#: <flexhdp.mlac.variables.ActiveVariables.next_state_arrays>`; the quadratic reward's weights
#: (:func:`~flexhdp.mlac.task.quadratic_weights`); :data:`Rates`; whether the critic and whether
#: the actor learn; the look-ahead's H (1: eq. 4); the actor's step bound this episode.
Shared = tuple[
    Array, tuple[Index, ...], NextStateArrays, RewardWeights, Rates, tuple[bool, bool], int, Array
]


@numba.njit(cache=True)
def _has_slot(view: MemoryView, count: int) -> bool:
    # a free slot at ``count`` for a new sample
    return view[VIEW_SAMPLES][ARR_AGES].shape[0] > count


@numba.njit(cache=True)
def _predict(
    model: MemoryView,
    m_idx: Index,
    next_state: NextStateArrays,
    s_full: Array,
    s: Array,
    a: Array,
) -> tuple[int, Array, Array]:
    # step 3: (status, G = d s~' / d a, s~' = s~ + model(s~, a~)), as learning.predict
    n_m = m_idx.shape[0]
    x = np.empty(n_m + a.shape[0])
    x[:n_m] = s_full[m_idx]
    x[n_m:] = a
    n_out = model[VIEW_SAMPLES][ARR_Y].shape[1]
    value = np.empty(n_out)
    jac = np.empty((n_out, x.shape[0]))
    if fit_at(model, x, value, jac) < 0:
        return BAD_MODEL_QUERY, jac, value
    return STEP_DONE, jac[:, n_m:], next_state_kernel(next_state, s, value)


@numba.njit(cache=True)
def _learn_value(
    critic: MemoryView, s: Array, r: float, v_next: float, gamma: float, alpha_critic: float
) -> tuple[int, bool]:
    # step 5's critic part, as learning.update_critic_without_traces: (status, sample added)
    status, v_s, _, idx, dist = query(critic, s)
    if status < 0:
        return BAD_CRITIC_QUERY, False
    delta = td_error(r, gamma, v_next, v_s[0])
    inserted = insert_by_tolerance(critic, s, v_s, idx, dist)
    if inserted < 0:
        return BAD_SAMPLE, False
    added = inserted == ADDED
    count = critic[VIEW_COUNT]
    visited = idx
    if added:
        visited = np.empty(idx.shape[0] + 1, np.int64)
        visited[:-1] = idx
        visited[-1] = count
        count += 1
    if count < critic[VIEW_FIT][FIT_K]:
        return STEP_DONE, added
    step = np.empty((1, 1))
    step[0, 0] = critic_increment(alpha_critic, delta)
    if (
        add_rows_clip(critic[VIEW_SAMPLES][ARR_Y], count, visited, step, critic[VIEW_BOUNDS])
        != UPDATED
    ):
        return BAD_INCREMENT, added
    return STEP_DONE, added


@numba.njit(cache=True)
def _transition(
    views: tuple[MemoryView, MemoryView, MemoryView], s: Array, shared: Shared
) -> tuple[int, bool, bool]:
    # one imagined transition from the active state s: (status, actor added, critic added)
    actor, critic, model = views
    s_t, indices, next_state, weights, rates, learn, horizon, bound = shared
    s_idx, a_idx = indices[0], indices[1]
    gamma, alpha_critic, alpha_actor = rates
    s_full = s_t.copy()
    s_full[s_idx] = s
    # 2. a~ = pi(s~), the neighbours kept for eq. 12
    status, a, _, q_idx, q_dist = query(actor, s)
    if status < 0:
        return BAD_ACTOR_QUERY, False, False
    a_full = np.zeros(weights[2].shape[0])
    a_full[a_idx] = a
    # 3. s~' and G; V' and dV/ds' at s~' (the same in either td_target: nothing was measured)
    status, g_model, s_hat = _predict(model, indices[2], next_state, s_full, s, a)
    if status != STEP_DONE:
        return status, False, False
    v_next = np.empty(1)
    dv_next = np.empty((1, s.shape[0]))
    if fit_at(critic, s_hat, v_next, dv_next) < 0:
        return BAD_NEXT_VALUE, False, False
    added_critic = False
    if learn[0]:
        # 4-5. r~ = rho(s~, a~) and the critic's trace-free TD update
        r = quadratic_reward_kernel(s_full, a_full, weights[0], weights[1], weights[2])
        status, added_critic = _learn_value(critic, s, r, v_next[0], gamma, alpha_critic)
        if status != STEP_DONE or not learn[1]:
            return status, False, added_critic
    elif not learn[1]:
        return STEP_DONE, False, False
    # 5. the actor's update by eq. 4 (or the look-ahead's terms), on the critic as it now is
    g_reward = (-weights[2] * a_full)[a_idx]
    g_value = dv_next[0]
    if horizon > 1:
        now = view_at_count(critic, critic[VIEW_COUNT] + int(added_critic))
        first = (g_reward, g_model, s_hat)
        failed, g_reward, g_value, g_model = lookahead_kernel(
            model, now, horizon, gamma, indices, next_state, weights, s_full.copy(), a_full, first
        )
        if failed:
            return BAD_LOOKAHEAD, False, added_critic
    status, added_actor = actor_step(
        actor, s, a, q_idx, q_dist, g_reward, gamma, g_value, g_model, alpha_actor, bound, 0.0
    )
    return status, added_actor, added_critic


@numba.njit(cache=True)
def imagined_transitions(
    views: tuple[MemoryView, MemoryView, MemoryView],
    states: Array,
    start: int,
    shared: Shared,
) -> tuple[int, int, int, int]:
    """The imagined transitions from ``states[start:]``, in order, until one fails or a memory
    has no free slot left.

    Parameters
    ----------
    views : tuple of MemoryView
        The actor, the critic and the LLR plant model
        (:meth:`LLR.kernel_view <flexhdp.llr.LLR.kernel_view>`, each with a free slot).
    states : ndarray, shape (n_transitions, n)
        The imagined states s~ over the active states, drawn by the caller.
    start : int
        The first row to imagine from.
    shared : tuple
        What the transitions share (:data:`Shared`).

    Returns
    -------
    stop : int
        The row at which it stopped: ``len(states)`` when every transition ran, else the
        transition that failed or that needs a free slot.
    status : int
        ``STEP_DONE`` (all ran, or a slot is needed), or the failure code of row ``stop``.
    actor_added, critic_added : int
        How many samples it wrote at the actor's and the critic's free slots.
    """
    actor, critic, model = views
    n_actor = actor[VIEW_COUNT]
    n_critic = critic[VIEW_COUNT]
    for i in range(start, states.shape[0]):
        if not (_has_slot(actor, n_actor) and _has_slot(critic, n_critic)):
            return i, STEP_DONE, n_actor - actor[VIEW_COUNT], n_critic - critic[VIEW_COUNT]
        now = (view_at_count(actor, n_actor), view_at_count(critic, n_critic), model)
        status, added_actor, added_critic = _transition(now, states[i], shared)
        n_actor += int(added_actor)
        n_critic += int(added_critic)
        if status != STEP_DONE:
            return i, status, n_actor - actor[VIEW_COUNT], n_critic - critic[VIEW_COUNT]
    return states.shape[0], STEP_DONE, n_actor - actor[VIEW_COUNT], n_critic - critic[VIEW_COUNT]
