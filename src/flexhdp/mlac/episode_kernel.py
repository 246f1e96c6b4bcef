"""A training episode of the MLAC agent on one of flexhdp's own plants, as one compiled call.

:func:`flexhdp.mlac.episode.run_episode` runs Algorithm 1 l.11-29 step by step in Python: the
actor's query in ``act``, the exploration, the env's ``step``, then ``learn``'s plant model,
critic and actor, each a call into compiled code that unpacks its memory's record first. On the
2D and the 3D quadrotor and the motor pendulum every part of a step is a kernel already, so here
the whole episode runs in :func:`episode_steps`, with the records unpacked once:

- the actor's query at s_t (:func:`flexhdp.llr.kernels.knn_fit`, the neighbours' ages reset
  while the actor learns), the action assembled as :meth:`ActiveVariables.full_action
  <flexhdp.mlac.variables.ActiveVariables.full_action>` does;
- the exploration of every j-th step, ``clip(a + sigma z)`` as
  :func:`~flexhdp.mlac.exploration.perturb` computes it, on normal draws the caller made from the
  agent's stream in the same order;
- the plant's step, termination test and truncation (:mod:`flexhdp.envs.compiled`), and the
  step from the out-of-bounds state by the pure dynamics (spec 4.13);
- ``learn``'s steps 2-10 and 12 in :meth:`MLACAgent.learn <flexhdp.mlac.agent.MLACAgent.learn>`'s
  order: the reward, the learning transition, the plant model's prediction and insertion, the
  critic's part (:func:`~flexhdp.mlac.step_kernels.critic_step`), the actor's
  (:func:`~flexhdp.mlac.step_kernels.actor_step`) and the model's ageing.

The samples a step adds are seen by the later steps' queries at the memories' new counts (the
neighbour index's buffer reaches to the count, so each answer is that of the memory with the
samples settled). A memory has free slots only up to its arrays' size: the call returns before a
step that might need one more, and the caller settles and calls again from there. The arithmetic
is the Python step's, operation for operation, so the numbers are the same bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._types import Array, Index
from flexhdp.envs.compiled import out_of_bounds, plant_step
from flexhdp.llr.records import (
    ARR_AGES,
    VIEW_COUNT,
    VIEW_N_LIVE,
    VIEW_SAMPLES,
    MemoryView,
    view_at,
)
from flexhdp.mlac.learn_kernel import (
    BAD_ACTOR_QUERY,
    BAD_PLANT,
    EPISODE_DONE,
    NEED_SLOT,
    EpisodeConstants,
    learn_step,
)
from flexhdp.mlac.step_kernels import STEP_DONE, query, reset_neighbours

__all__ = ["Carry", "episode_steps"]

#: Where an episode stands between calls: ``(s_t, t, the return so far, draws used, the step
#: from the out-of-bounds state is next, the last TD error)``.
Carry = tuple[Array, int, float, int, bool, float]


@numba.njit(cache=True)
def _explore(a: Array, z: Array, explore: tuple[Array, Array, Array]) -> Array:
    # exploration.perturb on the draw z: clip(a + sigma z) to the active actions' limits
    sigma, low, high = explore
    out = a + sigma * z
    np.minimum(out, high, out)
    np.maximum(out, low, out)
    return out


@numba.njit(cache=True)
def _has_slots(views: tuple[MemoryView, MemoryView, MemoryView]) -> bool:
    # a free slot in each memory for the sample a step may add to it (the three records are
    # of different types, so no loop over them)
    actor, critic, model = views
    return _has_slot(actor) and _has_slot(critic) and _has_slot(model)


@numba.njit(cache=True)
def _has_slot(view: MemoryView) -> bool:
    return view[VIEW_SAMPLES][ARR_AGES].shape[0] > view[VIEW_COUNT]


@numba.njit(cache=True)
def _added(
    views: tuple[MemoryView, MemoryView, MemoryView], counts: list[int]
) -> tuple[int, int, int]:
    # the samples this call wrote at each memory's free slots
    actor, critic, model = views
    return (
        counts[0] - actor[VIEW_COUNT],
        counts[1] - critic[VIEW_COUNT],
        counts[2] - model[VIEW_COUNT],
    )


@numba.njit(cache=True)
def _act(
    actor: MemoryView, k: EpisodeConstants, s_full: Array
) -> tuple[int, Array, Array, Index, Array]:
    # step 1: (status, a_t over the active actions, the full a_t, the neighbours, distances)
    (s_idx, a_idx, _), _, _, zero_action, _, _, _, switches, _, _ = k
    status, a, _, idx, dist = query(actor, s_full[s_idx])
    if switches[0] and status >= 0:  # the actor's ages reset while it learns
        reset_neighbours(actor, idx)
    a_full = zero_action.copy()
    a_full[a_idx] = a
    return status, a, a_full, idx, dist


@numba.njit(cache=True)
def _executed(
    k: EpisodeConstants,
    a: Array,
    a_full: Array,
    t: int,
    terminal: bool,
    draws: Array,
    n_draw: int,
) -> tuple[Array, int]:
    # step l.27: (a_exec, draws used), as MLACAgent.explore (every j-th step, never at t = 0
    # nor at the step from the out-of-bounds state)
    if terminal or t == 0 or t % k[5] != 0:
        return a_full, n_draw
    a_exec = a_full.copy()
    a_exec[k[0][1]] = _explore(a, draws[n_draw], k[4])
    return a_exec, n_draw + 1


@numba.njit(cache=True)
def _ends(k: EpisodeConstants, s_tp1: Array, t: int, terminal: bool) -> tuple[bool, bool]:
    # after step t - 1: (the episode ends, the step from the out-of-bounds state comes next),
    # as run_episode's terminated (then that step, where the task has the pure dynamics) and
    # truncated
    if terminal:
        return True, True
    kind, horizon = k[9][0], k[9][3]
    if out_of_bounds(kind, s_tp1):
        return not k[7][4], k[7][4]
    return t >= horizon, False


@numba.njit(cache=True)
def episode_steps(
    views: tuple[MemoryView, MemoryView, MemoryView],
    k: EpisodeConstants,
    carry: Carry,
    draws: Array,
    seen: Array,
    deltas: Array,
) -> tuple[int, Carry, tuple[int, int, int], int]:
    """The episode's steps from ``carry`` until it ends, a step fails or a memory is full.

    Parameters
    ----------
    views : tuple of MemoryView
        The actor, the critic and the LLR plant model
        (:meth:`LLR.kernel_view <flexhdp.llr.LLR.kernel_view>`).
    k : EpisodeConstants
        What the steps share.
    carry : Carry
        Where the episode stands: ``(s_0, 0, 0.0, 0, False, nan)`` for a new one.
    draws : ndarray, shape (n, n_active_actions)
        The exploration's normal draws, in order, from the agent's stream.
    seen, deltas : ndarray, shapes (horizon, n_s), (horizon,)
        Receive each step's s_t and TD error, where the switches say to record them.

    Returns
    -------
    status : int
        ``EPISODE_DONE``, ``NEED_SLOT`` or the failure of the step ``carry`` stands at.
    carry : Carry
        Where the episode stands after the steps it ran (at a failure, the failing step).
    added : tuple of int
        The samples written at the actor's, the critic's and the model's free slots.
    n_live : int
        The critic's live-trace list's new length.
    """
    s_t, t, total, n_draw, terminal, delta = carry
    actor, critic, model = views
    counts = [actor[VIEW_COUNT], critic[VIEW_COUNT], model[VIEW_COUNT]]
    n_live = critic[VIEW_N_LIVE]
    kind, tp, euler, _ = k[9]
    while True:
        now = (
            view_at(actor, counts[0], actor[VIEW_N_LIVE]),
            view_at(critic, counts[1], n_live),
            view_at(model, counts[2], model[VIEW_N_LIVE]),
        )
        carry = (s_t, t, total, n_draw, terminal, delta)
        if not _has_slots(now):
            return NEED_SLOT, carry, _added(views, counts), n_live
        status, a, a_full, q_idx, q_dist = _act(now[0], k, s_t)
        if status < 0:
            return BAD_ACTOR_QUERY, carry, _added(views, counts), n_live
        a_exec, used = _executed(k, a, a_full, t, terminal, draws, n_draw)
        s_tp1 = plant_step(kind, s_t, a_exec, tp, euler)
        if s_tp1.shape[0] == 0:
            return BAD_PLANT, carry, _added(views, counts), n_live
        status, r_tp1, step_delta, step_added, n_live = learn_step(
            now, k, s_t, a, a_full, a_exec, (q_idx, q_dist), s_tp1
        )
        for i in range(3):
            counts[i] += int(step_added[i])
        if status != STEP_DONE:
            return status, carry, _added(views, counts), n_live
        total += r_tp1
        delta = step_delta
        if k[7][5] and not terminal:
            seen[t] = s_t
            deltas[t] = delta
        t += 1
        done, terminal = _ends(k, s_tp1, t, terminal)
        s_t, n_draw = s_tp1, used
        if done:
            carry = (s_t, t, total, n_draw, terminal, delta)
            return EPISODE_DONE, carry, _added(views, counts), n_live
