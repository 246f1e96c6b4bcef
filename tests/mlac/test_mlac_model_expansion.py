"""The plant model across an expansion: emptied (the paper), or its samples kept at the neutral
value or cloned (``[curriculum] model_on_expansion``, flexhdp.mlac.model_expansion)."""

from __future__ import annotations

import copy
import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import (
    VariableChange,
    apply_overrides,
    config_to_dict,
    load_config,
)
from flexhdp.llr import Rule
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum import Curriculum, apply_change
from flexhdp.mlac.task import TaskSpec
from flexhdp.training import run_trial

N_MODEL = 60


@pytest.fixture(scope="module")
def quad_task() -> TaskSpec:
    return TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))


def _phase1_agent(task: TaskSpec, seed: int) -> MLACAgent:
    """paper-ffa's phase-1 agent (z, zdot; a1) with a few actor/critic samples and a plant model
    of N_MODEL samples (zdot, a1) -> (dz, dzdot)."""
    rng = np.random.default_rng(seed)
    cfg = load_config("paper-ffa")
    agent = MLACAgent(task, cfg.agent, ["z", "zdot"], ["a1"], rng)
    for _ in range(40):
        s = np.array([rng.uniform(-11, -8), rng.uniform(-3, 3)])
        agent.actor.add(s, [rng.uniform(-1, 1)], rule=Rule.TOLERANCE)
        agent.critic.add(s, [rng.uniform(-100, 0)], rule=Rule.TOLERANCE)
    for _ in range(N_MODEL):
        agent.model.add(rng.uniform([-3, -1], [3, 1]), rng.normal(0, 0.05, 2), rule=Rule.NEW_KEY)
    for mem in agent.memories().values():
        mem.age(3.0)
    return agent


def _snapshot(agent: MLACAgent) -> list[np.ndarray]:
    return [
        a.copy() for mem in agent.memories().values() for a in (mem.inputs, mem.outputs, mem.ages)
    ]


