"""The contracts of the agent's step and of the curriculum, each written once in code.

The step as data (``act`` -> :class:`StepContext` -> ``learn``), the settings of an episode and
of a phase as records, eq. 12 and 13 as increments, the curriculum protocol with its episode
plan, the decision record, and the one rule of how phases change the active variables.
"""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from _mlac_helpers import double_integrator, make_config, make_task

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import PhaseConfig, VariableChange, load_config
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.mlac.curriculum_protocol import CurriculumProtocol, EpisodePlan
from flexhdp.mlac.decision import DECISION_FIELDS, Decision
from flexhdp.mlac.equations import actor_increment, critic_increment
from flexhdp.mlac.settings import EpisodeSettings, MemorySettings
from flexhdp.mlac.step import StepContext
from flexhdp.mlac.task import TaskSpec

AGENT_MD = Path(__file__).resolve().parents[2] / "docs" / "agent.md"
S = np.array([0.3, -0.2, 0.7])


def _agent(**kw: object) -> MLACAgent:
    return MLACAgent(make_task(), make_config(**kw), ["p", "v"], ["u"], np.random.default_rng(0))


def _steps(agent: MLACAgent, n: int) -> None:
    s = S.copy()
    for t in range(n):
        ctx = agent.act(s)
        a_exec = agent.explore(ctx.action, t)
        s_next = double_integrator(s, a_exec)
        agent.learn(ctx, a_exec, s_next)
        s = s_next


def test_act_returns_the_step_and_learn_takes_it_back() -> None:
    agent = _agent()
    _steps(agent, 12)
    ctx = agent.act(S)
    assert isinstance(ctx, StepContext)
    np.testing.assert_array_equal(ctx.active_state, S[:2])
    np.testing.assert_array_equal(ctx.action[ctx.variables.a_idx], ctx.active_action)
    assert ctx.action[1] == 0.0  # the inactive action
    with pytest.raises(AttributeError):
        ctx.state = S  # type: ignore[misc]  # frozen
    # nothing of the step is kept in the agent: two steps begun, learned in the other order,
    # each from its own context
    other = agent.act(S + 0.1)
    agent.learn(other, other.action, double_integrator(S + 0.1, other.action))
    agent.learn(ctx, ctx.action, double_integrator(S, ctx.action))
    assert not any(hasattr(agent, name) for name in ("_s_act", "_q_ac", "_a_act"))


def test_the_same_steps_give_the_same_agent() -> None:
    a, b = _agent(), _agent()
    _steps(a, 30)
    _steps(b, 30)
    for name, mem in a.memories().items():
        np.testing.assert_array_equal(mem.outputs, b.memories()[name].outputs)


def test_learn_refuses_a_context_from_before_a_variable_change() -> None:
    agent = _agent()
    _steps(agent, 5)
    ctx = agent.act(S)
    agent.add_state("w", method="zero", rng=np.random.default_rng(1))
    with pytest.raises(ValueError, match=r"'step' parameter of MLACAgent.learn.*variables"):
        agent.learn(ctx, ctx.action, double_integrator(S, ctx.action))


def test_the_terminal_step_is_an_ordinary_step_with_the_pure_dynamics() -> None:
    a, b = _agent(), _agent()
    _steps(a, 8)
    _steps(b, 8)
    end = a.terminal_step(S)
    ctx = b.act(S)
    s_end = double_integrator(S, ctx.action)
    assert end.reward == b.learn(ctx, ctx.action, s_end)
    np.testing.assert_array_equal(end.next_state, s_end)
    np.testing.assert_array_equal(a.critic.outputs, b.critic.outputs)
    blind = MLACAgent(
        make_task(transition=False), make_config(), ["p", "v"], ["u"], np.random.default_rng(0)
    )
    with pytest.raises(ValueError, match="pure transition"):
        blind.terminal_step(S)


def test_episode_settings_are_one_record_given_before_the_episode() -> None:
    agent = _agent()
    assert agent.exploration_fraction == make_config().exploration_fraction
    agent.begin_episode(EpisodeSettings(exploration_interval=4, exploration_fraction=0.0))
    assert (agent.exploration_interval, agent.exploration_fraction) == (4, 0.0)
    a_t = agent.act(S).action
    assert np.array_equal(agent.explore(a_t, 4), a_t)  # a fraction of 0: no perturbation
    with pytest.raises(AttributeError):
        agent.exploration_fraction = 0.5  # type: ignore[misc]
    with pytest.raises(ValueError, match=r"'exploration_interval' parameter of EpisodeSettings"):
        EpisodeSettings(exploration_interval=0, exploration_fraction=0.1)
    with pytest.raises(TypeError, match=r"'hold' parameter"):
        EpisodeSettings(2, 0.1, hold=1)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"'settings' parameter of MLACAgent.begin_episode"):
        agent.begin_episode({"hold": True})  # type: ignore[arg-type]
    # the exploration interval a curriculum leaves out is the schema's, not a second default
    assert EpisodeSettings.of(make_config()).exploration_interval == 2


