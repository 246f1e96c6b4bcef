"""The learning transition of a step: what the plant model and the TD error learn from.

The original code (spec mlac_llr.md section 4, steps 3 and 11) learns from the counterfactual
transition (s_t, a_t, Plant(s_t, a_t)) with the unperturbed policy action, so that exploration
only displaces the trajectory. A real system offers only the executed transition
(s_t, a_exec, s_{t+1}) (docs/agent.md, "Counterfactual vs executed learning transition"). On an
unperturbed step, a_exec = a_t, both are the measured transition.

``config.transition`` picks one of the two strategies once, when the agent is built. A strategy
maps (s_t, a_t, a_exec, s_{t+1}, r_{t+1}) to (policy_action, s'_true, r_l): whether the learning
action is a_t (else a_exec), the next state over the full state vector and the reward of the
learning action.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from flexhdp._types import Array
from flexhdp._validation import fail
from flexhdp.mlac.task import RewardFn, TaskSpec, Transition

__all__ = [
    "LearningTransition",
    "counterfactual_transition",
    "executed_transition",
    "learning_transition",
    "same_action",
    "uses_counterfactual",
]

LearningTransition = Callable[[Array, Array, Array, Array, float], tuple[bool, Array, float]]


def same_action(a_exec: Array, a_t: Array) -> bool:
    """Whether the executed action equals the policy action entry by entry (no perturbation)."""
    # explore() returns a_t itself on an unperturbed step: the identity test only saves the
    # comparison, which costs a few microseconds per step.
    return a_exec is a_t or a_exec.tolist() == a_t.tolist()


def counterfactual_transition(
    transition: Transition, s_t: Array, a_t: Array, a_exec: Array, s_tp1: Array, r_tp1: float
) -> tuple[bool, Array, float]:
    """(s_t, a_t, Plant(s_t, a_t)): on a perturbed step the plant is called again with a_t."""
    # an executed action equal to a_t gave the measured s_{t+1}: that is Plant(s_t, a_t)
    if not same_action(a_exec, a_t):
        s_tp1 = transition(s_t, a_t)
    return True, s_tp1, r_tp1


def executed_transition(
    rho: RewardFn, s_t: Array, a_t: Array, a_exec: Array, s_tp1: Array, r_tp1: float
) -> tuple[bool, Array, float]:
    """(s_t, a_exec, s_{t+1}) with the reward rho(s_t, a_exec) of the executed action."""
    if same_action(a_exec, a_t):
        return True, s_tp1, r_tp1
    return False, s_tp1, rho(s_t, a_exec)


def uses_counterfactual(mode: str, task: TaskSpec) -> bool:
    """Whether ``config.transition`` ``mode`` learns from the counterfactual transition.

    "auto" does wherever the task has a pure transition function; "counterfactual" requires one.
    """
    if mode == "executed":
        return False
    if task.transition is None:
        if mode == "counterfactual":
            fail(
                "agent.transition",
                "MLACAgent",
                "'executed' or 'auto' for an environment without a pure transition(s, a) function",
                mode,
            )
        return False
    return True


def learning_transition(counterfactual: bool, task: TaskSpec, rho: RewardFn) -> LearningTransition:
    """The strategy of step 3: counterfactual (needs ``task.transition``) or executed."""
    if counterfactual:
        assert task.transition is not None
        return partial(counterfactual_transition, task.transition)
    return partial(executed_transition, rho)
