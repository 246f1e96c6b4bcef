"""The H-step policy gradient (``agent.lookahead``) against numbers worked out by hand.

Set-up: the hand-worked step's agent (test_mlac_agent.py): the double integrator (dt = 0.1),
gamma = 0.9, reward -1/2 (p^2 + 0.5 u^2), memories that fit exactly

    critic  V(s)        = 1 + 2 p - 3 v
    model   delta(v, u) = (0.1 v, 0.1 u)

With u = 0.04 held from s_0 = (0.3, -0.2): s_1 = (0.28, -0.196), s_2 = (0.2604, -0.192) and the
sensitivities D_i = d s_i / d u are D_1 = (0, 0.1), D_2 = (0.01, 0.2), D_3 = (0.03, 0.3)
(D_{i+1} = D_i + (0.1 D_i[v], 0.1)). d rho / d u = -0.5 u = -0.02 at every step, d rho / d s =
(-p, 0), dV/ds = (2, -3):

    H = 1:  g = -0.02 + 0.9 (2, -3) . (0, 0.1)                                  = -0.29
    H = 2:  g = -0.02 + 0.9 (-0.02 + (-0.28) 0) + 0.81 (2, -3) . (0.01, 0.2)      = -0.5078
    H = 3:  g = H = 2's first two terms + 0.81 (-0.02 + (-0.2604) 0.01)
              + 0.729 (2, -3) . (0.03, 0.3)                                        = -0.66866924
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from _mlac_helpers import double_integrator, make_config, make_task
from test_mlac_agent import S_T, filled_agent, random_agent

from flexhdp.config import GlobalModelConfig
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.lookahead import Lookahead, lookahead_of
from flexhdp.mlac.task import quadratic_weights, state_gradient_function

A_T = np.array([0.04])


@pytest.mark.parametrize(
    ("horizon", "expected"), [(None, -0.29), (1, -0.29), (2, -0.5078), (3, -0.66866924)]
)
def test_the_gradient_of_the_worked_example(horizon: int | None, expected: float) -> None:
    agent = filled_agent(lookahead=horizon)
    assert agent.policy_gradient(S_T, A_T)[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("horizon", [2, 5])
def test_the_gradient_equals_finite_differences_of_the_h_step_return(horizon: int) -> None:
    """On nonlinear memories: the chain rule agrees with differences of the return of the held
    action through the model, with the critic's value at its end."""
    agent = random_agent(lookahead=horizon)
    s_t = np.array([0.2, -0.1, 0.0])

    def h_step_return(u: float) -> float:
        s, total, discount = s_t, 0.0, 1.0
        for _ in range(horizon):
            total += discount * agent.reward(s, np.array([u, 0.0]))
            s = np.array([*agent.predict_next(s, np.array([u])), s_t[2]])
            discount *= 0.9
        return total + discount * agent.value(s)

    h = 1e-6
    fd = (h_step_return(0.3 + h) - h_step_return(0.3 - h)) / (2 * h)
    g = agent.policy_gradient(s_t, np.array([0.3]))
    one_step = random_agent().policy_gradient(s_t, np.array([0.3]))
    assert abs(g[0] - one_step[0]) > 0.05  # the look-ahead changes the gradient
    assert g[0] == pytest.approx(fd, rel=1e-6, abs=1e-9)


def test_the_actor_learns_by_the_h_step_gradient() -> None:
    """Eq. 12 with the H-step g: the three neighbours of s_t move by alpha_ac g (code order,
    the memories before this step's updates)."""
    agent = filled_agent(lookahead=3)
    before = agent.actor.outputs[:3, 0].copy()
    ctx = agent.act(S_T)
    np.testing.assert_allclose(ctx.action[0], 0.04, atol=1e-15)
    agent.learn(ctx, ctx.action, double_integrator(S_T, ctx.action))
    np.testing.assert_allclose(
        agent.actor.outputs[:3, 0] - before, 0.1 * -0.66866924, rtol=1e-10, atol=1e-15
    )