def _curriculum(model_on_expansion: str | None) -> Curriculum:
    cfg = load_config("paper-ffa")
    cur = dataclasses.replace(cfg.curriculum, model_on_expansion=model_on_expansion)
    return Curriculum(cur, TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0")))


def test_default_empties_the_model_exactly_as_before(quad_task: TaskSpec) -> None:
    # None (the key left out) and "empty" give the same agent and the same random stream
    runs = []
    for how in (None, "empty"):
        agent = _phase1_agent(quad_task, 1)
        rng = np.random.default_rng(2)
        _curriculum(how).apply_phase(agent, 76, rng)
        assert len(agent.model) == 0
        assert agent.model.input_names == ("zdot", "thetadot", "a1", "a2")
        assert agent.model.output_names == ("z", "zdot", "theta", "thetadot")
        runs.append((_snapshot(agent), rng.bit_generator.state))
    for a, b in zip(runs[0][0], runs[1][0], strict=True):
        np.testing.assert_array_equal(a, b)
    assert runs[0][1] == runs[1][1]
    # and the key is left out of the dict form, so a study's fingerprint does not change
    assert "model_on_expansion" not in config_to_dict(load_config("paper-ffa"))["curriculum"]


def test_neutral_keeps_every_sample_at_zero(quad_task: TaskSpec) -> None:
    agent = _phase1_agent(quad_task, 3)
    x_old, y_old = agent.model.inputs.copy(), agent.model.outputs.copy()
    emptied = _phase1_agent(quad_task, 3)
    rng, rng_empty = np.random.default_rng(4), np.random.default_rng(4)
    _curriculum("neutral").apply_phase(agent, 76, rng)
    _curriculum(None).apply_phase(emptied, 76, rng_empty)
    m = agent.model
    assert len(m) == N_MODEL  # below every capacity: the purges remove nothing
    assert m.input_names == ("zdot", "thetadot", "a1", "a2")
    assert m.output_names == ("z", "zdot", "theta", "thetadot")
    np.testing.assert_array_equal(m.inputs[:, [0, 2]], x_old)  # zdot, a1
    np.testing.assert_array_equal(m.inputs[:, [1, 3]], 0.0)  # thetadot, a2
    np.testing.assert_array_equal(m.outputs[:, :2], y_old)  # dz, dzdot
    np.testing.assert_array_equal(m.outputs[:, 2:], 0.0)  # dtheta, dthetadot
    np.testing.assert_array_equal(m.ages, 3.0)
    # the actor and critic are expanded exactly as with the model emptied (no extra draws)
    for mem in ("actor", "critic"):
        a, b = agent.memories()[mem], emptied.memories()[mem]
        np.testing.assert_array_equal(a.inputs, b.inputs)
        np.testing.assert_array_equal(a.outputs, b.outputs)
    assert rng.bit_generator.state == rng_empty.bit_generator.state


def test_neutral_query_at_an_old_key_is_unchanged(quad_task: TaskSpec) -> None:
    agent = _phase1_agent(quad_task, 5)
    rng = np.random.default_rng(6)
    probes = np.vstack([agent.model.inputs[:5], rng.uniform([-3, -1], [3, 1], (5, 2))])
    before = [agent.model.query(x) for x in probes]
    apply_change(agent, VariableChange(op="add_action", variable="a2"), rng, "neutral")
    apply_change(agent, VariableChange(op="add_state", variable="theta"), rng, "neutral")
    apply_change(agent, VariableChange(op="add_state", variable="thetadot"), rng, "neutral")
    assert agent.model.input_names == ("zdot", "thetadot", "a1", "a2")
    for x, q0 in zip(probes, before, strict=True):
        q = agent.model.query(np.array([x[0], 0.0, x[1], 0.0]))
        np.testing.assert_array_equal(np.sort(q.indices), np.sort(q0.indices))  # same neighbours
        # the new outputs' targets are all 0, so their fit is 0 exactly
        assert q.value[2] == 0.0 and q.value[3] == 0.0
        assert not q.jacobian[2:].any()
        # the constant-zero input columns get no slope (the pseudo-inverse drops them)
        assert not q.jacobian[:, [1, 3]].any()
        # the old outputs: the fit gains a constant-zero column, equal to rounding
        np.testing.assert_allclose(q.value[:2], q0.value, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(q.jacobian[:2, [0, 2]], q0.jacobian, rtol=1e-9, atol=1e-12)


def test_clone_draws_the_new_input_as_the_actor_and_critic(quad_task: TaskSpec) -> None:
    agent = _phase1_agent(quad_task, 7)
    rng = np.random.default_rng(8)
    apply_change(agent, VariableChange(op="add_action", variable="a2", std=1 / 30), rng, "clone")
    x_a, y_a = agent.model.inputs.copy(), agent.model.outputs.copy()
    replay = copy.deepcopy(rng)
    w = 6.357142  # thetadot's key scale in paper-ffa
    change = VariableChange(
        op="add_state", variable="thetadot", method="clone", std=0.761986, key_space=True
    )
    n_ac, n_cr = len(agent.actor), len(agent.critic)
    apply_change(agent, change, rng, "clone")
    m = agent.model
    assert len(m) == 3 * 3 * N_MODEL  # a2 x3, then thetadot x3
    assert m.input_names == ("zdot", "thetadot", "a1", "a2")
    assert m.output_names == ("z", "zdot", "thetadot")
    # the draws: the actor's and critic's clones first, then the model's, sample-major
    replay.normal(0.0, 0.761986 * w, size=3 * n_ac)
    replay.normal(0.0, 0.761986 * w, size=3 * n_cr)
    expected = replay.normal(0.0, 0.761986 * w, size=3 * len(x_a))
    np.testing.assert_array_equal(m.inputs[:, 1], expected)
    np.testing.assert_array_equal(m.inputs[:, [0, 2, 3]], np.repeat(x_a, 3, axis=0))
    np.testing.assert_array_equal(m.outputs[:, :2], np.repeat(y_a, 3, axis=0))
    np.testing.assert_array_equal(m.outputs[:, 2], 0.0)
    assert rng.bit_generator.state == replay.bit_generator.state


def test_clone_of_an_action_and_of_a_position(quad_task: TaskSpec) -> None:
    agent = _phase1_agent(quad_task, 9)
    x_old, y_old = agent.model.inputs.copy(), agent.model.outputs.copy()
    rng = np.random.default_rng(10)
    replay = copy.deepcopy(rng)
    change = VariableChange(op="add_action", variable="a2", method="gauss", std=1 / 30)
    n_ac = len(agent.actor)
    apply_change(agent, change, rng, "clone")
    replay.normal(0.0, 1 / 30, size=n_ac)  # the actor's new output
    expected = replay.normal(0.0, 1 / 30, size=3 * N_MODEL)
    m = agent.model
    assert len(m) == 3 * N_MODEL
    np.testing.assert_array_equal(m.inputs[:, 2], expected)
    np.testing.assert_array_equal(m.inputs[:, :2], np.repeat(x_old, 3, axis=0))
    np.testing.assert_array_equal(m.outputs, np.repeat(y_old, 3, axis=0))
    # theta is no model input with model_inputs = "rates": only its increment is added, at 0,
    # and the model draws nothing
    x_a, y_a = m.inputs.copy(), m.outputs.copy()
    n_ac, n_cr = len(agent.actor), len(agent.critic)
    change = VariableChange(op="add_state", variable="theta", std=0.2)
    apply_change(agent, change, rng, "clone")
    replay.normal(0.0, 0.2, size=3 * n_ac)  # actor
    replay.normal(0.0, 0.2, size=3 * n_cr)  # critic
    assert rng.bit_generator.state == replay.bit_generator.state
    np.testing.assert_array_equal(m.inputs, x_a)
    np.testing.assert_array_equal(m.outputs[:, :2], y_a)
    np.testing.assert_array_equal(m.outputs[:, 2], 0.0)


def test_a_position_that_is_a_model_input_on_the_pendulum() -> None:
    # The pendulum's plant model takes every state (model_inputs = "states"); a curriculum
    # that starts on thetadot and adds theta gives the model a theta input before u.
    cfg = load_config("pendulum")
    task = TaskSpec.from_env(gym.make(cfg.env.id))
    for how, copies in (("neutral", 1), ("clone", 3)):
        rng = np.random.default_rng(11)
        agent = MLACAgent(task, cfg.agent, ["thetadot"], ["u"], rng)
        for _ in range(20):
            agent.model.add(rng.uniform([-8, -2], [8, 2]), rng.normal(0, 0.1, 1), rule=Rule.NEW_KEY)
        x_old, y_old = agent.model.inputs.copy(), agent.model.outputs.copy()
        apply_change(agent, VariableChange(op="add_state", variable="theta", std=0.5), rng, how)
        m = agent.model
        assert m.input_names == ("thetadot", "theta", "u")
        assert m.output_names == ("thetadot", "theta")
        assert len(m) == copies * 20
        np.testing.assert_array_equal(m.inputs[:, [0, 2]], np.repeat(x_old, copies, axis=0))
        np.testing.assert_array_equal(m.outputs[:, 0], np.repeat(y_old[:, 0], copies))
        np.testing.assert_array_equal(m.outputs[:, 1], 0.0)
        if how == "neutral":
            np.testing.assert_array_equal(m.inputs[:, 1], 0.0)
        else:
            assert np.unique(m.inputs[:, 1]).shape[0] == 60


def test_the_switch_through_config_alone() -> None:
    base = load_config("paper-ffa")
    for how in ("empty", "neutral", "clone"):
        cfg = apply_overrides(base, [f"curriculum.model_on_expansion={how}"])
        assert cfg.curriculum.model_on_expansion == how
        assert config_to_dict(cfg)["curriculum"]["model_on_expansion"] == how
    cfg = apply_overrides(base, ['curriculum.model_on_expansion="clone"'])
    assert cfg.curriculum.model_on_expansion == "clone"


def test_bad_values_name_the_parameter_and_the_choices() -> None:
    base = load_config("paper-ffa")
    with pytest.raises(
        ValueError,
        match=r"^The 'model_on_expansion' parameter of \[curriculum\] must be one of 'empty', "
        r"'neutral', 'clone'\. Got 'keep' instead\.$",
    ):
        apply_overrides(base, ["curriculum.model_on_expansion=keep"])
    with pytest.raises(
        TypeError, match=r"'model_on_expansion' parameter of \[curriculum\] must be a str"
    ):
        apply_overrides(base, ["curriculum.model_on_expansion=3"])
    # copies of a cloned sample need distinct new inputs
    with pytest.raises(
        ValueError,
        match=r"^The 'phases\.0\.changes\.0\.std' parameter of \[curriculum\] must be > 0 with "
        r"model_on_expansion = 'clone'",
    ):
        apply_overrides(
            base, ["curriculum.model_on_expansion=clone", "curriculum.phases.0.changes.0.std=0.0"]
        )


def test_bad_value_at_the_agent_changes_nothing(quad_task: TaskSpec) -> None:
    agent = _phase1_agent(quad_task, 12)
    before = _snapshot(agent)
    rng = np.random.default_rng(13)
    with pytest.raises(
        ValueError,
        match=r"^The 'model_expansion' parameter of MLACAgent\.add_action must be one of "
        r"'empty', 'neutral', 'clone'\. Got 'copy' instead\.$",
    ):
        agent.add_action("a2", model_expansion="copy", rng=rng)
    for a, b in zip(before, _snapshot(agent), strict=True):
        np.testing.assert_array_equal(a, b)
    assert agent.actions == ("a1",)


def test_a_phase_with_the_model_kept_runs() -> None:
    # 2 episodes with the phase at 2, no hold: the expanded agent steps with the kept samples
    cfg = apply_overrides(
        load_config("paper-ffa"),
        [
            "episodes=2",
            "evaluation_interval=0",
            "curriculum.phases.0.start_episode=2",
            "curriculum.phases.0.hold_episodes=0",
            "curriculum.model_on_expansion=neutral",
        ],
    )
    result = run_trial(cfg, np.random.SeedSequence(0))
    assert list(result.phase) == [1, 2]
    assert np.isfinite(result.returns).all()


def test_phase_config_keeps_the_hold(quad_task: TaskSpec) -> None:
    # the switch leaves the phase's hold to the phase: 0 is allowed
    cfg = load_config("paper-ffa")
    phase = dataclasses.replace(cfg.curriculum.phases[0], hold_episodes=0)
    cur = dataclasses.replace(cfg.curriculum, phases=(phase,), model_on_expansion="neutral")
    assert not any(Curriculum(cur, quad_task).holds(e) for e in range(1, 151))
