"""flexhdp.MLAC: build, learn, predict (SB3's signature), save and load."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexhdp
from flexhdp.agents import AgentFileError
from flexhdp.agents.learner import MLAC
from flexhdp.config import apply_overrides, config_from_dict, load_config


def _small() -> object:
    return apply_overrides(load_config("flexhdp-ffa"), ["episodes=6", "record_episodes=[]"])


def test_the_package_offers_the_front_door() -> None:
    assert flexhdp.MLAC is MLAC


def test_learn_is_the_trial_of_flexhdp_train_and_goes_on_where_it_stopped(tmp_path) -> None:
    agent = MLAC(_small(), seed=3)
    first = agent.learn(4)
    assert agent.episodes_done == 4 and first.returns.shape == (4,)
    rest = agent.learn(2)
    whole = flexhdp.run_trial(_small(), np.random.SeedSequence(3, spawn_key=rest_key()))
    np.testing.assert_array_equal(np.concatenate([first.returns, rest.returns]), whole.returns)
    agent.save(tmp_path / "a.npz")
    again = MLAC.load(tmp_path / "a.npz")
    assert again.episodes_done == 6 and again.agent.states == agent.agent.states
    obs = np.zeros(6)
    np.testing.assert_array_equal(again.predict(obs)[0], agent.predict(obs)[0])
    agent.close()
    again.close()


def rest_key() -> tuple[int, int]:
    from flexhdp.seeds import agent_seed_key

    return (agent_seed_key("flexhdp-ffa"), 0)


def test_predict_takes_one_observation_or_a_batch_and_changes_nothing() -> None:
    agent = MLAC(_small(), seed=1)
    agent.learn(3)
    rng = np.random.default_rng(0)
    batch = rng.normal(0.0, 0.2, (5, 6))
    actions, state = agent.predict(batch)
    assert state is None and actions.shape == (5, 2)
    for s, a in zip(batch, actions, strict=True):
        np.testing.assert_array_equal(agent.predict(s)[0], a)
        np.testing.assert_array_equal(agent.agent.greedy_action(s), a)
    before = agent.agent.rng.bit_generator.state
    agent.predict(batch, deterministic=False)
    assert agent.agent.rng.bit_generator.state == before  # its own generator
    with pytest.raises(ValueError, match=r"'observation' parameter of MLAC.predict"):
        agent.predict(np.zeros(4))
    agent.close()


def test_stochastic_predict_draws_the_training_exploration() -> None:
    agent = MLAC(_small(), seed=1)
    agent.learn(3)
    s = np.zeros(6)
    greedy = agent.predict(s)[0]
    j = agent.agent.exploration_interval
    draws = []
    for t in range(4 * j):
        a, _ = agent.predict(s, episode_start=np.array([t == 0]), deterministic=False)
        draws.append(a)
    draws = np.array(draws)
    # step 0 and every step off the interval are the greedy action; every j-th is perturbed
    explored = [t for t in range(4 * j) if t > 0 and t % j == 0]
    for t in range(4 * j):
        same = np.array_equal(draws[t], greedy)
        assert same == (t not in explored), t
    agent.close()


def test_evaluate_policy_of_stable_baselines3_takes_the_agent() -> None:
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    agent = MLAC(_small(), seed=2)
    agent.learn(3)
    env = flexhdp.envs.make("flexhdp/Quadrotor2D-v0", pitch="folded")
    mean, std = evaluation.evaluate_policy(agent, env, n_eval_episodes=2, warn=False)
    # the greedy flight from s0, summed by hand with the env's own rewards
    s, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        s, r, terminated, truncated, _ = env.step(agent.predict(s)[0])
        total += r
        done = terminated or truncated
    # (SB3's vectorised env keeps the rewards in float32)
    assert mean == pytest.approx(total, rel=1e-6) and std == pytest.approx(0.0, abs=1e-3)
    env.close()
    agent.close()


class _Upright:
    """rho = -(1 - cos) - 0.1 w^2 - 0.001 u^2 of Pendulum-v1's (cos, sin, w) and torque u."""

    def __call__(self, s, a):
        return -(1.0 - s[0]) - 0.1 * s[2] ** 2 - 0.001 * a[0] ** 2

    def action_gradient(self, s, a):
        return np.array([-0.002 * a[0]])


