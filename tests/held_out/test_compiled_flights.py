"""The compiled greedy flights against the Python loop: the same returns, steps and flags."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import EvaluationConfig, config_from_dict, config_to_dict, load_config
from flexhdp.greedy import greedy_return
from flexhdp.held_out import StartFlights, fly_from_starts, held_out_starts
from flexhdp.held_out.compiled import compiled_flights
from flexhdp.mlac import MLACAgent
from flexhdp.training import _greedy_from_s0, train
from flexhdp.trial_state import next_episodes, start_trial

#: Episodes of the short trial: phase 1 (z, zdot, a1) for three, phase 2 (all) after.
PHASE_2 = 4
EPISODES = 6


Flown = dict[int, tuple[int, StartFlights, StartFlights]]


def _short_trial() -> tuple[Flown, MLACAgent, list[tuple[float, float]]]:
    """A short flexhdp-ffa-random-start trial; after each episode, the compiled and the Python
    flights of its greedy policy from 32 starts (a wide spread: many of them crash), and its
    greedy return from s0 both ways."""
    d = config_to_dict(load_config("flexhdp-ffa-random-start"))
    d["episodes"], d["evaluation_interval"], d["record_episodes"] = EPISODES, 0, []
    d["curriculum"]["phases"][0]["start_episode"] = PHASE_2
    config = config_from_dict(d)
    spread = (2.0, 4.0, 2.0, 3.0, 0.8, 3.0)
    starts = held_out_starts(config, EvaluationConfig(starts=32, spread=spread, seed=3))
    env = gym.make(config.env.id, disable_env_checker=True, **config.env.kwargs)
    flown: Flown = {}
    greedy: list[tuple[float, float]] = []

    def fly_both(episode: int, agent: MLACAgent) -> None:
        task = agent.task.transition
        fast = fly_from_starts(
            env,
            agent.greedy_action,
            starts,
            reward=agent.reward,
            transition=task,
            record_states=True,
        )
        # the agent's greedy policy takes the compiled path (an actor with k samples or more),
        assert compiled_flights(env, agent.greedy_action, starts, agent.reward, task, False)
        # a policy that is not the agent's bound method takes the Python loop
        slow = fly_from_starts(
            env,
            lambda s: agent.greedy_action(s),
            starts,
            reward=lambda s, a: agent.reward(s, a),
            transition=task,
            record_states=True,
        )
        flown[episode] = (len(agent.states), fast, slow)
        # the trial's greedy return from s0 (compiled) is greedy_return's (the Python loop)
        python = greedy_return(env, lambda s: agent.greedy_action(s), agent.reward, task, 11)
        greedy.append((_greedy_from_s0(env, agent, 11), python))

    state = start_trial(config, np.random.SeedSequence(5))
    try:
        with next_episodes(state, after_episode=fly_both) as kwargs:
            train(**kwargs)
    finally:
        state.close()
        env.close()
    return flown, state.agent, greedy


@pytest.fixture(scope="module")
def trial() -> tuple[Flown, MLACAgent, list[tuple[float, float]]]:
    return _short_trial()


def test_the_compiled_flights_are_the_python_flights_bit_for_bit(trial: Any) -> None:
    flown, _, _ = trial
    phases = set()
    for episode, (n_states, fast, slow) in flown.items():
        phases.add(n_states)
        np.testing.assert_array_equal(fast.returns, slow.returns, err_msg=f"episode {episode}")
        np.testing.assert_array_equal(fast.steps, slow.steps)
        np.testing.assert_array_equal(fast.out_of_bounds, slow.out_of_bounds)
        assert fast.states is not None and slow.states is not None
        for a, b in zip(fast.states, slow.states, strict=True):
            np.testing.assert_array_equal(a, b)
    assert phases == {2, 4}  # both phases: (z, zdot; a1), then (z, zdot, theta, thetadot; a1, a2)
    crashes = [f.out_of_bounds for _, f, _ in flown.values()]
    assert any(c.any() for c in crashes) and any((~c).any() for c in crashes)


def test_the_greedy_return_from_s0_is_the_python_loops(trial: Any) -> None:
    greedy = trial[2]
    assert len(greedy) == EPISODES
    for fast_return, python_return in greedy:
        assert fast_return == python_return


def test_the_compiled_path_is_taken_for_the_agent_and_left_for_other_policies(trial: Any) -> None:
    flown, agent, _ = trial
    fast = flown[EPISODES][1]
    env = gym.make("flexhdp/Quadrotor2D-v0", disable_env_checker=True, pitch="folded")
    starts = fast.starts
    transition = agent.task.transition
    got = compiled_flights(env, agent.greedy_action, starts, agent.reward, transition, False)
    assert got is not None
    np.testing.assert_array_equal(got[0], fast.returns)
    # the env's own reward, another policy, another env: the Python loop
    assert compiled_flights(env, agent.greedy_action, starts, None, transition, False) is None
    assert compiled_flights(env, agent.value, starts, agent.reward, transition, False) is None
    pend = gym.make("flexhdp/MotorPendulum-v0", disable_env_checker=True)
    assert compiled_flights(pend, agent.greedy_action, starts, agent.reward, None, False) is None
    # without the pure dynamics no step at the out-of-bounds state is counted
    plain = compiled_flights(env, agent.greedy_action, starts, agent.reward, None, False)
    assert plain is not None and np.all(
        plain[0][fast.out_of_bounds] > fast.returns[fast.out_of_bounds]
    )
    env.close()
    pend.close()


def test_a_rejected_query_falls_back_to_the_python_loop_and_its_error(trial: Any) -> None:
    flown, agent, _ = trial
    fast = flown[EPISODES][1]
    env = gym.make("flexhdp/Quadrotor2D-v0", disable_env_checker=True)
    bad = np.array(fast.starts[:2])
    bad[1, 1] = np.nan
    with pytest.raises(ValueError):
        fly_from_starts(env, agent.greedy_action, bad, reward=agent.reward)
    env.close()
