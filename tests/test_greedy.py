"""Greedy evaluation: which episodes, what a rollout sums, and that it changes nothing."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import apply_overrides, load_config
from flexhdp.greedy import evaluation_episodes, greedy_return
from flexhdp.mlac import MLACAgent, TaskSpec
from flexhdp.training import run_trial, train


def _short_ffa(*extra: str):
    return apply_overrides(
        load_config("paper-ffa"),
        ["episodes=7", "curriculum.phases.0.start_episode=4", *extra],
    )


def test_evaluation_episodes() -> None:
    assert evaluation_episodes(10, 3) == {3, 6, 9, 10}
    assert evaluation_episodes(10, 1) == set(range(1, 11))
    assert evaluation_episodes(9, 3) == {3, 6, 9}
    assert evaluation_episodes(10, 20) == {10}
    assert evaluation_episodes(10, 0) == set()


def test_greedy_return_sums_the_rewards_of_a_manual_rollout() -> None:
    """A fixed controller that leaves the bounds: the out-of-bounds step counts, as in training."""
    env = gym.make("flexhdp/Quadrotor2D-v0", disable_env_checker=True)
    task = TaskSpec.from_env(env)
    assert task.transition is not None

    def policy(s: np.ndarray) -> np.ndarray:
        return np.array([-0.8, 0.05 * s[2]])  # climbs and tilts until it leaves the bounds

    total, s = 0.0, env.reset(seed=0)[0]
    steps = 0
    while True:
        a = policy(s)
        s_next, _, terminated, truncated, _ = env.step(a)
        total += task.reward_function(s, a)
        steps += 1
        if terminated:
            total += task.reward_function(s_next, policy(s_next))
            break
        if truncated:
            break
        s = s_next
    assert terminated and steps < 150  # the case with the extra step
    got = greedy_return(env, policy, task.reward_function, task.transition, seed=0)
    assert got == total  # the same additions in the same order
    # without pure dynamics the out-of-bounds step is not counted
    short = greedy_return(env, policy, task.reward_function, None, seed=0)
    assert short == total - task.reward_function(s_next, policy(s_next))


def test_greedy_action_changes_nothing_and_draws_nothing() -> None:
    cfg = _short_ffa()
    env = gym.make(cfg.env.id, disable_env_checker=True, **cfg.env.kwargs)
    task = TaskSpec.from_env(env)
    rng = np.random.default_rng(3)
    agent = MLACAgent(task, cfg.agent, cfg.curriculum.states, cfg.curriculum.actions, rng)
    s0 = env.reset(seed=0)[0]
    # fewer than k samples: the centre of the range, with no draw from the agent's generator
    state = rng.bit_generator.state
    np.testing.assert_array_equal(agent.greedy_action(s0), [0.0, 0.0])
    assert rng.bit_generator.state == state
    # learn a few steps, then compare every array of every memory before and after
    s = s0
    for t in range(60):
        ctx = agent.act(s)
        a = ctx.action
        a_exec = agent.explore(a, t)
        s_next = env.step(a_exec)[0]
        agent.learn(ctx, a_exec, s_next)
        s = s_next
    assert len(agent.actor) >= agent.actor.k

    def contents(mem):
        return {f: np.array(getattr(mem, f)) for f in ("keys", "outputs", "ages", "traces")}

    before = {n: contents(m) for n, m in agent.memories().items()}
    state = rng.bit_generator.state
    a = agent.greedy_action(s)
    np.testing.assert_array_equal(
        a[agent.action_indices], agent.actor.query(s[agent.state_indices]).value
    )
    assert rng.bit_generator.state == state
    for name, mem in agent.memories().items():
        after = contents(mem)
        assert after.keys() == before[name].keys()
        for key, value in before[name].items():
            np.testing.assert_array_equal(after[key], value, err_msg=f"{name}.{key}")


def test_evaluation_leaves_the_training_unchanged() -> None:
    """Exact by construction: the evaluation runs on its own env and draws nothing."""
    seed = np.random.SeedSequence(11)
    on = run_trial(_short_ffa("evaluation_interval=2"), seed, record_episodes=[7])
    off = run_trial(_short_ffa("evaluation_interval=0"), seed, record_episodes=[7])
    np.testing.assert_array_equal(on.returns, off.returns)
    np.testing.assert_array_equal(on.steps, off.steps)
    for k in on.memory_sizes:
        np.testing.assert_array_equal(on.memory_sizes[k], off.memory_sizes[k])
    for k in on.trajectories[7]:
        np.testing.assert_array_equal(on.trajectories[7][k], off.trajectories[7][k])
    assert np.isnan(off.greedy_returns).all()
    measured = np.flatnonzero(~np.isnan(on.greedy_returns)) + 1
    assert measured.tolist() == [2, 4, 6, 7]
    assert np.all(on.greedy_returns[measured - 1] < 0)
    # and the greedy returns are themselves a function of (config, seed)
    again = run_trial(_short_ffa("evaluation_interval=2"), seed, record_episodes=[])
    np.testing.assert_array_equal(again.greedy_returns, on.greedy_returns)


def test_evaluation_interval_is_checked() -> None:
    with pytest.raises(ValueError, match=r"evaluation_interval.*-1"):
        apply_overrides(load_config("paper-ffa"), ["evaluation_interval=-1"])


def test_train_refuses_an_evaluation_env_that_is_not_one() -> None:
    from flexhdp.mlac import Curriculum

    cfg = _short_ffa()
    env = gym.make(cfg.env.id, disable_env_checker=True, **cfg.env.kwargs)
    task = TaskSpec.from_env(env)
    curriculum = Curriculum(cfg.curriculum, task)
    agent = MLACAgent(
        task, cfg.agent, curriculum.states, curriculum.actions, np.random.default_rng(0)
    )
    with pytest.raises(TypeError, match="evaluation_env"):
        train(agent, env, curriculum, 2, np.random.default_rng(1), evaluation_env="env")
    # the training env itself, or behind another wrapper: its seeded resets would reseed training
    for same in (env, gym.wrappers.TimeLimit(env.unwrapped, 10)):
        with pytest.raises(ValueError, match=r"evaluation_env.*second instance of env"):
            train(agent, env, curriculum, 2, np.random.default_rng(1), evaluation_env=same)
    with pytest.raises(ValueError, match=r"evaluation_interval.*>= 0.*-2"):
        train(agent, env, curriculum, 2, np.random.default_rng(1), evaluation_interval=-2)


def test_the_greedy_curve_is_greedy_return_from_the_seeded_reset() -> None:
    # On a random-start env a wrong s0 (another draw, or the env's stream instead of the seed)
    # would fly from elsewhere: every episode's greedy return is greedy_return's from
    # reset(seed=evaluation_seed), flown by the Python loop on a fresh env
    from flexhdp.trial_state import next_episodes, start_trial

    config = apply_overrides(
        load_config("flexhdp-ffa-random-start"),
        ["episodes=4", "evaluation_interval=1", "record_episodes=[]"],
    )
    config = dataclasses.replace(config, evaluation=None)
    env = gym.make(config.env.id, disable_env_checker=True, **config.env.kwargs)
    expected: list[float] = []
    state = start_trial(config, np.random.SeedSequence(3))
    try:
        with next_episodes(state) as kwargs:
            seed = kwargs["evaluation_seed"]

            def python_loop(episode: int, agent: MLACAgent) -> None:
                policy = lambda s: agent.greedy_action(s)  # noqa: E731 - not the compiled path
                transition = agent.task.transition
                expected.append(greedy_return(env, policy, agent.reward, transition, seed=seed))

            kwargs["after_episode"] = python_loop
            result = train(**kwargs)
    finally:
        state.close()
        env.close()
    assert len(expected) == 4
    np.testing.assert_array_equal(result.greedy_returns, expected)
    # the starts differ from seed to seed, so the curve says where the flights began
    assert not np.array_equal(env.reset(seed=seed)[0], env.reset(seed=seed + 1)[0])
