"""The learning transition (step 3) and the reward's evaluation through its protocol."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from _mlac_helpers import double_integrator, make_config, make_task

from flexhdp.envs.reward import QuadraticReward
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.task import reward_functions
from flexhdp.mlac.transition import (
    counterfactual_transition,
    executed_transition,
    learning_transition,
    same_action,
    uses_counterfactual,
)

S_T = np.array([0.3, -0.2, 0.7])
A_T = np.array([0.04, 0.0])
A_EXEC = np.array([0.5, 0.0])


def _fail_if_called(s: np.ndarray, a: np.ndarray) -> np.ndarray:
    raise AssertionError("called")


def test_same_action_compares_values() -> None:
    assert same_action(A_T, A_T) and same_action(A_T.copy(), A_T)
    assert not same_action(A_EXEC, A_T)
    assert not same_action(np.array([0.04, 1e-12]), A_T)


def test_counterfactual_learns_from_the_policy_action() -> None:
    s_tp1 = double_integrator(S_T, A_EXEC)
    on_policy, s_next, r = counterfactual_transition(
        double_integrator, S_T, A_T, A_EXEC, s_tp1, -1.5
    )
    assert on_policy and r == -1.5
    np.testing.assert_array_equal(s_next, double_integrator(S_T, A_T))
    # unperturbed (the same object or an equal copy): the measured next state, no plant call
    for a_exec in (A_T, A_T.copy()):
        on_policy, s_next, r = counterfactual_transition(
            _fail_if_called, S_T, A_T, a_exec, s_tp1, -1.5
        )
        assert on_policy and s_next is s_tp1 and r == -1.5


def test_executed_learns_from_the_executed_action() -> None:
    def rho(s: np.ndarray, a: np.ndarray) -> float:
        return float(a[0])

    s_tp1 = double_integrator(S_T, A_EXEC)
    on_policy, s_next, r = executed_transition(rho, S_T, A_T, A_EXEC, s_tp1, -1.5)
    assert not on_policy and s_next is s_tp1 and r == 0.5
    on_policy, s_next, r = executed_transition(rho, S_T, A_T, A_T.copy(), s_tp1, -1.5)
    assert on_policy and s_next is s_tp1 and r == -1.5


def test_strategy_by_mode() -> None:
    task = make_task()
    assert uses_counterfactual("auto", task) and uses_counterfactual("counterfactual", task)
    assert not uses_counterfactual("executed", task)
    without = make_task(transition=False)
    assert not uses_counterfactual("auto", without)
    with pytest.raises(ValueError, match=r"^The 'agent.transition' parameter of MLACAgent"):
        uses_counterfactual("counterfactual", without)
    rho, _ = reward_functions(task.reward_function)
    s_tp1 = double_integrator(S_T, A_EXEC)
    cf = learning_transition(True, task, rho)(S_T, A_T, A_EXEC, s_tp1, -1.5)
    ex = learning_transition(False, task, rho)(S_T, A_T, A_EXEC, s_tp1, -1.5)
    assert cf[0] and not ex[0]
    np.testing.assert_array_equal(cf[1], double_integrator(S_T, A_T))
    assert ex[2] == rho(S_T, A_EXEC)


class _ProtocolOnly:
    """A reward with only the RewardFunction protocol's methods (lists, not arrays)."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, s: Any, a: Any) -> float:
        self.calls += 1
        return -float(s[0] ** 2 + a[0] ** 2)

    def action_gradient(self, s: Any, a: Any) -> Any:
        self.calls += 1  # a list: the agent converts it
        return [-2.0 * a[0], 0.0]


def test_reward_functions_use_the_unchecked_methods_where_offered() -> None:
    rw = QuadraticReward([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.2])
    rho, grad = reward_functions(rw)
    assert rho == rw.reward_unchecked and grad == rw.action_gradient_unchecked
    s, a = np.array([0.3, -0.2, 0.7]), np.array([0.04, -0.3])
    assert rho(s, a) == rw(s, a)
    np.testing.assert_array_equal(grad(s, a), rw.action_gradient(s, a))
    # otherwise the protocol's methods
    other = _ProtocolOnly()
    rho, grad = reward_functions(other)
    assert rho(s, a) == -(0.09 + 0.0016) and other.calls == 1
    g = grad(s, a)
    assert g.dtype == np.float64 and other.calls == 2
    np.testing.assert_array_equal(g, [-0.08, 0.0])


def test_a_task_without_the_fast_path_learns_the_same() -> None:
    # The agent on a QuadraticReward (unchecked path) and on the same reward behind the plain
    # protocol: identical memories after a few steps.
    rw = make_task().reward_function

    class Plain:
        def __call__(self, s: Any, a: Any) -> float:
            return rw(s, a)

        def action_gradient(self, s: Any, a: Any) -> Any:
            return rw.action_gradient(s, a)

    agents = [
        MLACAgent(task, make_config(), ["p", "v"], ["u"], np.random.default_rng(4))
        for task in (make_task(), dataclasses.replace(make_task(), reward_function=Plain()))
    ]
    for agent in agents:
        s = S_T.copy()
        for t in range(8):
            ctx = agent.act(s)
            a_t = ctx.action
            a_exec = agent.explore(a_t, t)
            s_tp1 = double_integrator(s, a_exec)
            agent.learn(ctx, a_exec, s_tp1)
            s = s_tp1
    for name in ("actor", "critic", "model"):
        a, b = (ag.memories()[name] for ag in agents)
        np.testing.assert_array_equal(a.outputs, b.outputs)
    assert len(agents[0].actor) > 3
