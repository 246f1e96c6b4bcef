"""The critic's and the actor's part of the learning step, each one compiled call.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

Steps 4, 6, 7, 9 and the critic's 12 of :mod:`flexhdp.mlac.agent` (:func:`critic_step`) and step
10 with the actor's 12 (:func:`actor_step`) run inside compiled code on the memories'
:data:`~flexhdp.llr.records.MemoryView`, with the LLR's own kernels (the query, the insertion,
the output, trace and age updates) and the step's equations. Written in Python, these steps made
about nine calls into compiled code and fifty Python function calls a step, each paying its
dispatch; here each part is one dispatch. The arithmetic is the Python step's, operation for
operation: every sum is a compiled loop in index order (:mod:`flexhdp.mlac.equations`) and the
rest is elementwise IEEE arithmetic, so the numbers are the same bit for bit.

A failure is a status code, which :mod:`flexhdp.mlac.learning` turns into the error that names
the input. A non-finite s_t, s_hat', TD target or actor increment is refused before anything
changes; a non-finite TD update is refused after the critic's sample and traces, where the LLR's
own ``update_by_traces`` refuses it.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._types import Array, Index
from flexhdp.llr._updates import (
    BAD_DELTA,
    UPDATED,
    add_rows_clip,
    add_scalar,
    decay_live,
    reset_ages,
    set_live,
    update_live,
)
from flexhdp.llr.kernels import ADDED, BAD_QUERY, knn_fit, try_insert
from flexhdp.llr.records import (
    ARR_AGES,
    ARR_Y,
    FIT_K,
    VIEW_BOUNDS,
    VIEW_COUNT,
    VIEW_FIT,
    VIEW_INDEX,
    VIEW_INSERT,
    VIEW_IS_LIVE,
    VIEW_LIVE,
    VIEW_MAP,
    VIEW_N_LIVE,
    VIEW_SAMPLES,
    VIEW_TRACES,
    MemoryView,
)
from flexhdp.mlac.equations import actor_increment, critic_increment, policy_gradient, td_error
from flexhdp.mlac.variables import NextStateArrays

__all__ = [
    "BAD_INCREMENT",
    "BAD_NEXT_STATE",
    "BAD_SAMPLE",
    "BAD_STATE",
    "BAD_TARGET",
    "STALE_QUERY",
    "STEP_DONE",
    "actor_step",
    "critic_step",
    "fit_at",
    "fit_into",
    "insert_by_tolerance",
    "next_state_kernel",
    "query",
    "reset_neighbours",
]

#: The part ran to its end.
STEP_DONE = 0
#: s_t is not finite: the first query refused it (nothing changed).
BAD_STATE = 1
#: s_hat' is not finite (nothing changed).
BAD_NEXT_STATE = 2
#: The TD target's state (s_hat' of the learning action, or s'_true) is not finite.
BAD_TARGET = 3
#: The update is not finite (the TD error, or the actor's increment; nothing changed).
BAD_INCREMENT = 4
#: The new sample was refused as malformed (a non-finite output).
BAD_SAMPLE = 5
#: The actor's neighbours are not those of this memory at s_t (nothing changed).
STALE_QUERY = 6


@numba.njit(cache=True)
def next_state_kernel(v: NextStateArrays, s: Array, increment: Array) -> Array:
    """s_hat' = s + the increment saturated to its bounds, wrapped: :meth:`ActiveVariables.
    next_state <flexhdp.mlac.variables.ActiveVariables.next_state>`, operation for operation
    (an unbounded increment's bounds are +-inf, which change no bit)."""
    increment_low, increment_high, p_idx, p_len, p_low = v
    out = s + np.maximum(np.minimum(increment, increment_high), increment_low)
    for r in range(p_idx.shape[0]):
        i = p_idx[r]
        out[i] = np.mod(out[i] - p_low[r], p_len[r]) + p_low[r]
    return out


@numba.njit(cache=True)
def fit_into(view: MemoryView, x: Array, value: Array, jac: Array, idx: Index, dist: Array) -> int:
    """The LLR's query kernel on the memory ``view`` at ``x``, without the age reset: the
    prediction, its Jacobian, the neighbours and their distances into the given arrays; the
    kernel's status (< 0: ``x`` is not finite)."""
    return knn_fit(
        view[VIEW_SAMPLES],
        view[VIEW_INDEX],
        view[VIEW_COUNT],
        view[VIEW_MAP],
        view[VIEW_FIT],
        x,
        value,
        jac,
        idx,
        dist,
    )


@numba.njit(cache=True)
def fit_at(view: MemoryView, x: Array, value: Array, jac: Array) -> int:
    """One query of the memory ``view`` at ``x`` that resets no age and keeps no neighbours:
    the prediction into ``value`` and its Jacobian into ``jac``; the kernel's status (< 0: ``x``
    is not finite)."""
    kk = min(view[VIEW_FIT][FIT_K], view[VIEW_COUNT])
    return fit_into(view, x, value, jac, np.empty(kk, np.int64), np.empty(kk))


@numba.njit(cache=True)
def query(view: MemoryView, x: Array) -> tuple[int, Array, Array, Index, Array]:
    """One query of the memory ``view`` at ``x``, as ``LLR.query_unchecked`` without the age
    reset: ``(status, value, jacobian, neighbours, distances)`` in new arrays."""
    kk = min(view[VIEW_FIT][FIT_K], view[VIEW_COUNT])
    m = view[VIEW_SAMPLES][ARR_Y].shape[1]
    value = np.empty(m)
    jac = np.empty((m, x.shape[0]))
    idx = np.empty(kk, np.int64)
    dist = np.empty(kk)
    status = fit_into(view, x, value, jac, idx, dist)
    return status, value, jac, idx, dist


@numba.njit(cache=True)
def reset_neighbours(view: MemoryView, idx: Index) -> None:
    """The ages of a query's neighbours ``idx`` set to 0 (``LLR.reset_age``)."""
    reset_ages(view[VIEW_SAMPLES][ARR_AGES], view[VIEW_COUNT], idx)


@numba.njit(cache=True)
def _value(view: MemoryView, x: Array, jac: Array) -> tuple[int, float]:
    # one critic query at x (no age reset): (status, V)
    value = np.empty(1)
    status = fit_at(view, x, value, jac)
    return status, value[0]


@numba.njit(cache=True)
def insert_by_tolerance(view: MemoryView, x: Array, y: Array, q_idx: Index, q_dist: Array) -> int:
    """[x | y] into ``view`` by the tolerance rule (the actor's and the critic's), reusing the
    query at ``x`` (its neighbours ``q_idx``, ``q_dist``): the insertion kernel's status."""
    return try_insert(
        view[VIEW_SAMPLES],
        view[VIEW_INDEX],
        view[VIEW_COUNT],
        view[VIEW_MAP],
        view[VIEW_INSERT],
        x,
        y,
        True,
        True,
        q_idx,
        q_dist,
    )


@numba.njit(cache=True)
def critic_step(
    view: MemoryView,
    s: Array,
    s_hat: Array,
    target: Array,
    at_target: bool,
    r_l: float,
    gamma: float,
    alpha_critic: float,
    trace_decay: float,
    dt: float,
    dv_next: Array,
) -> tuple[int, float, bool, int]:
    """Steps 4, 6, 7, 9 and the critic's 12: query, TD error (eq. 5), sample, traces, eq. 13.

    Parameters
    ----------
    view : MemoryView
        The critic (:meth:`LLR.kernel_view <flexhdp.llr.LLR.kernel_view>`).
    s : ndarray, shape (n,)
        s_t over the active states.
    s_hat : ndarray, shape (n,)
        s_hat' of the policy action: V' and dV/ds' are read there (step 6).
    target : ndarray, shape (n,)
        Where V' of the TD target is read instead, when ``at_target``: s_hat' of the learning
        action or s'_true (:mod:`flexhdp.mlac.targets`); ignored otherwise.
    at_target : bool
    r_l, gamma, alpha_critic, trace_decay, dt : float
        The learning transition's reward, gamma, alpha_cr, gamma lambda and the step's dt.
    dv_next : ndarray, shape (1, n)
        Receives dV/ds' at ``s_hat`` (the actor's gradient term, eq. 4).

    Returns
    -------
    status : int
        ``STEP_DONE`` or a failure code: nothing changed, except with ``BAD_INCREMENT`` (a
        non-finite TD update, refused after the sample and its traces, as the LLR's own
        update refuses it) and ``BAD_SAMPLE`` (which a finite V_t cannot give).
    delta : float
        The TD error.
    added : bool
        Whether [s_t | V_t] was written at the view's free slot.
    n_live : int
        The new length of the live-trace list.
    """
    samples = view[VIEW_SAMPLES]
    count = view[VIEW_COUNT]
    n_live = view[VIEW_N_LIVE]
    k = view[VIEW_FIT][FIT_K]
    kk = min(k, count)
    n = s.shape[0]
    # 6 before 4, so that a non-finite s_hat' changes nothing (no query of 6 changes anything)
    status, v_next = _value(view, s_hat, dv_next)
    if status < 0:
        return BAD_NEXT_STATE, 0.0, False, n_live
    if at_target:
        status, v_next = _value(view, target, np.empty((1, n)))
        if status < 0:
            return BAD_TARGET, 0.0, False, n_live
    # 4. V_t and the neighbours K_cr, their ages reset in the query
    v_t = np.empty(1)
    idx = np.empty(kk, np.int64)
    dist = np.empty(kk)
    status = fit_into(view, s, v_t, np.empty((1, n)), idx, dist)
    if status < 0:
        return BAD_STATE, 0.0, False, n_live
    reset_neighbours(view, idx)
    # 7. the TD error (eq. 5)
    delta = td_error(r_l, gamma, v_next, v_t[0])
    step = np.empty(1)
    step[0] = critic_increment(alpha_critic, delta)
    # 9. the sample [s_t | V_t], the replacing traces of K_cr and of it, the update (eq. 13)
    inserted = insert_by_tolerance(view, s, v_t, idx, dist)
    if inserted < 0:  # BAD_X, BAD_Y or BAD_QUERY (the kernel's negative codes)
        return BAD_SAMPLE, delta, False, n_live
    added = inserted == ADDED
    visited = idx
    if added:
        visited = np.empty(kk + 1, np.int64)
        visited[:kk] = idx
        visited[kk] = count
        count += 1
    traces = view[VIEW_TRACES]
    live = view[VIEW_LIVE]
    n_live = set_live(traces, view[VIEW_IS_LIVE], live, n_live, count, visited, 1.0)
    # (a non-finite step is refused by the update, after the sample and its traces, as
    # LLR.update_by_traces would: the count decides whether there is an update at all)
    if count >= k and not update_live(
        samples[ARR_Y], traces, live, n_live, step, view[VIEW_BOUNDS]
    ):
        return BAD_INCREMENT, delta, added, n_live
    # 12. the critic's ageing and trace decay
    add_scalar(samples[ARR_AGES], count, dt)
    decay_live(traces, live, n_live, trace_decay)
    return STEP_DONE, delta, added, n_live


@numba.njit(cache=True)
def actor_step(
    view: MemoryView,
    s: Array,
    a: Array,
    q_idx: Index,
    q_dist: Array,
    g_reward: Array,
    gamma: float,
    g_value: Array,
    g_model: Array,
    alpha_actor: float,
    bound: Array,
    dt: float,
) -> tuple[int, bool]:
    """Step 10 and the actor's 12: eq. 4, the neighbours' update (eq. 12), the new sample.

    Parameters
    ----------
    view : MemoryView
        The actor (:meth:`LLR.kernel_view <flexhdp.llr.LLR.kernel_view>`).
    s, a : ndarray, shapes (n,), (m,)
        s_t and a_t over the active variables.
    q_idx, q_dist : ndarray, shape (min(k, N),)
        The actor's neighbours K_ac at s_t and their distances (the query of step 1).
    g_reward, g_value, g_model : ndarray, shapes (m,), (n,), (n, m)
        d rho / d a, dV/ds' and G = d s_hat' / d a.
    gamma, alpha_actor : float
    bound : ndarray, shape (m,)
        The trust region of the step per action (``inf``: eq. 12 as the paper writes it).
    dt : float
        Every sample ages by ``dt`` (0: no ageing, the imagined steps).

    Returns
    -------
    status : int
        ``STEP_DONE``, ``BAD_INCREMENT`` or ``STALE_QUERY`` (nothing changed), or
        ``BAD_SAMPLE``.
    added : bool
        Whether [s_t | clip(a_t + alpha_ac g)] was written at the view's free slot.
    """
    samples = view[VIEW_SAMPLES]
    count = view[VIEW_COUNT]
    g = policy_gradient(g_reward, gamma, g_value, g_model)
    increment = actor_increment(alpha_actor, g, bound).reshape(1, g.shape[0])
    updated = add_rows_clip(samples[ARR_Y], count, q_idx, increment, view[VIEW_BOUNDS])
    if updated != UPDATED:
        return BAD_INCREMENT if updated == BAD_DELTA else STALE_QUERY, False
    y_new = a + increment[0]
    inserted = insert_by_tolerance(view, s, y_new, q_idx, q_dist)
    if inserted == BAD_QUERY:
        return STALE_QUERY, False
    if inserted < 0:  # BAD_X or BAD_Y
        return BAD_SAMPLE, False
    added = inserted == ADDED
    if added:
        count += 1
    if dt > 0.0:
        add_scalar(samples[ARR_AGES], count, dt)
    return STEP_DONE, added
