"""One-by-one addition (``agent.model_inputs = "rates_and_unpaired"``): a position may be active
without its rate, and the plant model then takes the position as an input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import apply_overrides, config_from_dict, config_to_dict, load_config
from flexhdp.llr import Rule
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.mlac.task import TaskSpec
from flexhdp.mlac.variables import model_states
from flexhdp.training import run_trial
from flexhdp.trial_state import check_config

UNPAIRED = ['agent.model_inputs="rates_and_unpaired"']


@pytest.fixture(scope="module")
def task() -> TaskSpec:
    return TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))


def _one_by_one(first: str, second: str, *overrides: str):
    """paper-ffa with a2 and ``first`` at episode 76 and ``second`` at 101 (3 hold episodes)."""
    d = config_to_dict(apply_overrides(load_config("paper-ffa"), list(overrides)))
    phase = d["curriculum"]["phases"][0]
    by_name = {c["variable"]: c for c in phase["changes"]}
    d["curriculum"]["phases"] = [
        {**phase, "changes": [by_name["a2"], by_name[first]]},
        {"name": "phase-3", "start_episode": 101, "hold_episodes": 3, "changes": [by_name[second]]},
    ]
    return config_from_dict(d)


def test_a_position_without_its_rate_needs_the_unpaired_inputs(task: TaskSpec) -> None:
    paired = _one_by_one("theta", "thetadot")
    with pytest.raises(ValueError, match=r"'theta' is active without its rate.*rates_and_unpaired"):
        check_config(paired)
    check_config(_one_by_one("theta", "thetadot", *UNPAIRED))
    # the rate first was always allowed: a rate needs no position
    check_config(_one_by_one("thetadot", "theta"))
    cur = _one_by_one("theta", "thetadot", *UNPAIRED).curriculum
    Curriculum(cur, task, model_inputs="rates_and_unpaired")
    with pytest.raises(ValueError, match="without its rate"):
        Curriculum(cur, task)


def test_model_states_of_each_rule(task: TaskSpec) -> None:
    active = ["z", "zdot", "theta", "x", "xdot"]
    assert model_states(active, task, "rates") == ["zdot", "xdot"]
    assert model_states(active, task, "rates_and_unpaired") == ["zdot", "theta", "xdot"]
    assert model_states(active, task, "states") == active


def _assert_model_inputs(agent: MLACAgent) -> None:
    wanted = (*model_states(agent.states, agent.task, "rates_and_unpaired"), *agent.actions)
    assert agent.model.input_names == wanted
    assert [agent.task.state_names[i] for i in agent._vars.m_idx] == list(
        wanted[: -len(agent.actions)]
    )


def test_the_plant_models_inputs_follow_the_active_set(task: TaskSpec) -> None:
    cfg = apply_overrides(load_config("paper-ffa"), UNPAIRED)
    rng = np.random.default_rng(1)
    agent = MLACAgent(task, cfg.agent, ["z", "zdot"], ["a1"], rng)
    for _ in range(50):
        agent.model.add(rng.uniform([-3, -1], [3, 1]), rng.normal(0, 0.05, 2), rule=Rule.NEW_KEY)
    agent.add_action("a2", empty_model=False, rng=rng)
    agent.add_state("theta", empty_model=False, rng=rng)
    assert agent.model.input_names == ("zdot", "theta", "a1", "a2")
    _assert_model_inputs(agent)
    # the samples stay, with theta and a2 at 0 (the values they were measured at)
    np.testing.assert_array_equal(agent.model.inputs[:, 1], 0.0)
    before = agent.model.inputs[:, [0, 2, 3]].copy()
    agent.add_state("thetadot", empty_model=False, rng=rng)
    assert agent.model.input_names == ("zdot", "thetadot", "a1", "a2")  # theta left them
    _assert_model_inputs(agent)
    np.testing.assert_array_equal(agent.model.inputs[:, [0, 2, 3]], before)
    agent.remove_state("thetadot", empty_model=False)
    assert agent.model.input_names == ("zdot", "theta", "a1", "a2")  # theta is back
    _assert_model_inputs(agent)
    agent.remove_state("theta", empty_model=False)
    _assert_model_inputs(agent)


def test_the_policy_gradient_of_an_unpaired_position_against_numpy(task: TaskSpec) -> None:
    # g = d rho / d a + gamma G^T dV/ds' (eq. 4) with s_hat' = s + M([zdot, theta, a]) and G the
    # model's Jacobian along the actions: recomputed here from the memories' own queries
    cfg = apply_overrides(load_config("paper-ffa"), UNPAIRED)
    rng = np.random.default_rng(2)
    agent = MLACAgent(task, cfg.agent, ["z", "zdot", "theta"], ["a1", "a2"], rng)
    for _ in range(80):
        s = np.array([rng.uniform(-11, -8), rng.uniform(-2, 2), rng.uniform(-0.3, 0.3)])
        agent.critic.add(
            s, [-((s[0] + 10) ** 2) - 3 * s[2] ** 2 - 0.1 * s[1] ** 2], rule=Rule.TOLERANCE
        )
        x = np.array([s[1], s[2], rng.uniform(-1, 1), rng.uniform(-0.3, 0.3)])
        agent.model.add(
            x, np.array([0.02 * x[0], 0.3 * x[2] - 0.2 * x[1], 0.1 * x[3]]), rule=Rule.NEW_KEY
        )
    s_t = np.array([0.0, -9.3, 0.0, 0.4, 0.1, 0.0])
    a = np.array([0.2, 0.05])
    x = np.array([s_t[3], s_t[4], *a])
    q = agent.model.query(x)
    increment = q.value.copy()
    increment[0] = min(max(increment[0], -25.0), 0.0)  # paper-ffa's model_bounds: z in [-25, 0]
    increment[1] = min(max(increment[1], -15.0), 15.0)  # zdot in [-15, 15]
    s_hat = s_t[[1, 3, 4]] + increment
    dv = agent.critic.query(s_hat).jacobian[0]
    g_reward = agent._drho_da(s_t, np.array([*a]))
    expected = g_reward + cfg.agent.gamma * q.jacobian[:, 2:].T @ dv
    np.testing.assert_allclose(agent.policy_gradient(s_t, a), expected, rtol=1e-12, atol=1e-15)
    # theta is an input: the model's prediction depends on it
    x2 = x.copy()
    x2[1] += 0.2
    assert not np.allclose(agent.model.query(x2).value, q.value)


@pytest.mark.parametrize("first", ["theta", "thetadot"])
def test_one_by_one_curricula_train(first: str) -> None:
    second = "thetadot" if first == "theta" else "theta"
    cfg = _one_by_one(first, second, *UNPAIRED)
    cfg = apply_overrides(
        cfg,
        [
            "episodes=6",
            "curriculum.phases.0.start_episode=3",
            "curriculum.phases.1.start_episode=5",
            "curriculum.phases.0.hold_episodes=1",
            "curriculum.phases.1.hold_episodes=1",
        ],
    )
    result = run_trial(cfg, np.random.SeedSequence(3))
    assert np.all(np.isfinite(result.returns))
    np.testing.assert_array_equal(result.phase, [1, 1, 2, 2, 3, 3])