def test_memory_settings_set_k_capacity_and_eps_pm() -> None:
    agent = _agent()
    agent.set_memories(
        MemorySettings(k={"actor": 4}, capacity={"critic": 50}, tolerance={"model": 0.5})
    )
    assert (agent.actor.k, agent.critic.capacity, agent.eps_pm) == (4, 50, 0.5)
    with pytest.raises(ValueError, match=r"'k' parameter of MemorySettings"):
        MemorySettings(k={"policy": 3})


def test_the_actor_and_critic_increments_of_eq_12_and_13() -> None:
    g = np.array([2.0, -30.0])
    unbounded = np.full(2, np.inf)  # eq. 12 as the paper writes it: alpha_ac g itself
    np.testing.assert_array_equal(actor_increment(0.1, g, unbounded), 0.1 * g)
    np.testing.assert_array_equal(actor_increment(0.1, g, np.array([1.0, 1.0])), [0.2, -1.0])
    # a NaN gradient stays NaN through the clip, so that the output update refuses it
    assert np.isnan(actor_increment(0.1, np.array([np.nan, 1.0]), np.array([1.0, 1.0]))[0])
    assert critic_increment(0.2, -0.5) == -0.1


@pytest.fixture(scope="module")
def quad_task() -> TaskSpec:
    return TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))


def test_the_plan_of_an_episode_names_agent_settings_and_phase(quad_task: TaskSpec) -> None:
    cfg = load_config("paper-ffa")
    assert cfg.agent is not None and cfg.curriculum is not None
    cur: CurriculumProtocol = Curriculum(cfg.curriculum, quad_task)
    agent = MLACAgent(quad_task, cfg.agent, cur.states, cur.actions, rng=np.random.default_rng(0))
    rng = np.random.default_rng(1)
    first = cur.begin_episode(agent, 1, rng, 150)
    assert isinstance(first, EpisodePlan) and first.agent is agent and first.phase == 1
    assert first.settings == EpisodeSettings(2, cfg.agent.exploration_fraction, hold=False)
    plan = cur.begin_episode(agent, 76, rng, 75)  # the FFA expansion: j = 3, held for 3
    assert plan.settings == EpisodeSettings(3, cfg.agent.exploration_fraction, hold=True)
    assert plan.phase == 2 and "theta" in agent.states
    assert cur.decisions == () and cur.records_steps is False


def test_a_decision_is_a_record_that_round_trips() -> None:
    d = Decision(episode=4, event="stall", baseline=-80.0, tau=-0.1, p_value=0.6, active="z|a1")
    assert tuple(d.to_dict()) == DECISION_FIELDS
    back = Decision.from_dict(d.to_dict())
    assert repr(back) == repr(d)  # NaN where no number
    assert np.isnan(Decision.from_dict({"episode": 1, "event": "start", "score": ""}).score)


def test_the_curriculum_follows_the_schemas_rule_of_active_variables(quad_task) -> None:
    # a phase list the schema refuses (a state removed that is not active), smuggled past it:
    # the curriculum applies the same rule and refuses it with the same words
    cfg = load_config("paper-ffa").curriculum
    assert cfg is not None
    bad = PhaseConfig(
        name="drop", start_episode=5, changes=(VariableChange(op="remove_state", variable="x"),)
    )
    with pytest.raises(ValueError, match=r"an active state to remove") as schema:
        type(cfg)(states=cfg.states, actions=cfg.actions, phases=(bad,))
    smuggled = type(cfg)(states=cfg.states, actions=cfg.actions)
    object.__setattr__(smuggled, "phases", (bad,))
    with pytest.raises(ValueError, match=r"an active state to remove") as curriculum:
        Curriculum(smuggled, quad_task)
    assert str(curriculum.value).split(" must be ")[1] == str(schema.value).split(" must be ")[1]


def test_the_step_by_hand_example_in_the_docs_runs() -> None:
    text = AGENT_MD.read_text(encoding="utf-8")
    block = re.findall(r"```python\n(.*?)```", text[text.index("### One step by hand") :], re.S)[0]
    namespace: dict[str, object] = {}
    exec(compile(block, str(AGENT_MD), "exec"), namespace)
    assert np.isfinite(namespace["r"])  # type: ignore[arg-type]
