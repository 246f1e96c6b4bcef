"""The parts of the learning step, as functions of one memory and the step's arrays: the plant
model's (steps 5 and 8 of :mod:`flexhdp.mlac.agent`), the critic's (steps 4, 6, 7, 9 and its 12)
and the actor's (step 10 and its 12).

Each reads and changes one memory and nothing else, so :meth:`MLACAgent.learn
<flexhdp.mlac.agent.MLACAgent.learn>` may order them by what they need, not by memory; the
parameters they use (eps_pm, alpha_cr, ...) are passed in. The critic's and the actor's part are
each one compiled call (:mod:`flexhdp.mlac.step_kernels`) on the memory's kernel view; a failed
call is turned into the error that names what was not finite.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexhdp._types import Array
from flexhdp._validation import describe, fail
from flexhdp.llr import LLR, LLRQuery, Rule
from flexhdp.llr.records import VIEW_N_LIVE
from flexhdp.mlac.equations import critic_increment, model_sample_needed, with_index
from flexhdp.mlac.global_model import PlantModel
from flexhdp.mlac.step import StepContext
from flexhdp.mlac.step_kernels import (
    BAD_INCREMENT,
    BAD_NEXT_STATE,
    BAD_SAMPLE,
    BAD_STATE,
    BAD_TARGET,
    STALE_QUERY,
    STEP_DONE,
    actor_step,
    critic_step,
)
from flexhdp.mlac.variables import ActiveVariables

__all__ = [
    "Prediction",
    "fail_step",
    "insert_model_sample",
    "learn_values",
    "predict",
    "update_actor",
    "update_critic_without_traces",
]

_OWNER = "MLACAgent.learn"
#: What each failure code of the step's kernels says: the parameter and what it must be.
_FAILURES = {
    BAD_STATE: ("s_t", "finite over the active states"),
    BAD_NEXT_STATE: ("s_hat'", "finite (the plant model's prediction)"),
    BAD_TARGET: ("TD target", "finite (s_hat' of the learning action, or s'_true)"),
    BAD_INCREMENT: ("update", "finite (a finite TD error and policy gradient)"),
    BAD_SAMPLE: ("new sample", "finite"),
    STALE_QUERY: ("step", "the context of the actor's query at s_t, on the actor as it is"),
}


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


def learn_values(
    critic: LLR,
    s: Array,
    s_hat: Array,
    target: Array | None,
    r_l: float,
    gamma: float,
    alpha_critic: float,
    trace_decay: float,
    dt: float,
) -> tuple[float, Array]:
    """Steps 4, 6, 7, 9 and the critic's 12, one compiled call
    (:func:`~flexhdp.mlac.step_kernels.critic_step`): V_t at s_t (its neighbours' ages reset),
    V' at s_hat' (or at ``target``, :mod:`flexhdp.mlac.targets`), the TD error (eq. 5), the
    sample [s_t | V_t], the replacing traces of the samples visited at s_t, the TD update
    (eq. 13), then the ageing by ``dt`` and the trace decay by ``trace_decay``.

    Returns the TD error and dV/ds' at s_hat', shape (n,).
    """
    dv_next = np.empty((1, s.shape[0]))
    at = s_hat if target is None else target
    status, delta, added, n_live = critic_step(
        critic.kernel_view(),
        s,
        s_hat,
        at,
        target is not None,
        r_l,
        gamma,
        alpha_critic,
        trace_decay,
        dt,
        dv_next,
    )
    critic.settle(added, n_live)
    if status != STEP_DONE:
        fail_step(status, (s, s_hat, at, delta))
    return delta, dv_next[0]


def update_actor(
    actor: LLR,
    step: StepContext,
    g_reward: Array,
    gamma: float,
    g_value: Array,
    g_model: Array,
    alpha_actor: float,
    bound: Array,
    dt: float,
) -> None:
    """Step 10 and the actor's 12, one compiled call
    (:func:`~flexhdp.mlac.step_kernels.actor_step`): the policy gradient (eq. 4) from its three
    terms, the neighbours' update (eq. 12, the increment clipped to +-``bound``), the new sample
    [s_t | clip(a_t + alpha_ac g)] (the LLR clips stored outputs to the action limits), then the
    ageing by ``dt`` (0: none)."""
    q_ac = step.actor_query
    view = actor.kernel_view()
    status, added = actor_step(
        view,
        step.active_state,
        step.active_action,
        q_ac.indices,
        q_ac.distances,
        g_reward,
        gamma,
        g_value,
        g_model,
        alpha_actor,
        bound,
        dt,
    )
    actor.settle(added, view[VIEW_N_LIVE])  # the actor's step sets no trace
    if status != STEP_DONE:
        fail_step(status, (g_reward, g_value, g_model))


def fail_step(status: int, got: tuple[object, ...]) -> None:
    """Raise the error that names what a failure code of the step's kernels says was not
    finite (``got``: the arrays the step had)."""
    param, expected = _FAILURES[status]
    fail(param, _OWNER, expected, describe(got))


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