def test_a_lookahead_of_one_is_the_paper_step() -> None:
    """lookahead = 1 and no lookahead learn the same numbers, to the last bit (and a longer
    one does not)."""
    agents = [random_agent(), random_agent(lookahead=1), random_agent(lookahead=3)]
    for agent in agents:
        rng = np.random.default_rng(7)
        s = np.array([0.2, -0.1, 0.0])
        for t in range(20):
            ctx = agent.act(s)
            a = agent.explore(ctx.action, t, rng)
            s_next = double_integrator(s, a)
            agent.learn(ctx, a, s_next)
            s = s_next
    for name in ("actor", "critic", "model"):
        np.testing.assert_array_equal(
            getattr(agents[0], name).outputs, getattr(agents[1], name).outputs
        )
    assert not np.array_equal(agents[0].actor.outputs, agents[2].actor.outputs)


@pytest.mark.parametrize("bad", [0, -3])
def test_a_lookahead_below_one_is_refused(bad: int) -> None:
    with pytest.raises(ValueError, match="lookahead") as info:
        make_config(lookahead=bad)
    assert str(bad) in str(info.value)


class _NoStateGradient:
    """A reward with only the protocol's two methods."""

    def __call__(self, s: np.ndarray, a: np.ndarray) -> float:
        return -float(np.dot(s, s))

    def action_gradient(self, s: np.ndarray, a: np.ndarray) -> np.ndarray:
        return np.zeros(2)


def test_a_longer_lookahead_needs_the_rewards_state_gradient() -> None:
    task = dataclasses.replace(make_task(), reward_function=_NoStateGradient())
    rng = np.random.default_rng(0)
    MLACAgent(task, make_config(lookahead=1), ["p", "v"], ["u"], rng)  # one step: no need
    with pytest.raises(ValueError, match=r"'lookahead'.*state_gradient.*_NoStateGradient.*2"):
        MLACAgent(task, make_config(lookahead=2), ["p", "v"], ["u"], rng)


class _CheckedOnly:
    """The toy task's reward -1/2 (p^2 + 0.5 u^2) through its checked methods alone, lists in and
    out (the look-ahead converts them)."""

    def __init__(self) -> None:
        self.state_calls = 0

    def __call__(self, s: Any, a: Any) -> float:
        return -0.5 * (float(s[0]) ** 2 + 0.5 * float(a[0]) ** 2)

    def action_gradient(self, s: Any, a: Any) -> Any:
        return [-0.5 * float(a[0]), 0.0]

    def state_gradient(self, s: Any, a: Any) -> Any:
        self.state_calls += 1
        return [-float(s[0]), 0.0, 0.0]


def test_the_state_gradient_is_taken_unchecked_where_offered() -> None:
    quadratic = make_task().reward_function
    assert state_gradient_function(quadratic) == quadratic.state_gradient_unchecked
    s, a = np.array([0.3, -0.2, 0.7]), np.array([0.04, 0.1])
    np.testing.assert_array_equal(
        quadratic.state_gradient_unchecked(s, a), quadratic.state_gradient(s, a)
    )
    assert state_gradient_function(_NoStateGradient()) is None
    checked = _CheckedOnly()
    gradient = state_gradient_function(checked)
    assert gradient is not None
    np.testing.assert_array_equal(gradient(s, a), [-0.3, 0.0, 0.0])


def test_a_reward_with_only_the_checked_state_gradient_gives_the_worked_example() -> None:
    # the same reward as the toy task's QuadraticReward: the same H = 3 gradient by hand
    reward = _CheckedOnly()
    agent = filled_agent(lookahead=3)
    agent.task = dataclasses.replace(agent.task, reward_function=reward)
    agent._lookahead = lookahead_of(agent.config, agent.task)
    assert agent.policy_gradient(S_T, A_T)[0] == pytest.approx(-0.66866924, rel=1e-12)
    assert reward.state_calls == 2  # steps 1 and 2 of the three


def _wrapped_agent(horizon: int) -> MLACAgent:
    """random_agent's memories, with a periodic p and a saturated model increment of v, so that
    the look-ahead's next states are wrapped and clipped."""
    return random_agent(lookahead=horizon, periodic={"p": 1.5}, model_bounds={"v": (-0.04, 0.04)})


