"""The compiled greedy flights against the Python loop: the same returns, steps and flags."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import config_from_dict, config_to_dict, load_config
from flexhdp.greedy import greedy_return
from flexhdp.held_out import StartFlights, fly_from_starts, held_out_starts
from flexhdp.held_out.compiled import compiled_flights
from flexhdp.mlac import MLACAgent
from flexhdp.training import _greedy_from_s0, train
from flexhdp.trial_state import next_episodes, start_trial

#: The short trials: preset -> (episodes, the phases' first episodes, factor on the preset's
#: start spread, the numbers of active states its phases have). The 2D one is also the fixture
#: of the tests after the first.
CASES = {
    "flexhdp-ffa-random-start": (6, [4], 4.0, {2, 4}),
    "ffa-3d-random-start": (6, [3, 4, 5], 3.0, {2, 4, 6, 7}),
    "flexhdp-pendulum-any-angle": (3, [], 1.0, {2}),
}
EPISODES = 6

Flown = dict[int, tuple[int, StartFlights, StartFlights]]


def _config(preset: str) -> Any:
    episodes, phases, _, _ = CASES[preset]
    d = config_to_dict(load_config(preset))
    d["episodes"], d["evaluation_interval"], d["record_episodes"] = episodes, 0, []
    for phase, first in zip(d["curriculum"].get("phases", []), phases, strict=True):
        phase["start_episode"] = first
    return config_from_dict(d)


def _short_trial(preset: str) -> tuple[Flown, MLACAgent, list[tuple[float, float]]]:
    """A short trial of ``preset``; after each episode, the compiled and the Python flights of
    its greedy policy from 32 starts (a wider spread than the preset's: on the quadrotors many
    of them crash), and its greedy return from s0 both ways."""
    config = _config(preset)
    table = load_config(preset).evaluation
    wide = np.array(table.spread) * CASES[preset][2]
    starts = held_out_starts(config, dataclasses.replace(table, spread=tuple(wide), seed=3))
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
        greedy.append((_greedy_from_s0(env, agent, env.reset(seed=11)[0]), python))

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
    return _short_trial("flexhdp-ffa-random-start")


def _assert_same(flown: Flown) -> None:
    for episode, (_, fast, slow) in flown.items():
        np.testing.assert_array_equal(fast.returns, slow.returns, err_msg=f"episode {episode}")
        np.testing.assert_array_equal(fast.steps, slow.steps)
        np.testing.assert_array_equal(fast.out_of_bounds, slow.out_of_bounds)
        assert fast.states is not None and slow.states is not None
        for a, b in zip(fast.states, slow.states, strict=True):
            np.testing.assert_array_equal(a, b)


def test_the_compiled_flights_are_the_python_flights_bit_for_bit(trial: Any) -> None:
    flown, _, _ = trial
    _assert_same(flown)
    # both phases: (z, zdot; a1), then (z, zdot, theta, thetadot; a1, a2)
    assert {n for n, _, _ in flown.values()} == CASES["flexhdp-ffa-random-start"][3]
    crashes = [f.out_of_bounds for _, f, _ in flown.values()]
    assert any(c.any() for c in crashes) and any((~c).any() for c in crashes)


@pytest.mark.parametrize("preset", ["ffa-3d-random-start", "flexhdp-pendulum-any-angle"])
def test_the_other_plants_flights_are_the_python_flights_bit_for_bit(preset: str) -> None:
    flown, _, greedy = _short_trial(preset)
    _assert_same(flown)
    assert {n for n, _, _ in flown.values()} == CASES[preset][3]
    for fast_return, python_return in greedy:
        assert fast_return == python_return
    crashes = np.concatenate([f.out_of_bounds for _, f, _ in flown.values()])
    if preset.startswith("ffa-3d"):
        assert crashes.any() and (~crashes).any()
    else:
        assert not crashes.any()  # the swing-up never terminates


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
    pend = gym.make("Pendulum-v1")  # a Gymnasium env, not one of flexhdp's plants
    assert compiled_flights(pend, agent.greedy_action, starts, agent.reward, None, False) is None
    human = gym.make("flexhdp/Quadrotor2D-v0", disable_env_checker=True)
    human.unwrapped.render_mode = "human"  # rendering: the Python loop (no window opened here)
    assert compiled_flights(human, agent.greedy_action, starts, agent.reward, None, False) is None
    # without the pure dynamics no step at the out-of-bounds state is counted
    plain = compiled_flights(env, agent.greedy_action, starts, agent.reward, None, False)
    assert plain is not None and np.all(
        plain[0][fast.out_of_bounds] > fast.returns[fast.out_of_bounds]
    )
    env.close()
    pend.close()


def test_a_bad_start_raises_the_envs_error(trial: Any) -> None:
    flown, agent, _ = trial
    fast = flown[EPISODES][1]
    env = gym.make("flexhdp/Quadrotor2D-v0", disable_env_checker=True)
    bad = np.array(fast.starts[:2])
    bad[1, 1] = np.nan
    with pytest.raises(ValueError):
        fly_from_starts(env, agent.greedy_action, bad, reward=agent.reward)
    env.close()
