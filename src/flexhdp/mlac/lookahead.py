"""The policy gradient over H steps of the learned plant model (``agent.lookahead = H``).

Eq. 4 looks one step ahead: g = d rho / d a + gamma (dV/ds')^T (d s_hat' / d a). At a fast control
rate one step moves the state by O(dt), so the action reaches a position (an altitude) only through
the critic's slope in the rates, a small difference between neighbouring values that a local
linear critic may not resolve (docs/generalisation.md measures where it does not).

With a look-ahead of H steps the action ``a`` is held for H steps of the plant model from s_t,

    s_0 = s_t,   s_{i+1} = s_i + model(s_i, a),   D_i = d s_i / d a,
    D_0 = 0,     D_{i+1} = (I + d model / d s) D_i + d model / d a,

and the gradient is that of the H-step return with the critic's value at its end,

    g = sum_{i<H} gamma^i (d rho / d a (s_i, a) + (d rho / d s (s_i, a))^T D_i)
        + gamma^H (dV/ds (s_H))^T D_H,

in which the reward, known exactly, weighs the positions the held action reaches. H = 1 is eq. 4.
The action is held rather than the policy followed, so the gradient needs no actor Jacobian and
measures what this one action does; the same update (eq. 12, clipped to the step limit) applies.

The first step's terms are eq. 4's, from the memories ``config.update_order`` names, and its
s_hat' the step's prediction; the later steps query the memories as they are, resetting no age
(a look-ahead is not a visit). The result is handed to the step's compiled actor update as
eq. 4's three terms: the summed reward term, gamma^(H-1) dV/ds at s_H, and D_H.

With the paper's plant model (an LLR memory) and a quadratic reward (eq. 18, every flexhdp
task's) the H - 1 later steps run as one compiled call, :func:`lookahead_kernel`, on the
memories' kernel views: in Python each further step cost 30-60 us on the real step (a model
query, the reward's two gradients and the Jacobian products, each a dispatch), compiled about
20 us (docs/agent.md). Any other plant model (the global model, ``[agent.global_model]``) or
reward (a user's, with its own ``state_gradient``) runs the same loop in Python, through their
methods. Both take the products from BLAS (numpy's ``@``, numba's ``np.dot``), which give the
same bits where numpy and scipy link the same BLAS kernels, so the compiled loop changes no
number of a study run with the Python one.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._types import Array, Index
from flexhdp._validation import describe, fail
from flexhdp.config import AgentConfig
from flexhdp.llr import LLR
from flexhdp.llr.records import MemoryView
from flexhdp.mlac.global_model import PlantModel
from flexhdp.mlac.step_kernels import fit_at, next_state_kernel
from flexhdp.mlac.task import (
    GradientFn,
    RewardWeights,
    TaskSpec,
    quadratic_weights,
    state_gradient_function,
)
from flexhdp.mlac.variables import ActiveVariables, NextStateArrays

__all__ = ["Lookahead", "lookahead_kernel", "lookahead_of"]


def lookahead_of(config: AgentConfig, task: TaskSpec) -> Lookahead | None:
    """The look-ahead of ``config.lookahead``, or None for eq. 4 (left out, or 1).

    Raises
    ------
    ValueError
        If the look-ahead is longer than one step and the task's reward has no
        ``state_gradient(s, a)`` (the H-step gradient needs d rho / d s).
    """
    horizon = config.lookahead
    if horizon is None or horizon == 1:
        return None
    state_gradient = state_gradient_function(task.reward_function)
    if state_gradient is None:
        expected = (
            "1 or left out for a task whose reward has no state_gradient(s, a) method "
            f"({type(task.reward_function).__name__} has none)"
        )
        fail("lookahead", "[agent]", expected, horizon)
    return Lookahead(horizon, config.gamma, state_gradient, quadratic_weights(task.reward_function))


@numba.njit(cache=True)
def lookahead_kernel(
    model: MemoryView,
    critic: MemoryView,
    horizon: int,
    gamma: float,
    indices: tuple[Index, ...],
    next_state: NextStateArrays,
    reward_weights: RewardWeights,
    s_full: Array,
    a_full: Array,
    first: tuple[Array, Array, Array],
) -> tuple[int, Array, Array, Array]:
    """:meth:`Lookahead.terms`' steps 2..H and the critic's slope at s_H, one compiled call.

    Parameters
    ----------
    model, critic : MemoryView
        The LLR plant model and critic (:meth:`LLR.kernel_view <flexhdp.llr.LLR.kernel_view>`);
        their queries reset no age.
    horizon : int
        H >= 2.
    gamma : float
    indices : tuple of int arrays
        ``(s_idx, a_idx, m_idx, rows, cols)``: the active states and actions in the full
        vectors, the model input states, and the (model input, active state) pairs of
        :meth:`Lookahead.kernel_indices`.
    next_state : tuple of arrays
        ``ActiveVariables``' ``increment_low``, ``increment_high`` (+-inf where unbounded),
        ``p_idx``, ``p_len`` and ``p_low``.
    reward_weights : tuple of arrays
        The quadratic reward's ``s_desired``, ``Ws`` and ``Wa`` over the full state and action.
    s_full, a_full : ndarray
        The full state (changed in place) and the full action with the held ``a``.
    first : tuple of arrays
        The first step's (d rho / d a, G = d s_hat' / d a, s_hat'), as :meth:`Lookahead.terms`.

    Returns
    -------
    step : int
        0 when every query was finite, else the look-ahead step (1..H-1, H: the critic's) whose
        state was not.
    reward, g_value, d : ndarray
        As :meth:`Lookahead.terms`.
    """
    s_idx, a_idx, m_idx, rows, cols = indices
    s_desired, ws, wa = reward_weights
    g_reward, g_model, s = first
    n_m = m_idx.shape[0]
    n_out = g_model.shape[0]
    reward = g_reward.copy()
    d = g_model.copy()
    # d rho / d a = -Wa a (QuadraticReward.action_gradient_unchecked): the action is held
    drho_da = (-wa * a_full)[a_idx]
    x = np.empty(n_m + a_idx.shape[0])
    x[n_m:] = a_full[a_idx]
    value = np.empty(n_out)
    jac = np.empty((n_out, x.shape[0]))
    jac_rows = np.empty((n_out, rows.shape[0]))
    d_cols = np.empty((cols.shape[0], d.shape[1]))
    discount = 1.0
    for i in range(1, horizon):
        s_full[s_idx] = s
        discount *= gamma
        # d rho / d s = Ws (s_desired - s) (QuadraticReward.state_gradient_unchecked)
        drho_ds = (ws * (s_desired - s_full))[s_idx]
        reward += discount * (drho_da + np.dot(drho_ds, d))
        x[:n_m] = s_full[m_idx]
        if fit_at(model, x, value, jac) < 0:
            return i, reward, d[0], d
        for r in range(rows.shape[0]):
            jac_rows[:, r] = jac[:, rows[r]]
            d_cols[r] = d[cols[r]]
        d = d + jac[:, n_m:] + np.dot(jac_rows, d_cols)
        s = next_state_kernel(next_state, s, value)
    dv = np.empty((1, s.shape[0]))
    if fit_at(critic, s, np.empty(1), dv) < 0:
        return horizon, reward, d[0], d
    return 0, reward, discount * dv[0], d


class Lookahead:
    """The H-step policy gradient's terms (module docstring), for one agent.

    Parameters
    ----------
    horizon : int
        H >= 2, the model steps the action is held for.
    gamma : float
        The agent's discount.
    state_gradient : callable
        d rho / d s of the task's reward, ``(full state, full action) -> (n_s,)``.
    weights : tuple of arrays or None
        The quadratic reward's weights (:func:`~flexhdp.mlac.task.quadratic_weights`) where the
        task's reward is a :class:`~flexhdp.envs.reward.QuadraticReward`: with an LLR plant model
        the look-ahead is then :func:`lookahead_kernel`.
    """

    def __init__(
        self,
        horizon: int,
        gamma: float,
        state_gradient: GradientFn,
        weights: RewardWeights | None = None,
    ) -> None:
        self.horizon = horizon
        self.gamma = gamma
        self._drho_ds = state_gradient
        self._weights = weights
        self._pairs: tuple[Index, Index] = (np.empty(0, np.int64), np.empty(0, np.int64))
        self._pairs_of: ActiveVariables | None = None

    def _model_state_pairs(self, v: ActiveVariables) -> tuple[Index, Index]:
        """(model input state m, its position among the active states) for each model input
        state that is active: d model / d s has a column for those only (one that is not active
        stays at s_t's value). Rebuilt only when the variables change."""
        if self._pairs_of is not v:
            rows, cols = np.nonzero(v.m_idx[:, None] == v.s_idx[None, :])
            self._pairs = (rows.astype(np.int64), cols.astype(np.int64))
            self._pairs_of = v
        return self._pairs

    def kernel_indices(self, v: ActiveVariables) -> tuple[Index, ...]:
        """The ``indices`` argument of :func:`lookahead_kernel` for the variables ``v``:
        ``(s_idx, a_idx, m_idx, rows, cols)``."""
        rows, cols = self._model_state_pairs(v)
        return (v.s_idx, v.a_idx, v.m_idx, rows, cols)

    def terms(
        self,
        model: PlantModel,
        critic: LLR,
        v: ActiveVariables,
        state: Array,
        a: Array,
        drho_da: GradientFn,
        first: tuple[Array, Array, Array],
    ) -> tuple[Array, Array, Array]:
        """Eq. 4's three terms for the H-step gradient at the full ``state`` and active ``a``.

        ``first`` is the first step's (d rho / d a, G = d s_hat' / d a, s_hat'); the return is
        (the summed reward term, gamma^(H-1) dV/ds at s_H, D_H), whose eq. 4 is the H-step
        gradient. With an LLR model and the quadratic reward given at construction the call is
        :func:`lookahead_kernel`, which takes d rho / d a from that reward's weights, not from
        ``drho_da`` (the agent passes that reward's own gradient).
        """
        if self._weights is not None and isinstance(model, LLR):
            return self._compiled_terms(model, critic, v, state, a, first)
        g_reward, g_model, s = first
        rows, cols = self._model_state_pairs(v)
        n_m = v.n_model_states
        s_full = state.copy()
        a_full = v.full_action(a)
        reward = g_reward.copy()
        d = g_model.copy()
        discount = 1.0
        for _ in range(1, self.horizon):
            s_full[v.s_idx] = s
            discount *= self.gamma
            reward += discount * (
                drho_da(s_full, a_full)[v.a_idx] + self._drho_ds(s_full, a_full)[v.s_idx] @ d
            )
            q = model.query_unchecked(v.model_input(s_full, a))
            jac = q.jacobian
            d = d + jac[:, n_m:] + jac[:, rows] @ d[cols]
            s = v.next_state(s, q.value)
        return reward, discount * critic.query_unchecked(s).jacobian[0], d

    def _compiled_terms(
        self,
        model: LLR,
        critic: LLR,
        v: ActiveVariables,
        state: Array,
        a: Array,
        first: tuple[Array, Array, Array],
    ) -> tuple[Array, Array, Array]:
        """:meth:`terms` as one :func:`lookahead_kernel` call (an LLR model, a quadratic reward)."""
        assert self._weights is not None
        s_full = state.copy()
        failed, reward, g_value, d = lookahead_kernel(
            model.kernel_view(),
            critic.kernel_view(),
            self.horizon,
            self.gamma,
            self.kernel_indices(v),
            v.next_state_arrays(),
            self._weights,
            s_full,
            v.full_action(a),
            first,
        )
        if failed:
            memory = "the critic's" if failed == self.horizon else "the plant model's"
            expected = f"finite at look-ahead step {failed} of {self.horizon} ({memory} query)"
            fail("x", "LLR.query", expected, describe(s_full))
        return reward, g_value, d
