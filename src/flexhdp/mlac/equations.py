"""The equations of the MLAC step as pure functions, its reductions compiled.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134: the
TD error (eq. 5), the policy gradient (eq. 4), the actor's and the critic's increments (eq. 12
and 13), the plant-model insertion rule (spec mlac_llr.md 3.2) and the critic samples whose traces
a step sets (spec 4.9). ``MLACAgent.learn`` and the compiled critic and actor steps
(:mod:`flexhdp.mlac.step_kernels`) call them in the order of the numbered steps; each can be
checked alone, and those the kernels call are compiled, so that they are the same function there
and in Python.

Why these are not numpy expressions. ``dV @ G`` and ``e @ e`` on small arrays go to the BLAS
(``dgemv``, ``ddot``), which picks its kernel by CPU at run time: an AVX-512 machine, an AVX2 one
and a forced ``OPENBLAS_CORETYPE`` sum the same products in different orders, with or without
fused multiply-adds, and the policy gradient then differs in its last bit. A learning run is
chaotic, so one such bit grows into a different trial within a few episodes. Here each sum runs
in index order, one rounded multiply and one rounded add per term (numba does not contract them
into fused multiply-adds without ``fastmath``), which is the same on every x86-64 CPU. Everything
else in the step is elementwise IEEE arithmetic, compiled LLR and plant kernels, or Python floats,
none of which the CPU can reorder.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)

__all__ = [
    "actor_increment",
    "critic_increment",
    "model_sample_needed",
    "policy_gradient",
    "squared_norm",
    "td_error",
    "with_index",
]


@numba.njit(cache=True)
def td_error(r_tp1: float, gamma: float, v_next: float, v_t: float) -> float:
    """delta = r_{t+1} + gamma V(s') - V(s_t) ([P] eq. 5), in that order of operations."""
    return r_tp1 + gamma * v_next - v_t


@numba.njit(cache=True)
def policy_gradient(
    reward_gradient: NDArray[np.float64],
    gamma: float,
    value_gradient: NDArray[np.float64],
    model_gradient: NDArray[np.float64],
) -> NDArray[np.float64]:
    """g = d rho / d a + gamma (d V / d s')^T (d s_hat' / d a) ([P] eq. 4).

    Parameters
    ----------
    reward_gradient : ndarray, shape (n_a,)
        d rho / d a at the policy action.
    gamma : float
        Discount factor.
    value_gradient : ndarray, shape (n_s,)
        d V / d s' of the critic at the predicted next state.
    model_gradient : ndarray, shape (n_s, n_a)
        d s_hat' / d a of the plant model (any strides: a column slice of the Jacobian is fine).

    Returns
    -------
    ndarray, shape (n_a,)
        The gradient, each entry ``rg[j] + gamma * sum_i dV[i] G[i, j]`` summed over i in order.
    """
    n_s, n_a = model_gradient.shape
    g = np.empty(n_a)
    for j in range(n_a):
        acc = 0.0
        for i in range(n_s):
            acc += value_gradient[i] * model_gradient[i, j]
        g[j] = reward_gradient[j] + gamma * acc
    return g


@numba.njit(cache=True)
def actor_increment(
    alpha_actor: float, gradient: NDArray[np.float64], bound: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The increment ``alpha_ac g`` of every neighbour's output in K_ac ([P] eq. 12).

    ``bound`` (``agent.actor_step_limit`` times each action's half range, or inf: unbounded,
    the paper) clips each action's entry to +-bound: a trust region on the step, applied to the
    neighbours' update and to the new sample alike. The clip is numpy's minimum and maximum, so
    that an infinite bound returns ``alpha_ac g`` itself and a NaN stays NaN (and is refused by
    the update).
    """
    n = gradient.shape[0]
    out = np.empty(n)
    for j in range(n):
        out[j] = np.maximum(np.minimum(alpha_actor * gradient[j], bound[j]), -bound[j])
    return out


@numba.njit(cache=True)
def critic_increment(alpha_critic: float, delta: float) -> float:
    """``alpha_cr delta_t`` of [P] eq. 13: every critic sample p gains it times its trace z(p)
    (the memory multiplies, over the samples with a trace)."""
    return alpha_critic * delta


@numba.njit(cache=True)
def squared_norm(e: NDArray[np.float64]) -> float:
    """``sum_i e_i^2`` in index order: the plant model's squared prediction error (spec 3.2)."""
    acc = 0.0
    for i in range(e.shape[0]):
        acc += e[i] * e[i]
    return acc


def model_sample_needed(error: NDArray[np.float64], eps_pm: float, n: int, k: int) -> bool:
    """The plant-model insertion rule (spec 3.2): while the model holds fewer than k samples
    (``n < k``), or when the squared prediction error ``||s_hat' - s'_true||^2`` exceeds eps_pm."""
    return n < k or squared_norm(error) > eps_pm


def with_index(indices: NDArray[np.int64], index: int) -> NDArray[np.int64]:
    """``indices`` followed by ``index``, as a new int64 array: the critic samples visited at s_t
    when [s_t | V_t] was added at ``index`` (all get replacing trace 1, spec 4.9)."""
    n = indices.shape[0]
    out = np.empty(n + 1, dtype=np.int64)
    out[:n] = indices
    out[n] = index
    return out