def own_config() -> object:
    return config_from_dict(
        {
            "name": "pendulum-v1",
            "episodes": 3,
            "evaluation_interval": 0,
            "record_episodes": [],
            "env": {"id": "Pendulum-v1"},
            "agent": {
                "gamma": 0.97,
                "lambda": 0.65,
                "alpha_actor": 0.05,
                "alpha_critic": 0.3,
                "scales": {"c": 1.0, "s": 1.0, "w": 8.0, "u": 2.0},
                "actor": {"k": 10, "capacity": 500, "tolerance": 0.0},
                "critic": {"k": 10, "capacity": 500, "tolerance": 0.0},
                "model": {"k": 10, "capacity": 300, "tolerance": 0.0},
            },
            "curriculum": {"states": ["c", "s", "w"], "actions": ["u"]},
        }
    )


def _pendulum_task(env) -> flexhdp.TaskSpec:
    return flexhdp.TaskSpec.from_env(
        env, state_names=("c", "s", "w"), action_names=("u",), reward_function=_Upright()
    )


def test_an_own_environment_learns_saves_and_loads_onto_the_same_env(tmp_path) -> None:
    env = gym.make("Pendulum-v1")
    agent = MLAC(own_config(), env=env, task=_pendulum_task(env), seed=0)
    result = agent.learn(2)
    assert result.returns.shape == (2,) and len(agent.agent.critic) > 0
    agent.save(tmp_path / "p.npz")
    again = MLAC.load(tmp_path / "p.npz", env=env, task=_pendulum_task(env))
    np.testing.assert_array_equal(
        again.predict(np.array([1.0, 0.0, 0.0]))[0], agent.predict(np.array([1.0, 0.0, 0.0]))[0]
    )
    # another step limit is another env: refused before any step
    other = gym.make("Pendulum-v1", max_episode_steps=50)
    with pytest.raises(ValueError, match=r"'env' parameter of load_trial.*max_episode_steps"):
        MLAC.load(tmp_path / "p.npz", env=other, task=_pendulum_task(other))
    other = gym.make("Pendulum-v1", g=9.0)
    with pytest.raises(ValueError, match=r"'env' parameter of load_trial.*kwargs"):
        MLAC.load(tmp_path / "p.npz", env=other, task=_pendulum_task(other))
    renamed = flexhdp.TaskSpec.from_env(
        env, state_names=("c", "s", "omega"), action_names=("u",), reward_function=_Upright()
    )
    with pytest.raises(ValueError, match=r"state_names"):
        MLAC.load(tmp_path / "p.npz", env=env, task=renamed)
    env.close()


def test_an_agent_loaded_onto_an_env_with_other_kwargs_is_refused(tmp_path) -> None:
    agent = MLAC(_small(), seed=4)
    agent.learn(1)
    agent.save(tmp_path / "a.npz")
    agent.close()
    other = flexhdp.envs.make("flexhdp/Quadrotor2D-v0", pitch="unwrapped")
    with pytest.raises(ValueError, match=r"'env' parameter of load_trial.*pitch"):
        MLAC.load(tmp_path / "a.npz", env=other)
    wide = flexhdp.envs.make("flexhdp/MotorPendulum-v0")
    with pytest.raises(ValueError, match=r"'env' parameter of load_trial"):
        MLAC.load(tmp_path / "a.npz", env=wide)
    other.close()
    wide.close()


def test_a_damaged_or_foreign_file_names_its_path(tmp_path) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(AgentFileError, match=r"bad.npz"):
        MLAC.load(bad)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(AgentFileError, match=r"foreign.npz.*no 'header'"):
        MLAC.load(foreign)
