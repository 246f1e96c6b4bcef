"""The plant model's and the critic's parts of the learning step, as functions of a memory and
the step's arrays (steps 5, 8 and 9 of :mod:`flexhdp.mlac.agent`).

Each reads and changes one memory and nothing else, so :meth:`MLACAgent.learn
<flexhdp.mlac.agent.MLACAgent.learn>` may order them by what they need, not by memory; the
parameters they use (eps_pm, alpha_cr) are passed in.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexhdp._types import Array
from flexhdp.llr import LLR, LLRQuery, Rule
from flexhdp.mlac.equations import critic_increment, model_sample_needed, with_index
from flexhdp.mlac.global_model import PlantModel
from flexhdp.mlac.step import StepContext
from flexhdp.mlac.variables import ActiveVariables

__all__ = [
    "Prediction",
    "insert_model_sample",
    "predict",
    "update_critic",
    "update_critic_without_traces",
]


Prediction = tuple[Array, LLRQuery, Array, Array, LLRQuery, Array]
"""The plant model's part of step 5: ``(x_pm, q_pm, s_hat, x_l, q_l, s_hat_l)``, its input,
query and s_hat' for the policy action, then the same for the learning action (the same objects
unless that is a_exec). A plain tuple: it is built on every step, and a named one costs a
microsecond more."""


def predict(
    model: PlantModel,
    v: ActiveVariables,
    step: StepContext,
    a_exec: Array,
    policy_action: bool,
    reset_age: bool = True,
) -> Prediction:
    """Step 5: s_hat' = s_t + model(s_t, a_t) and G = d delta / d a (eq. 14), the ages of K_pm
    reset (unless ``reset_age`` is False: an imagined step); and the prediction for the
    learning action, the same unless it is a_exec."""
    s = step.active_state
    x_pm = v.model_input(step.state, step.active_action)
    q_pm = model.query_unchecked(x_pm, reset_age)  # True: reset_age(q_pm.indices) in the query
    s_hat = v.next_state(s, q_pm.value)
    if policy_action:
        return x_pm, q_pm, s_hat, x_pm, q_pm, s_hat
    x_l = v.model_input(step.state, a_exec[v.a_idx])
    q_l = model.query_unchecked(x_l)
    return x_pm, q_pm, s_hat, x_l, q_l, v.next_state(s, q_l.value)


def insert_model_sample(
    model: PlantModel,
    v: ActiveVariables,
    pm: Prediction,
    s: Array,
    s_true: Array,
    eps_pm: float,
) -> None:
    """Step 8: the plant-model insertion by prediction error (spec 3.2), for the learning
    action's prediction."""
    _, _, _, x_l, q_l, s_hat_l = pm
    if model_sample_needed(v.wrap(s_hat_l - s_true), eps_pm, len(model), model.k):
        model.add(x_l, v.wrap(s_true - s), q_l, rule=Rule.NEW_KEY, validate=False)


def update_critic(critic: LLR, s: Array, q_cr: LLRQuery, delta: float, alpha_critic: float) -> None:
    """Step 9: add [s_t | V_t] (q_cr.value is [V_t]: every query returns new arrays), set the
    replacing traces of the samples visited at s_t, then the TD update (eq. 13)."""
    critic.set_traces(_add_visited(critic, s, q_cr), 1.0)
    if len(critic) >= critic.k:
        critic.update_by_traces(critic_increment(alpha_critic, delta))


def update_critic_without_traces(
    critic: LLR, s: Array, q_cr: LLRQuery, delta: float, alpha_critic: float
) -> None:
    """Step 9 with no eligibility traces (an imagined transition): add [s | V] as
    :func:`update_critic` does and give every sample visited at s the increment
    ``alpha_cr delta`` (eq. 13 with z = 1 on the visited samples and 0 elsewhere), leaving the
    traces of the real trajectory as they are."""
    visited = _add_visited(critic, s, q_cr)
    if len(critic) >= critic.k:
        critic.update(visited, np.array([critic_increment(alpha_critic, delta)]))


def _add_visited(critic: LLR, s: Array, q_cr: LLRQuery) -> NDArray[np.int64]:
    """Add [s | V] and return the samples visited at s: the neighbours and the new sample."""
    if critic.add(s, q_cr.value, q_cr, rule=Rule.TOLERANCE, validate=False):
        return with_index(q_cr.indices, len(critic) - 1)
    return q_cr.indices
