"""The held-out evaluation's API: the starts, the flights from them and the references."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import (
    EvaluationConfig,
    apply_overrides,
    config_from_dict,
    config_to_dict,
    load_config,
)
from flexhdp.greedy import greedy_return
from flexhdp.held_out import MAX_REDRAWS, fly_from_starts, held_out_starts
from flexhdp.mlac import TaskSpec
from flexhdp.reference import StartReferences, pd_policy, start_references

QUAD = "flexhdp/Quadrotor2D-v0"


def _env(env_id: str = QUAD, **kwargs: object) -> gym.Env:
    return gym.make(env_id, disable_env_checker=True, **kwargs)


def test_starts_are_drawn_from_their_own_seed_around_s0_with_the_envs_spread() -> None:
    env = _env()
    task = env.unwrapped
    starts = held_out_starts(env, EvaluationConfig(starts=5, seed=7))
    assert starts.shape == (5, 6)
    assert not starts.flags.writeable
    # none of the default spread's draws leaves the bounds, so the starts are the first draws
    z = np.random.default_rng(7).standard_normal((5, 6))
    np.testing.assert_array_equal(starts, task.initial_state + task.start_std * z)
    # the same from a configuration, and start i does not depend on M
    cfg = load_config("paper-ffa")
    more = held_out_starts(cfg, EvaluationConfig(starts=9, seed=7))
    np.testing.assert_array_equal(more[:5], starts)
    assert not np.array_equal(held_out_starts(env, EvaluationConfig(starts=5, seed=8)), starts)


def test_uniform_starts_lie_in_the_box() -> None:
    env = _env()
    ev = EvaluationConfig(starts=64, distribution="uniform", spread=(1, 1, 1, 1, 0.2, 0.5))
    starts = held_out_starts(env, ev)
    offset = np.abs(starts - env.unwrapped.initial_state)
    assert np.all(offset <= np.array(ev.spread))
    assert np.all(offset[:, :4] > 0.0)  # a spread is a spread
    # a spread of zero pins the state at the center
    pinned = held_out_starts(env, dataclasses.replace(ev, spread=(0, 1, 0, 0, 0, 0)))
    np.testing.assert_array_equal(pinned[:, [0, 2, 3, 4, 5]], 0.0)


def test_a_start_outside_the_bounds_is_redrawn_and_an_impossible_one_refused() -> None:
    env = _env()
    task = env.unwrapped
    # 0.5 m below the ground limit z = 0 with a 1 m spread: about a third of the draws are out
    ev = EvaluationConfig(starts=40, center=(0, -0.5, 0, 0, 0, 0), spread=(0, 1, 0, 0, 0, 0))
    starts = held_out_starts(env, ev)
    assert not any(task.is_out_of_bounds(s) for s in starts)
    raw = -0.5 + np.random.default_rng(0).standard_normal((40, 6))[:, 1]
    assert np.any(raw > 0.0)  # the raw draws would have had some out of bounds
    with pytest.raises(ValueError, match=r"'evaluation.spread'.*draws"):
        held_out_starts(env, dataclasses.replace(ev, center=(0, 1.0, 0, 0, 0, 0), spread=(0,) * 6))
    assert MAX_REDRAWS >= 100


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"spread": [0.1] * 5}, r"'evaluation.spread'.*6 entries.*Got \[0.1"),
        ({"center": [0.0] * 7}, r"'evaluation.center'.*6 entries"),
    ],
)
def test_a_distribution_of_the_wrong_dimension_is_refused(table: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        held_out_starts(_env(), EvaluationConfig(**{k: tuple(v) for k, v in table.items()}))


def test_the_pendulum_needs_a_spread() -> None:
    env = _env("flexhdp/MotorPendulum-v0")
    with pytest.raises(ValueError, match=r"'evaluation.spread'.*no start_std"):
        held_out_starts(env, EvaluationConfig())
    ev = EvaluationConfig(starts=4, distribution="uniform", center=(0, 0), spread=(np.pi, 0))
    starts = held_out_starts(env, ev)
    assert np.all(np.abs(starts[:, 0]) <= np.pi) and np.all(starts[:, 1] == 0.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"starts": 0}, r"'starts' parameter of EvaluationConfig must be an int >= 1. Got 0"),
        ({"spread": (0.1, -0.2)}, r"'spread' parameter of EvaluationConfig.*>= 0"),
        ({"distribution": "cauchy"}, r"'distribution' parameter"),
        ({"interval": 0}, r"'interval' parameter"),
        ({"spread": (1.0, 1.0), "center": (0.0,)}, r"'spread'.*as many as center \(1\)"),
    ],
)
def test_bad_evaluation_tables_are_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        EvaluationConfig(**kwargs)


def test_the_table_round_trips_and_leaves_other_configs_alone() -> None:
    cfg = load_config("paper-ffa")
    assert "evaluation" not in config_to_dict(cfg)
    with_table = dataclasses.replace(cfg, evaluation=EvaluationConfig(spread=(1.0,) * 6))
    assert config_from_dict(config_to_dict(with_table)) == with_table
    set_ = apply_overrides(with_table, ["evaluation.starts=4", "evaluation.distribution=uniform"])
    assert set_.evaluation is not None and set_.evaluation.starts == 4
    with pytest.raises(ValueError, match=r"'starts' parameter"):
        apply_overrides(with_table, ["evaluation.starts=0"])


def test_a_flight_from_s0_is_the_greedy_return_and_crashes_are_flagged() -> None:
    env = _env()
    task = TaskSpec.from_env(env)
    s0 = env.unwrapped.initial_state

    def hover(s: np.ndarray) -> np.ndarray:
        return np.array([0.5 * (s[1] + 10.0) + 0.3 * s[3], -0.1 * s[4]])

    def climb(s: np.ndarray) -> np.ndarray:
        return np.array([-0.8, 0.05 * s[2]])  # climbs until it leaves the bounds

    for policy in (hover, climb):
        flights = fly_from_starts(
            env, policy, s0[None], reward=task.reward_function, transition=task.transition
        )
        assert flights.returns[0] == greedy_return(
            _env(), policy, task.reward_function, task.transition, seed=0
        )
    assert flights.out_of_bounds[0]  # the last policy flown, climb, left the bounds
    crash = fly_from_starts(_env(), climb, np.stack([s0, s0]), record_states=True)
    assert crash.out_of_bounds.tolist() == [True, True] and crash.crashed
    assert crash.out_of_bounds_share == 1.0
    assert crash.steps[0] < 150 and crash.states is not None
    assert crash.states[0].shape == (crash.steps[0] + 1, 6)
    calm = fly_from_starts(_env(), hover, np.stack([s0, s0 + 0.1]))
    assert not calm.crashed and calm.steps.tolist() == [150, 150]
    assert calm.worst == min(calm.returns) and calm.mean == pytest.approx(np.mean(calm.returns))


def test_start_references_fly_the_pd_law_as_the_greedy_flights_do() -> None:
    env = _env()
    starts = held_out_starts(env, EvaluationConfig(starts=3, seed=3))
    refs = start_references(QUAD, {}, starts, optimal=False)
    assert refs.optimal is None and refs.pd is not None and refs.pd_gains is not None
    task = TaskSpec.from_env(env)
    flights = fly_from_starts(
        env,
        pd_policy(env.unwrapped, refs.pd_gains),
        starts,
        reward=task.reward_function,
        transition=task.transition,
    )
    np.testing.assert_array_equal(refs.pd, flights.returns)
    zero = fly_from_starts(env, lambda s: np.zeros(2), starts, reward=task.reward_function)
    np.testing.assert_array_equal(refs.do_nothing, zero.returns)
    # the PD law beats doing nothing from every one of these starts
    assert np.all(refs.pd > refs.do_nothing)
    back = StartReferences.from_dict(refs.to_dict())
    np.testing.assert_array_equal(back.pd, refs.pd)
    assert back.pd_gains == refs.pd_gains and back.optimal is None


def test_the_optimum_per_start_is_at_least_the_pd_law() -> None:
    starts = held_out_starts(_env(), EvaluationConfig(starts=2, seed=1))
    refs = start_references(QUAD, {}, starts, pd_gains=(2.0, 0.7, 0.2, 0.06))
    assert refs.optimal is not None and refs.pd is not None
    # the optimiser starts from the PD sequence, so it can only improve on it
    assert np.all(refs.optimal >= refs.pd - 1e-6 * np.abs(refs.pd))
    assert not np.any(refs.optimal_out_of_bounds)
    assert refs.optimal_wall_time > 0.0


def test_the_pendulum_starts_anywhere_with_random_start() -> None:
    env = _env("flexhdp/MotorPendulum-v0", random_start=True)
    starts = np.array([env.reset(seed=i)[0] for i in range(20)])
    assert np.all(starts[:, 1] == 0.0) and np.all(np.abs(starts[:, 0]) <= np.pi)
    assert starts[:, 0].min() < -np.pi / 2 and starts[:, 0].max() > np.pi / 2
    # without it, hanging down at rest as before
    np.testing.assert_array_equal(_env("flexhdp/MotorPendulum-v0").reset(seed=3)[0], [-np.pi, 0])
    with pytest.raises(ValueError, match=r"'start_spread' parameter.*>= 0"):
        _env("flexhdp/MotorPendulum-v0", start_spread=(-1.0, 0.0))
