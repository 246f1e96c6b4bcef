"""A training episode as one compiled call (:mod:`flexhdp.mlac.compiled_episode`).

Two copies of one trial, one through the compiled episode and one through the Python loop of
:func:`flexhdp.mlac.episode.run_episode`, must agree sample by sample: every episode's return,
steps, TD errors and states, every memory's inputs, outputs, ages and traces, the agent's last TD
error and its random stream. The cases cover the switches the kernel takes (the phases and the
hold of a curriculum, the TD target at the measured state, the executed transition, recorded
steps, the three plants, memories whose arrays fill up within an episode) and the agents it
leaves to the loop.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest
from _mlac_helpers import memory_arrays

from flexhdp.config import config_from_dict, config_to_dict, load_config
from flexhdp.envs import QuadraticReward
from flexhdp.mlac import compiled_episode as compiled_module
from flexhdp.mlac import episode as episode_module
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.episode import Episode, run_episode
from flexhdp.mlac.settings import EpisodeSettings
from flexhdp.trial_state import TrialState, start_trial

PATHS = ("compiled", "python")


def _config(preset: str, episodes: int, phase_at: int | None = None, **agent: object) -> Any:
    """``preset`` for ``episodes`` episodes, its first phase change at ``phase_at``, with the
    ``[agent]`` keys ``agent``."""
    d = config_to_dict(load_config(preset))
    d["episodes"], d["record_episodes"] = episodes, []
    for key, value in agent.items():
        if isinstance(value, dict):
            d["agent"][key].update(value)
        else:
            d["agent"][key] = value
    if phase_at is not None:
        d["curriculum"]["phases"][0]["start_episode"] = phase_at
    return config_from_dict(d)


@contextmanager
def _path(path: str, calls: list[bool]) -> Iterator[None]:
    """Episodes on ``path``; ``calls`` records whether each one ran compiled."""
    original = compiled_module.compiled_episode

    def chosen(*args: Any) -> Any:
        run = original(*args) if path == "compiled" else None
        calls.append(run is not None)
        return run

    episode_module.compiled_episode = chosen  # type: ignore[assignment]
    try:
        yield
    finally:
        episode_module.compiled_episode = original


def _trial(
    config: Any,
    path: str,
    *,
    observe: bool = False,
    purge: bool = True,
    before: Callable[[MLACAgent], None] | None = None,
) -> tuple[list[Episode], TrialState, list[bool]]:
    """The trial's episodes as :func:`flexhdp.training.train` runs them (the curriculum, the
    episode, the purge), on ``path``."""
    state = start_trial(config, np.random.SeedSequence(7))
    agent, calls, runs = state.agent, [], []
    with _path(path, calls):
        for episode in range(1, config.episodes + 1):
            plan = state.curriculum.begin_episode(
                agent, episode, state.rng, config.episodes - episode + 1
            )
            agent = plan.agent
            agent.begin_episode(plan.settings)
            if before is not None:
                before(agent)
            s_0, _ = state.env.reset(seed=state.env_seed if episode == 1 else None)
            runs.append(run_episode(agent, state.env, s_0, False, observe))
            if purge:
                agent.purge(state.rng)
    state.agent = agent
    return runs, state, calls


def _assert_same(config: Any, **kw: Any) -> list[bool]:
    """Both paths alike, sample by sample; returns which episodes ran compiled."""
    (runs_c, state_c, calls), (runs_p, state_p, _) = (_trial(config, p, **kw) for p in PATHS)
    for i, (c, p) in enumerate(zip(runs_c, runs_p, strict=True)):
        assert c.episode_return == p.episode_return, i
        assert c.steps == p.steps, i
        np.testing.assert_array_equal(c.td_errors, p.td_errors, err_msg=f"episode {i}")
        np.testing.assert_array_equal(c.states, p.states, err_msg=f"episode {i}")
        assert c.td_errors.shape == p.td_errors.shape and c.states.shape == p.states.shape
    compiled, loop = memory_arrays(state_c.agent), memory_arrays(state_p.agent)
    assert compiled.keys() == loop.keys()
    for key, value in loop.items():
        np.testing.assert_array_equal(compiled[key], value, err_msg=key)
    agent_c, agent_p = state_c.agent, state_p.agent
    assert agent_c.rng.bit_generator.state == agent_p.rng.bit_generator.state
    np.testing.assert_array_equal(agent_c.td_error, agent_p.td_error)
    return calls


@pytest.mark.parametrize(
    ("preset", "episodes", "phase_at", "agent"),
    [
        ("paper-ffa", 14, 6, {}),  # phase 1, the expansion, its hold of 3 episodes, phase 2
        ("paper-ffa", 8, 4, {"td_target": "real", "hold_freezes": "actor"}),
        ("paper-ffa", 8, None, {"transition": "executed", "exploration_fraction": 0.5}),
        ("paper-sfa", 8, None, {}),
        # a critic that stops adding samples at k: calls that set traces but add none
        ("paper-sfa", 6, None, {"critic": {"tolerance": 1.0e3}}),
        ("ffa-3d", 6, 3, {}),
        ("flexhdp-pendulum", 6, None, {}),
    ],
    ids=[
        "paper-ffa",
        "real-target-hold-actor",
        "executed",
        "paper-sfa",
        "critic-at-k",
        "3d",
        "pendulum",
    ],
)
def test_compiled_episodes_are_the_python_loops(
    preset: str, episodes: int, phase_at: int | None, agent: dict[str, object]
) -> None:
    calls = _assert_same(_config(preset, episodes, phase_at, **agent))
    assert sum(calls) >= episodes - 2  # all but the first episodes (the actor short of k)


def test_recorded_steps_are_the_python_loops() -> None:
    """With ``observe`` (an automatic curriculum's evidence) each step's s_t and TD error."""
    calls = _assert_same(_config("paper-ffa", 6, 3), observe=True)
    assert sum(calls) >= 4


def test_memories_that_fill_up_within_an_episode() -> None:
    """Without the purge the memories outgrow their arrays in the middle of an episode: the
    compiled call returns there, the caller settles the samples and calls again."""
    steps: list[int] = []
    kernel = compiled_module.episode_steps

    def counted(*args: Any) -> Any:
        steps.append(1)
        return kernel(*args)

    compiled_module.episode_steps = counted  # type: ignore[assignment]
    try:
        config = _config("paper-ffa", 10, None)
        d = config_to_dict(config)
        for memory in ("actor", "critic", "model"):  # arrays of capacity + 512 slots
            d["agent"][memory]["capacity"] = 40
        calls = _assert_same(config_from_dict(d), purge=False)
    finally:
        compiled_module.episode_steps = kernel
    assert len(steps) > sum(calls)  # some episode needed a second call


def test_a_hold_of_the_actor_and_the_critic() -> None:
    """Every episode held with ``hold_freezes = "actor_critic"``: only the plant model learns,
    the TD error is NaN."""

    def hold(agent: MLACAgent) -> None:
        s = agent._settings
        if len(agent.actor) >= agent.actor.k:
            agent.begin_episode(
                EpisodeSettings(s.exploration_interval, s.exploration_fraction, hold=True)
            )

    calls = _assert_same(_config("paper-ffa", 6, None), before=hold)
    assert sum(calls) >= 4


@pytest.mark.parametrize(
    ("preset", "agent", "compiled"),
    [
        ("paper-ffa", {}, True),
        ("paper-ffa", {"update_order": "paper"}, False),  # its terms query between the updates
        ("paper-ffa", {"lookahead": 3}, False),
        ("ffa-global-model", {}, False),  # no LLR plant model
        ("flexhdp-ffa-any-start", {}, False),  # imagined transitions (and the look-ahead)
    ],
)
def test_which_episodes_run_compiled(preset: str, agent: dict[str, object], compiled: bool) -> None:
    _, _, calls = _trial(_config(preset, 4, None, **agent), "compiled")
    assert calls[-1] is compiled


def test_a_copied_agent_runs_compiled_and_other_dynamics_take_the_loop() -> None:
    """A copy of the agent (the automatic curriculum tries on copies) holds a copy of the env in
    its task's dynamics: the same plant, so its episodes run compiled, with the loop's numbers.
    Dynamics that are not a plant's own transition take the loop."""
    _, state, _ = _trial(_config("paper-ffa", 3, None), "compiled")
    env = state.env
    runs = {}
    for path in PATHS:
        agent = copy.deepcopy(state.agent)
        assert agent.task.transition.__self__ is not env.unwrapped  # type: ignore[attr-defined]
        s_0, _ = env.reset(seed=3)
        calls: list[bool] = []
        with _path(path, calls):
            runs[path] = (run_episode(agent, env, s_0, False, False), memory_arrays(agent))
        assert calls == [path == "compiled"]
    assert runs["compiled"][0].episode_return == runs["python"][0].episode_return
    for key, value in runs["python"][1].items():
        np.testing.assert_array_equal(runs["compiled"][1][key], value, err_msg=key)
    agent = state.agent
    own = agent.task.transition
    agent.task.__dict__["transition"] = lambda s, a: own(s, a)
    s_0, _ = env.reset(seed=3)
    assert compiled_module.compiled_episode(agent, env, s_0, False) is None


def test_a_reward_that_is_not_quadratic_and_a_recorded_episode_take_the_loop() -> None:
    class Scaled(QuadraticReward):  # a subclass may change the reward: its methods are called
        pass

    _, state, _ = _trial(_config("paper-ffa", 3, None), "compiled")
    agent, env = state.agent, state.env
    rho = agent.task.reward_function
    s_0, _ = env.reset(seed=1)
    assert compiled_module.compiled_episode(agent, env, s_0, False) is not None
    agent.task.__dict__["reward_function"] = Scaled(rho.s_desired, rho.Ws, rho.Wa)
    assert compiled_module.compiled_episode(agent, env, s_0, False) is None
    calls: list[bool] = []
    with _path("compiled", calls):
        run_episode(agent, env, s_0, True, False)  # a recorded episode: the trajectory's loop
    assert calls == []


def test_a_step_the_plant_rejects_raises_the_loops_error() -> None:
    """A non-finite action (the actor's outputs made NaN) is refused by the plant on both
    paths, with the same error."""
    messages = []
    for path in PATHS:
        _, state, _ = _trial(_config("paper-ffa", 3, None), path)
        agent = state.agent
        agent.actor._mem.y[: len(agent.actor)] = np.nan
        s_0, _ = state.env.reset(seed=1)
        with _path(path, []), pytest.raises(ValueError) as error:
            run_episode(agent, state.env, s_0, False, False)
        messages.append(str(error.value))
    assert messages[0] == messages[1]
    assert "finite" in messages[0]
