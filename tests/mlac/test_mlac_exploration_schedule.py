"""The exploration schedules: the episode's fraction decaying over the episodes of a trial."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from _mlac_helpers import make_config

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import apply_overrides, config_to_dict, load_config
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.auto_curriculum import AutoCurriculum
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.mlac.settings import EpisodeSettings, scheduled_fraction
from flexhdp.mlac.task import TaskSpec


def test_exponential_decay_per_episode() -> None:
    cfg = make_config(exploration_fraction=0.3, exploration_decay=0.9)
    got = [scheduled_fraction(cfg, 0.3, e, 10) for e in (1, 2, 3, 10)]
    np.testing.assert_allclose(got, [0.3, 0.27, 0.243, 0.3 * 0.9**9], rtol=1e-15)


def test_linear_to_the_final_fraction_at_the_last_episode() -> None:
    cfg = make_config(exploration_final_fraction=0.05)
    got = [scheduled_fraction(cfg, 0.3, e, 6) for e in range(1, 7)]
    np.testing.assert_allclose(got, [0.3, 0.25, 0.2, 0.15, 0.1, 0.05], rtol=0, atol=1e-15)
    assert scheduled_fraction(cfg, 0.3, 1, 1) == 0.05  # a one-episode run: the final fraction


def test_no_schedule_leaves_the_fraction_as_it_is() -> None:
    cfg = make_config(exploration_fraction=1.0 / 3.0)
    for e in (1, 7, 150):
        assert scheduled_fraction(cfg, 1.0 / 3.0, e, 150) == 1.0 / 3.0  # the same float
        assert EpisodeSettings.of(cfg, episode=e, episodes=150) == EpisodeSettings.of(cfg)
    assert "exploration_decay" not in config_to_dict(load_config("paper-ffa"))["agent"]


@pytest.fixture(scope="module")
def quad_task() -> TaskSpec:
    return TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))


def _plans(curriculum: Curriculum | AutoCurriculum, agent: MLACAgent, episodes: int) -> list[float]:
    rng = np.random.default_rng(0)
    fractions = []
    for e in range(1, episodes + 1):
        plan = curriculum.begin_episode(agent, e, rng, episodes - e + 1)
        agent = plan.agent
        agent.begin_episode(plan.settings)
        assert agent.exploration_fraction == plan.settings.exploration_fraction
        fractions.append(plan.settings.exploration_fraction)
    return fractions


def test_the_scripted_curriculum_plans_the_schedule(quad_task: TaskSpec) -> None:
    cfg = apply_overrides(
        load_config("paper-ffa"),
        ["agent.exploration_decay=0.5", "curriculum.phases.0.start_episode=50"],
    )
    agent = MLACAgent(quad_task, cfg.agent, ["z", "zdot"], ["a1"], np.random.default_rng(0))
    fractions = _plans(Curriculum(cfg.curriculum, quad_task), agent, 4)
    np.testing.assert_allclose(fractions, [1 / 3, 1 / 6, 1 / 12, 1 / 24], rtol=1e-15)
    # a phase's own fraction decays on from its start
    cfg = apply_overrides(
        load_config("paper-ffa"),
        [
            "agent.exploration_final_fraction=0.0",
            "curriculum.phases.0.start_episode=3",
            "curriculum.phases.0.exploration_fraction=0.2",
        ],
    )
    agent = MLACAgent(quad_task, cfg.agent, ["z", "zdot"], ["a1"], np.random.default_rng(0))
    fractions = _plans(Curriculum(cfg.curriculum, quad_task), agent, 5)
    np.testing.assert_allclose(fractions, [1 / 3, 0.25, 0.1, 0.05, 0.0], rtol=1e-14, atol=1e-15)


def test_the_automatic_curriculum_plans_the_schedule(quad_task: TaskSpec) -> None:
    cfg = apply_overrides(load_config("ffa-auto"), ["agent.exploration_decay=0.9"])
    agent = MLACAgent(quad_task, cfg.agent, ["z", "zdot"], ["a1"], np.random.default_rng(0))
    curriculum = AutoCurriculum(cfg.curriculum, quad_task)
    fractions = _plans(curriculum, agent, 3)
    base = cfg.agent.exploration_fraction
    np.testing.assert_allclose(fractions, [base, base * 0.9, base * 0.81], rtol=1e-15)


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("agent.exploration_decay=0.0", r"'exploration_decay' parameter of \[agent\].*> 0"),
        ("agent.exploration_decay=1.5", r"'exploration_decay' parameter of \[agent\].*<= 1"),
        ("agent.exploration_final_fraction=-0.1", r"'exploration_final_fraction'.*>= 0"),
    ],
)
def test_bad_schedules_are_refused(override: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        apply_overrides(load_config("paper-ffa"), [override])


def test_one_schedule_at_most() -> None:
    with pytest.raises(ValueError, match=r"'exploration_final_fraction'.*one exploration schedule"):
        make_config(exploration_decay=0.9, exploration_final_fraction=0.1)