def _wraps_and_clips(
    agent: MLACAgent, s_t: np.ndarray, a: np.ndarray, s: np.ndarray, horizon: int
) -> tuple[int, int]:
    """How often the look-ahead's later steps from s_hat' = ``s`` wrap p and clip v's
    increment (the states the kernel computes, walked through the model's methods)."""
    v = agent._vars
    s_full = s_t.copy()
    wraps = clips = 0
    for _ in range(1, horizon):
        s_full[v.s_idx] = s
        increment = agent.model.query_unchecked(v.model_input(s_full, a)).value
        clips += abs(increment[1]) > 0.04
        wraps += not -0.75 <= s[0] + increment[0] < 0.75
        s = v.next_state(s, increment)
    return wraps, clips


@pytest.mark.parametrize("horizon", [2, 5])
def test_the_compiled_lookahead_is_the_loop_through_the_memories_methods(horizon: int) -> None:
    """With an LLR plant model and a quadratic reward the look-ahead is one compiled call; the
    loop through the model's and reward's methods (any other model or reward) gives the same
    terms. Both take their products from BLAS, so they agree to rounding (here to the bit; the
    tolerance leaves room for two different BLAS builds)."""
    agent = _wrapped_agent(horizon)
    reward = agent.task.reward_function
    compiled = Lookahead(horizon, 0.9, reward.state_gradient_unchecked, quadratic_weights(reward))
    loop = Lookahead(horizon, 0.9, reward.state_gradient_unchecked)
    v = agent._vars
    rng = np.random.default_rng(11)
    wrapped = clipped = 0
    for _ in range(50):
        s_t = np.array([rng.uniform(-0.7, 0.7), rng.uniform(-1, 1), 0.0])
        a = rng.uniform(-1, 1, 1)
        q = agent.model.query(v.model_input(s_t, a))
        g_model = q.jacobian[:, v.n_model_states :]
        first = (np.array([-0.5 * a[0]]), g_model, v.next_state(s_t[v.s_idx], q.value))
        terms = [
            la.terms(agent.model, agent.critic, v, s_t, a, agent._drho_da, first)
            for la in (compiled, loop)
        ]
        for got, want in zip(*terms, strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
        wraps, clips = _wraps_and_clips(agent, s_t, a, first[2], horizon)
        wrapped += wraps
        clipped += clips
    assert wrapped > 0 and clipped > 0  # the wrap and the clip were both exercised


def test_the_global_model_looks_ahead_through_its_methods() -> None:
    """A plant model that is not an LLR memory (the global model) takes the loop: the H-step
    gradient still equals finite differences of the H-step return."""
    agent = random_agent(lookahead=3, global_model=GlobalModelConfig(basis="quadratic"))
    rng = np.random.default_rng(5)
    for _ in range(60):
        x = rng.uniform(-1, 1, 2)
        agent.model.add(x, [0.1 * x[0] + 0.05 * x[1] ** 2, 0.1 * np.tanh(x[1])])
    s_t, u = np.array([0.2, -0.1, 0.0]), 0.3

    def h_step_return(u: float) -> float:
        s, total, discount = s_t, 0.0, 1.0
        for _ in range(3):
            total += discount * agent.reward(s, np.array([u, 0.0]))
            s = np.array([*agent.predict_next(s, np.array([u])), s_t[2]])
            discount *= 0.9
        return total + discount * agent.value(s)

    h = 1e-6
    fd = (h_step_return(u + h) - h_step_return(u - h)) / (2 * h)
    assert agent.policy_gradient(s_t, np.array([u]))[0] == pytest.approx(fd, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_non_finite_lookahead_state_is_refused(compiled: bool) -> None:
    agent = random_agent(lookahead=3)
    reward = agent.task.reward_function
    look = Lookahead(
        3, 0.9, reward.state_gradient_unchecked, quadratic_weights(reward) if compiled else None
    )
    v = agent._vars
    first = (np.array([0.1]), np.array([[0.0], [0.1]]), np.array([0.1, np.nan]))
    s_t, a = np.array([0.2, -0.1, 0.0]), np.array([0.3])
    with pytest.raises(ValueError, match=r"'x' parameter of LLR\.query.*finite"):
        look.terms(agent.model, agent.critic, v, s_t, a, agent._drho_da, first)
