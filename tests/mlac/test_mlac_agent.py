"""One MLAC step against numbers worked out by hand (spec mlac_llr.md section 4).

Set-up: the double integrator of conftest (dt = 0.1), active states (p, v), active action u.
Every memory holds three samples on an affine function near the query plus one far away, so the
LLR fits (k = 3) reproduce the functions exactly:

    actor   a(s)        = 0.1 - 0.2 p
    critic  V(s)        = 1 + 2 p - 3 v
    model   delta(v, u) = (0.1 v, 0.1 u)          (the true increments of the plant)

At s_t = (0.3, -0.2):  a_t = 0.04,  r = -1/2 (0.3^2 + 0.5 * 0.04^2) = -0.0454,
s_hat' = (0.28, -0.196),  V_t = 2.2,  V' = 2.148,
delta = -0.0454 + 0.9 * 2.148 - 2.2 = -0.3122,
g = -0.5 * 0.04 + 0.9 * (2, -3) . (0, 0.1) = -0.29.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _mlac_helpers import DT, double_integrator, make_config, make_task

from flexhdp.config import MemoryConfig
from flexhdp.llr import Rule
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.settings import EpisodeSettings
from flexhdp.mlac.task import TaskSpec

S_T = np.array([0.3, -0.2, 0.7])
NEAR = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, -1.0]])
FAR = np.array([10.0, 10.0])
MODEL_NEAR = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


def actor_f(s: np.ndarray) -> np.ndarray:
    return np.array([0.1 - 0.2 * s[0]])


def critic_f(s: np.ndarray) -> np.ndarray:
    return np.array([1.0 + 2.0 * s[0] - 3.0 * s[1]])


def model_f(x: np.ndarray) -> np.ndarray:
    return np.array([DT * x[0], DT * x[1]])


def filled_agent(task: TaskSpec | None = None, **kw: object) -> MLACAgent:
    agent = MLACAgent(
        task or make_task(), make_config(**kw), ["p", "v"], ["u"], np.random.default_rng(0)
    )
    for x in [*NEAR, FAR]:
        assert agent.actor.add(x, actor_f(x), rule=Rule.TOLERANCE)
        assert agent.critic.add(x, critic_f(x), rule=Rule.TOLERANCE)
    for x in [*MODEL_NEAR, FAR]:
        assert agent.model.add(x, model_f(x), rule=Rule.NEW_KEY)
    for mem in agent.memories().values():
        mem.age(5.0)
    return agent


def step(agent: MLACAgent, s_t: np.ndarray = S_T) -> tuple[np.ndarray, float]:
    ctx = agent.act(s_t)
    a_t = ctx.action
    s_tp1 = double_integrator(s_t, a_t)
    return a_t, agent.learn(ctx, a_t, s_tp1)


def test_policy_action_and_reward_by_hand() -> None:
    agent = filled_agent()
    a_t, r = step(agent)
    np.testing.assert_allclose(a_t, [0.04, 0.0], atol=1e-12)  # inactive action b sent as 0
    assert r == pytest.approx(-0.0454, abs=1e-12)


def test_td_error_and_critic_update_by_hand() -> None:
    agent = filled_agent()
    before = agent.critic.outputs[:, 0].copy()
    step(agent)
    delta = -0.0454 + 0.9 * 2.148 - 2.2
    assert delta == pytest.approx(-0.3122)
    after = agent.critic.outputs[:, 0]
    assert len(agent.critic) == 5  # [s_t | V_t] added
    # neighbours (trace 1) move by alpha_cr * delta; the far sample has no trace
    np.testing.assert_allclose(after[:3] - before[:3], 0.2 * delta, atol=1e-12)
    assert after[3] == before[3]
    # the new sample starts at V_t with trace 1, so it is updated too
    assert after[4] == pytest.approx(2.2 + 0.2 * delta, abs=1e-12)


def test_traces_replace_and_decay() -> None:
    agent = filled_agent()
    step(agent)
    gl = 0.9 * 0.5
    np.testing.assert_allclose(agent.critic.traces, [gl, gl, gl, 0.0, gl], atol=1e-15)
    # the same state again: its duplicate is not added; its 3 neighbours (the sample at s_t,
    # (0, 0) and (1, 0)) are set to 1, not incremented; (0, -1) just decays
    before = agent.critic.outputs[:, 0].copy()
    step(agent)
    assert len(agent.critic) == 5
    np.testing.assert_allclose(agent.critic.traces, [gl, gl, gl * gl, 0.0, gl], atol=1e-15)
    # the value update was weighted by the traces before the decay: (1, 1, 0.45, 0, 1)
    inc = agent.critic.outputs[:, 0] - before
    np.testing.assert_allclose(inc / inc[0], [1.0, 1.0, gl, 0.0, 1.0], atol=1e-12)
    agent.begin_episode(EpisodeSettings.of(agent.config))
    assert not agent.critic.traces.any()


def test_actor_update_by_hand() -> None:
    agent = filled_agent()
    before = agent.actor.outputs[:, 0].copy()
    step(agent)
    g = -0.5 * 0.04 + 0.9 * (2.0 * 0.0 + -3.0 * 0.1)
    assert g == pytest.approx(-0.29)
    after = agent.actor.outputs[:, 0]
    np.testing.assert_allclose(after[:3] - before[:3], 0.1 * g, atol=1e-12)
    assert after[3] == before[3]
    assert len(agent.actor) == 5
    assert after[4] == pytest.approx(0.04 + 0.1 * g, abs=1e-12)


def test_ages_reset_on_use_and_grow_by_dt() -> None:
    agent = filled_agent()
    step(agent)
    for name in ("actor", "critic"):
        np.testing.assert_allclose(agent.memories()[name].ages, [DT, DT, DT, 5.0 + DT, DT])
    np.testing.assert_allclose(agent.model.ages, [DT, DT, DT, 5.0 + DT])


def test_model_insertion_by_prediction_error() -> None:
    # exact model: error 0 <= eps_pm, nothing inserted
    agent = filled_agent()
    step(agent)
    assert len(agent.model) == 4
    # a plant the model does not know: inserted, with the increment as target
    agent = filled_agent()
    ctx = agent.act(S_T)
    a_t = ctx.action
    s_tp1 = double_integrator(S_T, a_t) + np.array([0.01, 0.0, 0.0])
    agent.learn(ctx, a_t, s_tp1)
    assert len(agent.model) == 5
    np.testing.assert_allclose(agent.model.inputs[-1], [-0.2, 0.04])
    np.testing.assert_allclose(agent.model.outputs[-1], s_tp1[:2] - S_T[:2])
    # an error below sqrt(eps_pm) is not inserted
    agent = filled_agent(model=MemoryConfig(k=3, capacity=100, tolerance=1e-3))
    ctx = agent.act(S_T)
    a_t = ctx.action
    agent.learn(ctx, a_t, double_integrator(S_T, a_t) + np.array([0.01, 0.0, 0.0]))
    assert len(agent.model) == 4


def test_insertion_while_fewer_than_k() -> None:
    agent = MLACAgent(make_task(), make_config(), ["p", "v"], ["u"], np.random.default_rng(0))
    s = S_T.copy()
    for i in range(3):
        ctx = agent.act(s)
        a_t = ctx.action
        s_tp1 = double_integrator(s, a_t)
        agent.learn(ctx, a_t, s_tp1)
        assert len(agent.model) == len(agent.actor) == len(agent.critic) == i + 1
        s = s_tp1
    # duplicates of a stored actor/critic key are never added
    ctx = agent.act(S_T)
    a_t = ctx.action
    agent.learn(ctx, a_t, double_integrator(S_T, a_t))
    assert len(agent.actor) == len(agent.critic) == 3


def test_tolerance_rule_for_actor_and_critic() -> None:
    big = MemoryConfig(k=3, capacity=100, tolerance=10.0)
    agent = filled_agent(actor=big, critic=big)
    step(agent)  # mean neighbour distance ~0.65 < 10 * sqrt(2) and N >= k
    assert len(agent.actor) == len(agent.critic) == 4


def random_agent(**kw: object) -> MLACAgent:
    """An agent whose critic and plant model hold non-affine data (non-trivial local fits)."""
    rng = np.random.default_rng(3)
    agent = MLACAgent(make_task(), make_config(**kw), ["p", "v"], ["u"], rng)
    for _ in range(200):
        s = rng.uniform(-1, 1, 2)
        agent.critic.add(s, [np.sin(2 * s[0]) + s[1] ** 2], rule=Rule.TOLERANCE)
        x = rng.uniform(-1, 1, 2)
        agent.model.add(
            x, [0.1 * x[0] + 0.05 * x[1] ** 2, 0.1 * np.tanh(x[1]) * (1 + x[0])], rule=Rule.NEW_KEY
        )
    for key in ([0.0, 0.0], [1.0, 0.0], [0.0, 1.0]):
        agent.actor.add(np.array(key), [0.3], rule=Rule.TOLERANCE)
    return agent


def test_actor_gradient_equals_finite_difference() -> None:
    agent = random_agent()
    s_t = np.array([0.2, -0.1, 0.0])
    a = np.array([0.3])

    def objective(u: float) -> float:
        s_hat = agent.predict_next(s_t, np.array([u]))
        return agent.reward(s_t, np.array([u, 0.0])) + 0.9 * agent.value(np.array([*s_hat, 0.0]))

    h = 1e-6
    fd = (objective(a[0] + h) - objective(a[0] - h)) / (2 * h)
    g = agent.policy_gradient(s_t, a)
    assert g.shape == (1,)
    assert abs(g[0]) > 0.1  # not a trivial zero
    assert g[0] == pytest.approx(fd, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("order", ["code", "paper"])
def test_step_applies_gradient_of_the_right_memories(order: str) -> None:
    agent = random_agent(update_order=order)
    s_t = np.array([0.2, -0.1, 0.0])
    g_before = agent.policy_gradient(s_t, np.array([0.3]))[0]
    before = agent.actor.outputs[:, 0].copy()
    ctx = agent.act(s_t)
    a_t = ctx.action
    np.testing.assert_allclose(a_t[0], 0.3)
    # a measured next state off the model, so that the plant model and critic change
    agent.learn(ctx, a_t, double_integrator(s_t, a_t) + np.array([0.0, 0.05, 0.0]))
    inc = agent.actor.outputs[:3, 0] - before
    if order == "code":
        # gradient from the memories as they stood before this step's updates
        np.testing.assert_allclose(inc, 0.1 * g_before, atol=1e-12)
    else:
        # Algorithm 1: critic and plant model first, the gradient from the updated memories
        g_after = agent.policy_gradient(s_t, np.array([0.3]))[0]
        assert abs(g_after - g_before) > 1e-6
        np.testing.assert_allclose(inc, 0.1 * g_after, atol=1e-12)


def test_random_initial_action_spread() -> None:
    for fraction, expected in ((1 / 30, 1 / 30), (1 / 3, 1 / 3)):
        agent = MLACAgent(
            make_task(),
            make_config(initial_action_fraction=fraction),
            ["p", "v"],
            ["u"],
            np.random.default_rng(1),
        )
        draws = np.array([agent.act(S_T).action[0] for _ in range(4000)])
        assert np.std(draws) == pytest.approx(expected, rel=0.06)
        assert np.all(np.abs(draws) <= 1.0)


def test_exploration_every_jth_step_clipped() -> None:
    agent = filled_agent()
    agent.begin_episode(EpisodeSettings.of(agent.config, exploration_interval=3))
    assert agent.exploration_interval == 3
    with pytest.raises(AttributeError):
        agent.exploration_interval = 2  # type: ignore[misc]  # given per episode only
    ctx = agent.act(S_T)
    a_t = ctx.action
    assert agent.explore(a_t, 0) is a_t  # never at t = 0
    assert agent.explore(a_t, 1) is a_t
    assert agent.explore(a_t, 2) is a_t
    draws = np.array([agent.explore(a_t, 3) for _ in range(4000)])
    assert np.all(draws[:, 1] == 0.0)  # inactive action stays 0
    assert np.all(np.abs(draws[:, 0]) <= 1.0)
    assert np.std(draws[:, 0] - a_t[0]) == pytest.approx(1 / 3, rel=0.06)


@pytest.mark.parametrize("mode", ["counterfactual", "executed"])
def test_learning_transition(mode: str) -> None:
    # a plant that differs from the model (offset in p) so that the sample is inserted
    def plant(s: np.ndarray, a: np.ndarray) -> np.ndarray:
        return double_integrator(s, a) + np.array([0.01, 0.0, 0.0])

    task = dataclasses.replace(make_task(), transition=plant)
    agent = filled_agent(task, transition=mode)
    ctx = agent.act(S_T)
    a_t = ctx.action
    a_exec = np.array([0.5, 0.0])
    s_tp1 = plant(S_T, a_exec)
    agent.learn(ctx, a_exec, s_tp1)
    assert len(agent.model) == 5
    if mode == "counterfactual":
        # learns (s_t, a_t, Plant(s_t, a_t)): the plant called again with the policy action
        np.testing.assert_allclose(agent.model.inputs[-1], [-0.2, 0.04])
        np.testing.assert_allclose(agent.model.outputs[-1], plant(S_T, a_t)[:2] - S_T[:2])
    else:
        np.testing.assert_allclose(agent.model.inputs[-1], [-0.2, 0.5])
        np.testing.assert_allclose(agent.model.outputs[-1], s_tp1[:2] - S_T[:2])


def test_an_executed_action_equal_to_the_policy_action_is_unperturbed() -> None:
    # the measured next state is learned from, as when explore() returns a_t itself; the task's
    # transition (the exact double integrator) would insert nothing
    agent = filled_agent(transition="counterfactual")
    ctx = agent.act(S_T)
    a_t = ctx.action
    s_tp1 = double_integrator(S_T, a_t) + np.array([0.01, 0.0, 0.0])
    agent.learn(ctx, a_t.copy(), s_tp1)
    assert len(agent.model) == 5
    np.testing.assert_allclose(agent.model.outputs[-1], s_tp1[:2] - S_T[:2])


def test_counterfactual_needs_transition() -> None:
    with pytest.raises(ValueError, match="transition"):
        MLACAgent(
            make_task(transition=False),
            make_config(transition="counterfactual"),
            ["p", "v"],
            ["u"],
            np.random.default_rng(0),
        )
    agent = MLACAgent(
        make_task(transition=False), make_config(), ["p", "v"], ["u"], np.random.default_rng(0)
    )
    assert not agent.counterfactual


def test_td_target_real_uses_measured_next_state() -> None:
    agent = filled_agent(td_target="real")
    before = agent.critic.outputs[0, 0]
    ctx = agent.act(S_T)
    a_t = ctx.action
    s_tp1 = double_integrator(S_T, a_t) + np.array([0.0, 0.05, 0.0])
    agent.learn(ctx, a_t, s_tp1)
    v_next = 1 + 2 * s_tp1[0] - 3 * s_tp1[1]
    delta = -0.0454 + 0.9 * v_next - 2.2
    assert agent.critic.outputs[0, 0] - before == pytest.approx(0.2 * delta, abs=1e-12)


@pytest.mark.parametrize("freezes", ["actor_critic", "actor"])
def test_hold_freezes(freezes: str) -> None:
    agent = filled_agent(hold_freezes=freezes)
    agent.begin_episode(EpisodeSettings.of(agent.config, hold=True))
    snap = {n: (m.outputs.copy(), m.ages.copy()) for n, m in agent.memories().items()}
    traces = agent.critic.traces.copy()
    ctx = agent.act(S_T)
    a_t = ctx.action
    agent.learn(ctx, a_t, double_integrator(S_T, a_t) + np.array([0.01, 0.0, 0.0]))
    np.testing.assert_array_equal(agent.actor.outputs, snap["actor"][0])
    np.testing.assert_array_equal(agent.actor.ages, snap["actor"][1])
    assert len(agent.model) == 5  # the plant model keeps learning
    if freezes == "actor_critic":
        np.testing.assert_array_equal(agent.critic.outputs, snap["critic"][0])
        np.testing.assert_array_equal(agent.critic.ages, snap["critic"][1])
        np.testing.assert_array_equal(agent.critic.traces, traces)
    else:
        assert len(agent.critic) == 5
    agent.begin_episode(EpisodeSettings.of(agent.config))
    step(agent, np.array([0.4, -0.1, 0.0]))
    assert len(agent.actor) == 5


def test_unknown_variable_rejected() -> None:
    with pytest.raises(ValueError, match="'q'"):
        MLACAgent(make_task(), make_config(), ["p", "q"], ["u"], np.random.default_rng(0))
    with pytest.raises(TypeError, match="rng"):
        MLACAgent(make_task(), make_config(), ["p", "v"], ["u"], 0)  # type: ignore[arg-type]


def test_periodic_state_increments_are_wrapped() -> None:
    # p is an angle with period 2 (wrapped to [-1, 1)): a step from 0.95 to -0.97 is +0.08
    agent = MLACAgent(
        make_task(),
        make_config(periodic={"p": 2.0}),
        ["p", "v"],
        ["u"],
        np.random.default_rng(0),
    )
    s_t = np.array([0.95, 0.8, 0.0])
    ctx = agent.act(s_t)
    a_t = ctx.action
    s_tp1 = np.array([-0.97, 0.8, 0.0])
    agent.learn(ctx, a_t, s_tp1)
    np.testing.assert_allclose(agent.model.outputs[0], [0.08, 0.0], atol=1e-12)
    # and the prediction s + delta is wrapped back into [-1, 1)
    for x in ([0.8, 0.0], [0.9, 0.0], [0.8, 0.1]):
        agent.model.add(np.array(x), [0.08, 0.0], rule=Rule.NEW_KEY)
    pred = agent.predict_next(s_t, a_t[:1])
    assert pred[0] == pytest.approx(-0.97, abs=1e-9)
    with pytest.raises(ValueError, match=r"agent\.periodic"):
        MLACAgent(
            make_task(),
            make_config(periodic={"q": 1.0}),
            ["p", "v"],
            ["u"],
            np.random.default_rng(0),
        )


def test_model_bounds_saturate_the_predicted_increment_only() -> None:
    # The original's quirk: the predicted increment is clipped to the state bounds (p <= 0 here,
    # like z in [-25, 0]); the stored targets and the Jacobian are not.
    s_up = np.array([0.3, 0.2, 0.7])  # v > 0: the true increment dp = 0.02 is positive
    plain = filled_agent()
    bounded = filled_agent(model_bounds={"p": (-np.inf, 0.0)})
    a = np.array([0.04])
    np.testing.assert_allclose(plain.predict_next(s_up, a), [0.32, 0.204], atol=1e-12)
    np.testing.assert_allclose(bounded.predict_next(s_up, a), [0.3, 0.204], atol=1e-12)
    # a negative increment is inside the bounds: unchanged
    np.testing.assert_allclose(bounded.predict_next(S_T, a), plain.predict_next(S_T, a))
    # the saturated prediction errs by 0.02 against the exact plant, so the sample is inserted
    # (the exact, unsaturated model inserts nothing), with the raw increment as its target
    for agent, n in ((plain, 4), (bounded, 5)):
        ctx = agent.act(s_up)
        a_t = ctx.action
        agent.learn(ctx, a_t, double_integrator(s_up, a_t))
        assert len(agent.model) == n
    np.testing.assert_allclose(bounded.model.outputs[-1], [DT * 0.2, DT * a_t[0]], atol=1e-12)
    # bounds on v saturate dv = 0.004 to 0.001, but the gradient keeps d delta / d u = 0.1
    tight = filled_agent(model_bounds={"v": (-0.001, 0.001)})
    assert tight.predict_next(S_T, a)[1] == pytest.approx(-0.2 + 0.001, abs=1e-12)
    np.testing.assert_allclose(
        tight.policy_gradient(S_T, a), filled_agent().policy_gradient(S_T, a), atol=1e-12
    )


def test_model_bounds_name_a_state() -> None:
    with pytest.raises(ValueError, match=r"'agent.model_bounds' parameter .* 'q'"):
        filled_agent(model_bounds={"q": (0.0, 1.0)})


def test_scales_name_a_variable() -> None:
    scales = {"p": 1.0, "v": 1.0, "w": 1.0, "u": 1.0, "b": 1.0, "bogus": 1.0}
    with pytest.raises(ValueError, match=r"'agent.scales' parameter .* Got 'bogus' instead"):
        filled_agent(scales=scales)
