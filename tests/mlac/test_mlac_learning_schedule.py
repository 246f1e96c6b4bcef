"""The learning's annealing (``agent.learning_final_scale``): the actor's and critic's rates and
the actor's step limit scaled down linearly over the episodes of a trial."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from _mlac_helpers import make_config
from test_mlac_agent import filled_agent, step

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import apply_overrides, config_from_dict, config_to_dict, load_config
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.mlac.settings import EpisodeSettings, scheduled_learning_scale
from flexhdp.mlac.state import agent_state, restore_agent
from flexhdp.mlac.task import TaskSpec


def test_linear_from_one_to_the_final_scale() -> None:
    cfg = make_config(learning_final_scale=0.2)
    got = [scheduled_learning_scale(cfg, e, 5) for e in range(1, 6)]
    np.testing.assert_allclose(got, [1.0, 0.8, 0.6, 0.4, 0.2], rtol=0, atol=1e-15)
    assert scheduled_learning_scale(cfg, 1, 5) == 1.0  # exact at both ends
    assert scheduled_learning_scale(cfg, 5, 5) == 0.2
    assert scheduled_learning_scale(cfg, 1, 1) == 0.2  # a one-episode run: the final scale
    assert EpisodeSettings.of(cfg, episode=4, episodes=5).learning_scale == pytest.approx(0.4)


def test_no_annealing_leaves_the_rates_as_they_are() -> None:
    cfg = make_config()
    for e in (1, 7, 150):
        assert scheduled_learning_scale(cfg, e, 150) == 1.0
        assert EpisodeSettings.of(cfg, episode=e, episodes=150).learning_scale == 1.0
    agent = filled_agent()
    agent.begin_episode(EpisodeSettings.of(agent.config, episode=3, episodes=10))
    assert agent.alpha_actor == agent.config.alpha_actor  # the same float
    assert agent.alpha_critic == agent.config.alpha_critic
    assert "learning_final_scale" not in config_to_dict(load_config("paper-ffa"))["agent"]


def _increments(scale: float, **kw: object) -> tuple[np.ndarray, np.ndarray]:
    """The hand-worked step's actor and critic increments of its three neighbours, in an
    episode learning at ``scale``."""
    agent = filled_agent(**kw)
    agent.begin_episode(EpisodeSettings(1, 0.0, learning_scale=scale))
    actor, critic = agent.actor.outputs[:3, 0].copy(), agent.critic.outputs[:3, 0].copy()
    step(agent)
    return agent.actor.outputs[:3, 0] - actor, agent.critic.outputs[:3, 0] - critic


@pytest.mark.parametrize("limit", [np.inf, 0.005])
def test_an_annealed_episode_scales_every_increment(limit: float) -> None:
    """alpha_ac g and alpha_cr delta at the scale, and the step limit too, so that a clipped
    actor step (limit 0.005) shrinks as an unclipped one does (the hand-worked step: g = -0.29,
    alpha_ac = 0.1, delta = -0.3122, alpha_cr = 0.2)."""
    actor_1, critic_1 = _increments(1.0, actor_step_limit=limit)
    actor_q, critic_q = _increments(0.25, actor_step_limit=limit)
    np.testing.assert_allclose(critic_1, 0.2 * -0.3122, rtol=1e-9)
    np.testing.assert_allclose(critic_q, 0.25 * critic_1, rtol=1e-12)
    np.testing.assert_allclose(actor_q, 0.25 * actor_1, rtol=1e-12)
    if np.isinf(limit):
        np.testing.assert_allclose(actor_1, 0.1 * -0.29, rtol=1e-9)
    else:  # clipped: the unclipped step, -0.029, is larger than the limit
        assert np.all(np.abs(actor_1) < 0.02)


@pytest.fixture(scope="module")
def quad_task() -> TaskSpec:
    return TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))


def test_the_curriculum_plans_the_annealing_and_a_saved_agent_keeps_it(
    quad_task: TaskSpec,
) -> None:
    cfg = apply_overrides(
        load_config("paper-ffa"),
        ["agent.learning_final_scale=0.5", "curriculum.phases.0.start_episode=50"],
    )
    agent = MLACAgent(quad_task, cfg.agent, ["z", "zdot"], ["a1"], np.random.default_rng(0))
    curriculum = Curriculum(cfg.curriculum, quad_task)
    rng = np.random.default_rng(0)
    rates = []
    for e in range(1, 4):
        plan = curriculum.begin_episode(agent, e, rng, 4 - e)
        agent.begin_episode(plan.settings)
        rates.append(agent.alpha_actor / cfg.agent.alpha_actor)
    np.testing.assert_allclose(rates, [1.0, 0.75, 0.5], rtol=1e-15)
    back = restore_agent(*agent_state(agent), quad_task, cfg.agent)
    assert back._settings.learning_scale == 0.5 and back.alpha_critic == agent.alpha_critic


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5])
def test_bad_final_scales_are_refused(bad: float) -> None:
    with pytest.raises(ValueError, match=r"'learning_final_scale' parameter of \[agent\]"):
        apply_overrides(load_config("paper-ffa"), [f"agent.learning_final_scale={bad}"])
    with pytest.raises(ValueError, match=r"'learning_scale'.*EpisodeSettings"):
        EpisodeSettings(1, 0.0, learning_scale=bad)


def test_the_option_round_trips() -> None:
    cfg = apply_overrides(load_config("paper-ffa"), ["agent.learning_final_scale=0.1"])
    assert cfg.agent.learning_final_scale == 0.1
    assert config_from_dict(config_to_dict(cfg)) == cfg
