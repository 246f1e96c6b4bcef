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
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexhdp._types import Array
from flexhdp._validation import fail
from flexhdp.config import AgentConfig
from flexhdp.llr import LLR
from flexhdp.mlac.global_model import PlantModel
from flexhdp.mlac.task import GradientFn, TaskSpec, state_gradient_function
from flexhdp.mlac.variables import ActiveVariables

__all__ = ["Lookahead", "lookahead_of"]

Index = NDArray[np.int64]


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
    return Lookahead(horizon, config.gamma, state_gradient)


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
    """

    def __init__(self, horizon: int, gamma: float, state_gradient: GradientFn) -> None:
        self.horizon = horizon
        self.gamma = gamma
        self._drho_ds = state_gradient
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
        gradient.
        """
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
