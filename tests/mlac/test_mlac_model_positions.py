"""Attitudes as plant-model inputs (``agent.model_positions``): the incremental model of
Section III.C with the positions a plant's forces depend on, such as a quadrotor's pitch."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import apply_overrides, config_from_dict, config_to_dict, load_config
from flexhdp.envs.quadrotor2d_dynamics import step
from flexhdp.envs.quadrotor2d_params import Quadrotor2DParams
from flexhdp.llr import Rule
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.task import TaskSpec
from flexhdp.mlac.variables import model_states

THETA = ['agent.model_positions=["theta"]']
PHASE_2 = ["z", "zdot", "theta", "thetadot"]


@pytest.fixture(scope="module")
def task() -> TaskSpec:
    return TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))


def test_model_states_take_the_named_positions_while_active(task: TaskSpec) -> None:
    assert model_states(PHASE_2, task, "rates") == ["zdot", "thetadot"]
    assert model_states(PHASE_2, task, "rates", ("theta",)) == ["zdot", "theta", "thetadot"]
    # a named position that is not active is no input
    assert model_states(["z", "zdot"], task, "rates", ("theta",)) == ["zdot"]
    # one-by-one addition keeps its unpaired positions, and takes the named ones too
    active = ["z", "zdot", "theta", "thetadot", "x"]
    assert model_states(active, task, "rates_and_unpaired", ("theta",)) == [
        "zdot",
        "theta",
        "thetadot",
        "x",
    ]


def test_the_model_gains_and_loses_the_attitude_with_the_curriculum(task: TaskSpec) -> None:
    cfg = apply_overrides(load_config("paper-ffa"), THETA)
    rng = np.random.default_rng(3)
    agent = MLACAgent(task, cfg.agent, ["z", "zdot"], ["a1"], rng)
    assert agent.model.input_names == ("zdot", "a1")
    for _ in range(40):
        agent.model.add(rng.uniform([-1, -1], [1, 1]), rng.normal(0, 0.05, 2), rule=Rule.NEW_KEY)
    agent.add_action("a2", empty_model=False, rng=rng)
    agent.add_state("theta", empty_model=False, rng=rng)
    assert agent.model.input_names == ("zdot", "theta", "a1", "a2")
    # the samples stay, at the pitch they were measured at (0: it was not observed)
    np.testing.assert_array_equal(agent.model.inputs[:, 1], 0.0)
    agent.add_state("thetadot", empty_model=False, rng=rng)
    assert agent.model.input_names == ("zdot", "theta", "thetadot", "a1", "a2")
    assert [task.state_names[i] for i in agent._vars.m_idx] == ["zdot", "theta", "thetadot"]
    agent.remove_state("theta", empty_model=False)
    assert agent.model.input_names == ("zdot", "thetadot", "a1", "a2")


def _hover_model(task: TaskSpec, overrides: list[str]) -> float:
    """The plant model's predicted climb-rate increment at rest at the hover point, a = 0, after
    learning 300 true transitions at rest-like rates (|zdot|, |thetadot| <= 0.05, |a| <= 0.02)
    whose pitch spreads over +-0.6 rad, as a pitch oscillation's turning points do."""
    cfg = apply_overrides(load_config("paper-ffa"), overrides)
    rng = np.random.default_rng(7)
    agent = MLACAgent(task, cfg.agent, PHASE_2, ["a1", "a2"], rng)
    v, params = agent._vars, Quadrotor2DParams()
    for _ in range(300):
        s = np.array([0.0, -10.0, 0.0, *rng.uniform(-0.05, 0.05, 1), 0.0, 0.0])
        s[4], s[5] = rng.uniform(-0.6, 0.6), rng.uniform(-0.05, 0.05)
        a = rng.uniform(-0.02, 0.02, 2)
        increment = (step(s, a, params) - s)[v.s_idx]
        agent.model.add(v.model_input(s, a), increment, rule=Rule.NEW_KEY)
    hover = np.array([0.0, -10.0, 0.0, 0.0, 0.0, 0.0])
    q = agent.model.query(v.model_input(hover, np.zeros(2)))
    return float(q.value[agent.model.output_names.index("zdot")])


def test_the_attitude_input_removes_the_models_sink_at_hover(task: TaskSpec) -> None:
    # At hover the true increment is 0 (the plant's own step, checked). Blind to the pitch, the
    # model fits its neighbours' sink g dt (1 - cos theta), up to 0.034 m/s per step at 0.6 rad
    # (0.004 here, measured); with the pitch as an input its neighbours are near theta = 0,
    # where the tilt is second order (9e-5 here).
    hover = np.array([0.0, -10.0, 0.0, 0.0, 0.0, 0.0])
    assert abs(step(hover, np.zeros(2), Quadrotor2DParams())[3]) < 1e-9
    blind = _hover_model(task, [])
    seeing = _hover_model(task, THETA)
    assert 0.002 < blind < 0.034
    assert abs(seeing) < 0.1 * blind


def test_bad_model_positions_are_refused(task: TaskSpec) -> None:
    rate = apply_overrides(load_config("paper-ffa"), ['agent.model_positions=["zdot"]'])
    with pytest.raises(ValueError, match=r"agent\.model_positions.*position.*'zdot'"):
        MLACAgent(task, rate.agent, ["z", "zdot"], ["a1"], np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"model_positions.*model_inputs = 'states'"):
        apply_overrides(load_config("paper-ffa"), [*THETA, 'agent.model_inputs="states"'])


def test_the_option_round_trips_and_is_left_out_by_default() -> None:
    cfg = apply_overrides(load_config("paper-ffa"), THETA)
    assert cfg.agent.model_positions == ("theta",)
    assert config_from_dict(config_to_dict(cfg)) == cfg
    assert "model_positions" not in config_to_dict(load_config("paper-ffa"))["agent"]
