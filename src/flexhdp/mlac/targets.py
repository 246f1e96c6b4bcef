"""The switches of the step's TD target (step 7) and policy gradient (step 10), chosen once.

``config.td_target`` picks where V' of the TD error is read: at the plant model's prediction for
the learning action (``"predicted"``, the original code) or at the measured next state
(``"real"``, paper eq. 5). A target names the point, or None for s_hat' of the policy action,
where the critic's step reads V' anyway (:func:`flexhdp.mlac.learning.learn_values`).
``config.update_order`` picks the memories the policy gradient's terms G = d s_hat' / d a and
dV/ds' come from: as they stood before the plant-model and critic updates of steps 8-9
(``"code"``, the original) or after them (``"paper"``, Algorithm 1's order). Each choice is a
plain function of the memories and the step's arrays, picked when the agent is built.
"""

from __future__ import annotations

from collections.abc import Callable

from flexhdp._types import Array
from flexhdp.llr import LLR, LLRQuery
from flexhdp.mlac.global_model import PlantModel
from flexhdp.mlac.variables import ActiveVariables

__all__ = [
    "GradientTerms",
    "TdTarget",
    "gradient_terms",
    "td_target",
    "terms_after_updates",
    "terms_before_updates",
    "value_at",
    "value_at_measured",
    "value_at_predicted",
]

TdTarget = Callable[[Array, Array, bool], Array | None]
"""(s_hat' of the learning action, s'_true, policy action?) -> where V' is read (None: at s_hat'
of the policy action)."""

GradientTerms = Callable[
    [PlantModel, LLR, ActiveVariables, Array, Array, LLRQuery, Array], tuple[Array, Array]
]
"""(model, critic, variables, s, plant-model input, its query, dV/ds' at s_hat') -> (G, dV/ds')."""


def value_at_predicted(s_hat_l: Array, s_true: Array, policy_action: bool) -> Array | None:
    """V at the model's prediction for the learning action (the original code)."""
    return None if policy_action else s_hat_l  # None: step 6 queries s_hat' already


def value_at_measured(s_hat_l: Array, s_true: Array, policy_action: bool) -> Array | None:
    """V at the measured next state s'_true (paper eq. 5)."""
    return s_true


def value_at(critic: LLR, q_next: LLRQuery, target: Array | None) -> float:
    """V' of a target outside the critic's compiled step (an imagined transition): the value of
    the query at s_hat' ``q_next``, or a query at ``target``."""
    if target is None:
        return float(q_next.value[0])
    return float(critic.query_unchecked(target).value[0])


def td_target(mode: str) -> TdTarget:
    """The TD target of ``config.td_target`` ("real" or "predicted")."""
    return value_at_measured if mode == "real" else value_at_predicted


def terms_before_updates(
    model: PlantModel,
    critic: LLR,
    v: ActiveVariables,
    s: Array,
    x_pm: Array,
    q_pm: LLRQuery,
    dv_next: Array,
) -> tuple[Array, Array]:
    """From the memories as they stood before steps 8-9 (the original code)."""
    return q_pm.jacobian[:, v.n_model_states :], dv_next


def terms_after_updates(
    model: PlantModel,
    critic: LLR,
    v: ActiveVariables,
    s: Array,
    x_pm: Array,
    q_pm: LLRQuery,
    dv_next: Array,
) -> tuple[Array, Array]:
    """From the plant model and critic updated in steps 8-9 (Algorithm 1's order)."""
    q = model.query_unchecked(x_pm)
    g_model = q.jacobian[:, v.n_model_states :]
    return g_model, critic.query_unchecked(v.next_state(s, q.value)).jacobian[0]


def gradient_terms(update_order: str) -> GradientTerms:
    """The terms of ``config.update_order`` ("paper" or "code")."""
    return terms_after_updates if update_order == "paper" else terms_before_updates
