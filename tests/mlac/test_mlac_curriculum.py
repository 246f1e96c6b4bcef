"""The curriculum: schedule, validation against the env, and the FFA expansion (spec 5.3)."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import (
    PhaseConfig,
    VariableChange,
    apply_overrides,
    config_to_dict,
    load_config,
)
from flexhdp.llr import Rule
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum import Curriculum, apply_change
from flexhdp.mlac.task import TaskSpec


@pytest.fixture(scope="module")
def quad_task() -> TaskSpec:
    return TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))


def test_ffa_schedule(quad_task: TaskSpec) -> None:
    cur = Curriculum(load_config("paper-ffa").curriculum, quad_task)
    assert [cur.exploration_interval(e) for e in (1, 75, 76, 150)] == [2, 2, 3, 3]
    assert [cur.holds(e) for e in (75, 76, 77, 78, 79)] == [False, True, True, True, False]
    assert [cur.phase_number(e) for e in (1, 75, 76, 150)] == [1, 1, 2, 2]
    assert cur.starts_phase(76) and not cur.starts_phase(75)
    sfa = Curriculum(load_config("paper-sfa").curriculum, quad_task)
    assert sfa.states == ("z", "zdot", "theta", "thetadot")
    assert sfa.actions == ("a1", "a2")
    assert not any(sfa.holds(e) for e in range(1, 151))


def test_a_phase_sets_the_exploration_fraction_from_its_start(quad_task: TaskSpec) -> None:
    cfg = apply_overrides(
        load_config("paper-ffa"), ["curriculum.phases.0.exploration_fraction=0.2"]
    )
    cur = Curriculum(cfg.curriculum, quad_task)
    # None: the agent's own fraction holds until a phase sets one
    assert [cur.exploration_fraction(e) for e in (1, 75, 76, 150)] == [None, None, 0.2, 0.2]
    plain = load_config("paper-ffa")
    assert Curriculum(plain.curriculum, quad_task).exploration_fraction(76) is None
    # left out of the dict form when unset, so every existing study's fingerprint stands
    assert "exploration_fraction" not in config_to_dict(plain)["curriculum"]["phases"][0]
    assert config_to_dict(cfg)["curriculum"]["phases"][0]["exploration_fraction"] == 0.2
    with pytest.raises(
        ValueError, match=r"'exploration_fraction'.*\[curriculum.phases.0\].*>= 0.*-0.1"
    ):
        apply_overrides(load_config("paper-ffa"), ["curriculum.phases.0.exploration_fraction=-0.1"])


def _with_phase(
    task: TaskSpec, changes: tuple[VariableChange, ...], states: tuple[str, ...] = ("z", "zdot")
) -> Curriculum:
    cfg = load_config("paper-ffa")
    phase = PhaseConfig(name="grow", start_episode=10, changes=changes)
    cur = dataclasses.replace(cfg.curriculum, states=states, phases=(phase,))
    return Curriculum(cur, task)


def test_validation_against_env(quad_task: TaskSpec) -> None:
    Curriculum(load_config("paper-ffa").curriculum, quad_task)
    Curriculum(load_config("paper-sfa").curriculum, quad_task)
    _with_phase(
        quad_task,
        (
            VariableChange(op="add_state", variable="theta"),
            VariableChange(op="add_state", variable="thetadot"),
        ),
    )
    with pytest.raises(ValueError, match=r"Phase 'grow'.*'variable'.*'psi' does not exist"):
        _with_phase(quad_task, (VariableChange(op="add_state", variable="psi"),))
    with pytest.raises(ValueError, match=r"Phase 'grow'.*'a3' does not exist"):
        _with_phase(quad_task, (VariableChange(op="add_action", variable="a3"),))
    with pytest.raises(ValueError, match=r"initial phase \(curriculum.actions\).*'a9' does not"):
        Curriculum(
            dataclasses.replace(load_config("paper-ffa").curriculum, actions=("a9",)), quad_task
        )
    # a position without its rate (Section IV.B)
    with pytest.raises(ValueError, match=r"Phase 'grow'.*'theta' is active without its rate"):
        _with_phase(quad_task, (VariableChange(op="add_state", variable="theta"),))
    with pytest.raises(ValueError, match=r"initial phase.*'z' is active without its rate"):
        _with_phase(quad_task, (), states=("z",))
    # removing a rate whose position stays
    with pytest.raises(ValueError, match=r"Phase 'grow'.*'z' is active without its rate 'zdot'"):
        _with_phase(quad_task, (VariableChange(op="remove_state", variable="zdot"),))


def _phase1_agent(task: TaskSpec, n: int, rng: np.random.Generator) -> MLACAgent:
    cfg = load_config("paper-ffa")
    agent = MLACAgent(task, cfg.agent, ["z", "zdot"], ["a1"], rng)
    for _ in range(n):
        s = np.array([rng.uniform(-11, -8), rng.uniform(-3, 3)])
        assert agent.actor.add(s, [rng.uniform(-1, 1)], rule=Rule.TOLERANCE)
        assert agent.critic.add(s, [rng.uniform(-100, 0)], rule=Rule.TOLERANCE)
    for _ in range(200):
        agent.model.add(rng.uniform(-2, 2, 2), rng.normal(0, 0.05, 2), rule=Rule.NEW_KEY)
    for mem in agent.memories().values():
        mem.age(3.0)
    agent.critic.set_traces(np.arange(10), 1.0)
    return agent


def test_ffa_expansion_of_all_three_memories(quad_task: TaskSpec) -> None:
    rng = np.random.default_rng(7)
    n = 400
    agent = _phase1_agent(quad_task, n, rng)
    old_actor = agent.actor.inputs.copy(), agent.actor.outputs.copy()
    old_critic = agent.critic.inputs.copy(), agent.critic.outputs.copy()
    cur = Curriculum(load_config("paper-ffa").curriculum, quad_task)
    cur.apply_phase(agent, 76, rng)

    # variable sets and index arrays (data, not phase branches)
    assert agent.states == ("z", "zdot", "theta", "thetadot")
    assert agent.actions == ("a1", "a2")
    np.testing.assert_array_equal(agent.state_indices, [1, 3, 4, 5])
    np.testing.assert_array_equal(agent.action_indices, [0, 1])
    assert agent.actor.input_names == agent.critic.input_names == agent.states
    assert agent.actor.output_names == ("a1", "a2")
    # the plant model: emptied, (rates, actions) -> increments of every active state
    assert len(agent.model) == 0
    assert agent.model.input_names == ("zdot", "thetadot", "a1", "a2")
    assert agent.model.output_names == agent.states
    # phase-2 k and capacities, thresholds for n_in = 4
    assert (agent.actor.k, agent.critic.k, agent.model.k) == (25, 30, 27)
    assert (agent.actor.capacity, agent.critic.capacity, agent.model.capacity) == (
        9500,
        9500,
        6500,
    )
    assert agent.actor.effective_tolerance == pytest.approx(2.088474e-3 * 2.0)
    # every sample became 9 (theta x3, then thetadot x3), keeping key, value and age
    for mem, (x_old, y_old) in ((agent.actor, old_actor), (agent.critic, old_critic)):
        assert len(mem) == 9 * n
        np.testing.assert_allclose(mem.ages, 3.0)
        for i in range(n):
            rows = np.flatnonzero(np.all(mem.inputs[:, :2] == x_old[i], axis=1))
            assert rows.shape[0] == 9
            np.testing.assert_array_equal(mem.outputs[rows, 0], y_old[i, 0])
            assert np.unique(mem.inputs[rows, 2]).shape[0] == 3  # 3 theta draws
            assert np.unique(mem.inputs[rows, 3]).shape[0] == 9  # 3 thetadot draws per theta
            if mem is agent.actor:
                # a2 was drawn once per parent, before the cloning
                assert np.unique(mem.outputs[rows, 1]).shape[0] == 1
    # key_space: the Table 2 spreads are in key units (x / w), as the original draws them
    assert np.std(agent.actor.inputs[:, 2]) == pytest.approx(0.106011 * 2.301822, rel=0.1)
    assert np.std(agent.actor.inputs[:, 3]) == pytest.approx(0.761986 * 6.357142, rel=0.1)
    assert np.std(agent.actor.outputs[:, 1]) == pytest.approx(1 / 30, rel=0.15)
    assert not agent.critic.traces.any()
    # and the expanded agent steps
    s_t = np.array([0.0, -9.0, 0.0, 0.0, 0.01, 0.0])
    ctx = agent.act(s_t)
    a_t = ctx.action
    assert a_t.shape == (2,) and abs(a_t[1]) <= 0.3
    agent.learn(ctx, a_t, quad_task.transition(s_t, a_t))  # type: ignore[misc]
    assert len(agent.model) == 1


def test_intermediate_purge_uses_the_change_capacity(quad_task: TaskSpec) -> None:
    # 1000 samples -> x3 = 3000 fits the intermediate cap; 1200 -> 3600 is purged to 3000,
    # then x3 -> 9000 (< 9500)
    rng = np.random.default_rng(8)
    agent = _phase1_agent(quad_task, 1200, rng)
    cur = Curriculum(load_config("paper-ffa").curriculum, quad_task)
    cur.apply_phase(agent, 76, rng)
    assert len(agent.actor) == len(agent.critic) == 9000


def test_keep_model_with_zero_values(quad_task: TaskSpec) -> None:
    rng = np.random.default_rng(9)
    agent = _phase1_agent(quad_task, 50, rng)
    x_old = agent.model.inputs.copy()
    change = VariableChange(op="add_action", variable="a2", method="zero", empty_model=False)
    cfg = apply_overrides(load_config("paper-ffa"), [])
    cur = Curriculum(
        dataclasses.replace(
            cfg.curriculum, phases=(PhaseConfig(name="a2", start_episode=3, changes=(change,)),)
        ),
        quad_task,
    )
    cur.apply_phase(agent, 3, rng)
    assert len(agent.model) == 200
    np.testing.assert_array_equal(agent.model.inputs[:, :2], x_old)
    np.testing.assert_array_equal(agent.model.inputs[:, 2], 0.0)
    np.testing.assert_array_equal(agent.actor.outputs[:, 1], 0.0)


def test_remove_and_re_add_action(quad_task: TaskSpec) -> None:
    rng = np.random.default_rng(10)
    cfg = load_config("paper-sfa")
    agent = MLACAgent(quad_task, cfg.agent, cfg.curriculum.states, cfg.curriculum.actions, rng)
    agent.remove_action("a2")
    assert agent.actions == ("a1",)
    assert agent.model.input_names == ("zdot", "thetadot", "a1")
    ctx = agent.act(np.array([0.0, -9.0, 0.0, 0.0, 0.0, 0.0]))
    a_t = ctx.action
    assert a_t[1] == 0.0  # inactive actions are sent as 0
    with pytest.raises(ValueError, match=r"must be an inactive action \(active: a1\)"):
        agent.add_action("a1", rng=rng)


def test_activation_errors_name_the_variable(quad_task: TaskSpec) -> None:
    rng = np.random.default_rng(12)
    cfg = load_config("paper-sfa")
    agent = MLACAgent(quad_task, cfg.agent, cfg.curriculum.states, cfg.curriculum.actions, rng)
    not_yet = r"^The 'name' parameter of MLACAgent\.add_{0} must be an inactive {0}"
    with pytest.raises(ValueError, match=not_yet.format("state") + r" \(active: z, zdot, theta, "):
        agent.add_state("z", rng=rng)
    with pytest.raises(
        ValueError, match=not_yet.format("action") + r" \(active: a1, a2\)\. Got 'a1' "
    ):
        agent.add_action("a1", rng=rng)
    active = r"^The 'name' parameter of MLACAgent\.remove_{0} must be an active {0} "
    with pytest.raises(ValueError, match=active.format("state") + r"\(z, zdot, .*Got 'x' "):
        agent.remove_state("x")
    with pytest.raises(ValueError, match=active.format("action") + r"\(a1, a2\)\. Got 'a3' "):
        agent.remove_action("a3")
    unknown = r"^The 'name' parameter of MLACAgent must be one of the environment's states \(x, z,"
    with pytest.raises(ValueError, match=unknown + r".*\)\. Got 'w' instead\.$"):
        agent.add_state("w", rng=rng)
    assert agent.states == cfg.curriculum.states and agent.actions == cfg.curriculum.actions


@pytest.mark.parametrize("key_space", [False, True])
def test_clone_spread_in_units_or_key_space(quad_task: TaskSpec, key_space: bool) -> None:
    # The original draws the new key column x / w ~ N(0, std^2); the paper text reads the
    # spread in the variable's unit. theta has w = 2.301822.
    rng = np.random.default_rng(11)
    agent = _phase1_agent(quad_task, 300, rng)
    agent.add_action("a2", rng=rng)
    change = VariableChange(
        op="add_state", variable="theta", method="clone", std=0.2, key_space=key_space
    )
    apply_change(agent, change, rng)
    expected = 0.2 * (2.301822 if key_space else 1.0)
    assert np.std(agent.actor.inputs[:, 2]) == pytest.approx(expected, rel=0.08)
    assert np.std(agent.critic.inputs[:, 2]) == pytest.approx(expected, rel=0.08)
