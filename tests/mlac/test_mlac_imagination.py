"""Dyna-style imagined transitions through the plant model (``[agent.imagination]``).

The agent of the hand-worked step (test_mlac_agent: the double integrator, memories that fit
affine functions exactly), learning one real step with and without imagination, so that what
imagination changes and what it must leave alone are seen sample by sample.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from _mlac_helpers import double_integrator, make_config, make_task, memory_arrays
from test_mlac_agent import (
    FAR,
    MODEL_NEAR,
    NEAR,
    S_T,
    actor_f,
    critic_f,
    filled_agent,
    model_f,
)

from flexhdp.agents import continue_trial, load_trial, save_trial
from flexhdp.config import (
    GlobalModelConfig,
    ImaginationConfig,
    MemoryConfig,
    apply_overrides,
    config_to_dict,
    load_config,
)
from flexhdp.envs import QuadraticReward
from flexhdp.llr import Rule
from flexhdp.mlac import imagination as imagination_module
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.settings import EpisodeSettings
from flexhdp.mlac.state import agent_state, restore_agent
from flexhdp.training import run_trial
from flexhdp.trial_state import start_trial


def _agent(table: ImaginationConfig | None, **kw: object) -> MLACAgent:
    """The filled agent of test_mlac_agent, with ``table`` as its [agent.imagination]."""
    return filled_agent(imagination=table, **kw)


def _step(agent: MLACAgent, s_t: np.ndarray = S_T) -> np.ndarray:
    ctx = agent.act(s_t)
    agent.learn(ctx, ctx.action, double_integrator(s_t, ctx.action))
    return ctx.action


TABLE = ImaginationConfig(per_step=3, spread=0.2)
#: The two ways an agent makes its imagined transitions: one compiled call for all of a step's
#: (the double integrator's reward is quadratic and its model an LLR), or the Python loop of
#: imagined_step, which every other agent runs.
PATHS = ["compiled", "python"]


def _on_path(agent: MLACAgent, path: str) -> MLACAgent:
    """``agent``, made to imagine through the Python loop when ``path`` says so."""
    assert agent._imagination is not None
    assert agent._imagination._weights is not None  # the compiled path is the default here
    if path == "python":
        agent._imagination._weights = None
    return agent


def _recording(monkeypatch: pytest.MonkeyPatch, agent: MLACAgent, path: str) -> list[np.ndarray]:
    """The imagined states of the agent's next steps on ``path``, recorded instead of learned."""
    _on_path(agent, path)
    seen: list[np.ndarray] = []
    monkeypatch.setattr(
        imagination_module, "imagined_step", lambda agent, v, s_t, s, c, a: seen.append(s)
    )
    monkeypatch.setattr(
        imagination_module,
        "imagine_compiled",
        lambda agent, v, s_t, states, learn, weights: seen.extend(states),
    )
    return seen


def test_per_step_zero_is_no_table_bit_for_bit() -> None:
    plain, zero = _agent(None), _agent(ImaginationConfig(per_step=0))
    assert zero._imagination is None  # nothing spawned from the agent's generator either
    for s in (S_T, S_T + 0.05, S_T - 0.1):
        _step(plain, s)
        _step(zero, s)
    for key, value in memory_arrays(plain).items():
        np.testing.assert_array_equal(memory_arrays(zero)[key], value, err_msg=key)
    assert plain.rng.bit_generator.state == zero.rng.bit_generator.state


def test_a_trial_with_per_step_zero_is_the_trial_without_the_table() -> None:
    base = apply_overrides(
        load_config("paper-ffa"), ["episodes=3", "curriculum.phases.0.start_episode=2"]
    )
    zero = apply_overrides(base, ["agent.imagination.per_step=0"])
    assert "imagination" not in config_to_dict(base)["agent"]
    a = run_trial(base, np.random.SeedSequence(3))
    b = run_trial(zero, np.random.SeedSequence(3))
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.steps, b.steps)
    assert a.memory_sizes.keys() == b.memory_sizes.keys()
    for name, sizes in a.memory_sizes.items():
        np.testing.assert_array_equal(b.memory_sizes[name], sizes)


def test_imagined_updates_leave_traces_model_and_old_ages_alone() -> None:
    plain, dyna = _agent(None), _agent(TABLE)
    assert np.array_equal(_step(plain), _step(dyna))  # the real step is the same
    p, d = memory_arrays(plain), memory_arrays(dyna)
    n_cr, n_ac = len(plain.critic), len(plain.actor)
    # the plant model: not one bit changed by the imagined transitions
    for field in ("inputs", "outputs", "ages"):
        np.testing.assert_array_equal(d[f"model.{field}"], p[f"model.{field}"])
    # the critic's traces of the real trajectory stand; imagined samples carry none
    np.testing.assert_array_equal(d["critic.traces"][:n_cr], p["critic.traces"])
    assert not d["critic.traces"][n_cr:].any()
    # no age is reset or advanced; the imagined samples enter at age 0
    np.testing.assert_array_equal(d["critic.ages"][:n_cr], p["critic.ages"])
    np.testing.assert_array_equal(d["actor.ages"][:n_ac], p["actor.ages"])
    assert not d["critic.ages"][n_cr:].any() and not d["actor.ages"][n_ac:].any()
    # ... and the actor and critic learned from them: new samples, changed outputs
    assert len(dyna.critic) == n_cr + 3 and len(dyna.actor) == n_ac + 3
    assert not np.array_equal(d["critic.outputs"][:n_cr], p["critic.outputs"])
    assert not np.array_equal(d["actor.outputs"][:n_ac], p["actor.outputs"])
    # the real step's TD error is the one recorded, not an imagined one
    assert dyna.td_error == plain.td_error


def test_one_imagined_transition_is_the_trace_free_step_at_the_imagined_state() -> None:
    """The numbers of eq. 4, 5, 12, 13 at s~, worked out from the plain agent's memories."""
    table = ImaginationConfig(per_step=1, spread=0.3)
    plain, dyna = _agent(None), _agent(table)
    assert dyna._imagination is not None
    draw = copy.deepcopy(dyna._imagination.rng)
    _step(plain)
    _step(dyna)
    s = S_T[:2] + 0.3 * draw.standard_normal(2)  # scales w = 1
    s_full = np.array([s[0], s[1], S_T[2]])
    q_ac = plain.actor.query(s)
    a = q_ac.value
    s_next = plain.predict_next(s_full, a)
    q_cr = plain.critic.query(s)
    r = plain.reward(s_full, np.array([a[0], 0.0]))
    delta = r + 0.9 * plain.critic.query(s_next).value[0] - q_cr.value[0]
    g = plain.policy_gradient(s_full, a)  # "code" order: the memories before the updates
    n = len(plain.critic)
    expected_cr = plain.critic.outputs[:, 0].copy()
    expected_cr[q_cr.indices] += 0.2 * delta
    np.testing.assert_allclose(dyna.critic.outputs[:n, 0], expected_cr, rtol=0, atol=1e-12)
    assert dyna.critic.outputs[n, 0] == pytest.approx(q_cr.value[0] + 0.2 * delta, abs=1e-12)
    np.testing.assert_allclose(dyna.critic.inputs[n], s, rtol=0, atol=0)
    expected_ac = plain.actor.outputs[:, 0].copy()
    expected_ac[q_ac.indices] += 0.1 * g[0]
    np.testing.assert_allclose(dyna.actor.outputs[:n, 0], expected_ac, rtol=0, atol=1e-12)
    assert dyna.actor.outputs[n, 0] == pytest.approx(a[0] + 0.1 * g[0], abs=1e-12)


@pytest.mark.parametrize("lookahead", [None, 3])
@pytest.mark.parametrize(
    "table",
    [
        TABLE,
        ImaginationConfig(per_step=2, spread=0.5, at_target=2),
        ImaginationConfig(per_step=4, spread=0.3, learn="critic"),
        ImaginationConfig(per_step=4, spread=0.3, learn="actor"),
        ImaginationConfig(per_step=80, spread=0.5),
    ],
    ids=["per_step", "at_target", "critic", "actor", "many"],
)
def test_the_compiled_transitions_are_the_python_loops(
    monkeypatch: pytest.MonkeyPatch, table: ImaginationConfig, lookahead: int | None
) -> None:
    """Sample by sample over eight real steps: bit for bit for eq. 4; with the look-ahead, whose
    products are BLAS's on both paths, to 1e-12. With 80 transitions a step and a capacity of 4
    the memories outgrow their arrays (capacity + 512 slots) in the middle of a step's, so the
    compiled path settles and calls again from where it stopped."""
    calls: list[int] = []
    kernel = imagination_module.imagined_transitions

    def counted(*args: object) -> tuple[int, int, int, int]:
        calls.append(1)
        return kernel(*args)

    monkeypatch.setattr(imagination_module, "imagined_transitions", counted)
    small = MemoryConfig(k=3, capacity=4, tolerance=0.0)
    sizes = {"actor": small, "critic": small} if table.per_step == 80 else {}
    agents = {p: _on_path(_agent(table, lookahead=lookahead, **sizes), p) for p in PATHS}
    states = [S_T + d for d in (0.0, 0.05, -0.1, 0.2, -0.15, 0.1, 0.3, -0.05)]
    for s in states:
        for agent in agents.values():
            _step(agent, s)
    if sizes:
        assert len(calls) > len(states)  # some step's transitions needed a second call
    compiled, loop = (memory_arrays(agents[p]) for p in PATHS)
    assert compiled.keys() == loop.keys()
    for key, value in loop.items():
        assert compiled[key].shape == value.shape, key
        if lookahead is None:
            np.testing.assert_array_equal(compiled[key], value, err_msg=key)
        else:
            np.testing.assert_allclose(compiled[key], value, rtol=1e-12, atol=1e-14, err_msg=key)
    grown = len(agents["python"].critic) + len(agents["python"].actor)
    assert grown > 2 * (4 + len(states))  # the imagined transitions added samples


def test_a_critic_short_of_k_samples_gains_them_before_it_updates() -> None:
    """The critic starts with one sample (k = 3): the imagined transitions add samples, and the
    update of eq. 13 begins once it holds k, on both paths alike."""
    agents = {}
    for path in PATHS:
        agent = MLACAgent(
            make_task(),
            make_config(imagination=ImaginationConfig(per_step=2, spread=0.2)),
            ["p", "v"],
            ["u"],
            np.random.default_rng(0),
        )
        for x in [*NEAR, FAR]:
            agent.actor.add(x, actor_f(x), rule=Rule.TOLERANCE)
        for x in [*MODEL_NEAR, FAR]:
            agent.model.add(x, model_f(x), rule=Rule.NEW_KEY)
        agent.critic.add(FAR, critic_f(FAR), rule=Rule.TOLERANCE)
        agents[path] = _on_path(agent, path)
        _step(agent)
    assert len(agents["python"].critic) == 4  # 1, the real step's, then the two imagined
    compiled, loop = (memory_arrays(agents[p]) for p in PATHS)
    for key, value in loop.items():
        np.testing.assert_array_equal(compiled[key], value, err_msg=key)


@pytest.mark.parametrize("path", PATHS)
def test_a_non_finite_imagined_state_is_refused(path: str) -> None:
    """A non-finite s~ reaches no memory: the first query refuses it, on either path, after the
    real step has learned."""
    plain, agent = _agent(None), _on_path(_agent(TABLE), path)
    assert agent._imagination is not None
    agent._imagination.sigma(agent._vars, agent.states)[0] = np.nan  # s~ = s_t + nan
    _step(plain)
    with pytest.raises(ValueError, match=r"'x' parameter of LLR.query must be finite"):
        _step(agent)
    for key, value in memory_arrays(plain).items():
        np.testing.assert_array_equal(memory_arrays(agent)[key], value, err_msg=key)


@pytest.mark.parametrize(
    ("overrides", "compiled"),
    [
        ({}, True),
        ({"update_order": "paper"}, False),  # the terms would query between the two updates
        ({"global_model": GlobalModelConfig()}, False),  # no LLR plant model to compile
    ],
)
def test_which_agents_imagine_compiled(overrides: dict[str, object], compiled: bool) -> None:
    imagination = _agent(TABLE, **overrides)._imagination
    assert imagination is not None
    assert (imagination._weights is not None) is compiled


def test_a_reward_that_is_not_quadratic_imagines_through_the_loop() -> None:
    class Scaled(QuadraticReward):  # a subclass may change the reward: its methods are called
        pass

    base = make_task().reward_function
    assert isinstance(base, QuadraticReward)
    task = dataclasses.replace(
        make_task(), reward_function=Scaled(base.s_desired, base.Ws, base.Wa)
    )
    agent = MLACAgent(
        task, make_config(imagination=TABLE), ["p", "v"], ["u"], np.random.default_rng(0)
    )
    assert agent._imagination is not None and agent._imagination._weights is None


@pytest.mark.parametrize("learn", ["critic", "actor"])
def test_learn_picks_the_memories(learn: str) -> None:
    plain, dyna = _agent(None), _agent(ImaginationConfig(per_step=2, learn=learn))
    _step(plain)
    _step(dyna)
    grown = {
        name: len(dyna.memories()[name]) - len(plain.memories()[name])
        for name in ("actor", "critic")
    }
    assert grown == ({"actor": 0, "critic": 2} if learn == "critic" else {"actor": 2, "critic": 0})


@pytest.mark.parametrize("path", PATHS)
def test_the_imagined_states_spread_as_configured(
    monkeypatch: pytest.MonkeyPatch, path: str
) -> None:
    table = ImaginationConfig(per_step=4000, spread=0.5, spread_by_state={"v": 0.1})
    scales = {"p": 2.0, "v": 3.0, "w": 1.0, "u": 1.0, "b": 1.0}
    agent = _agent(table, scales=scales)
    seen = _recording(monkeypatch, agent, path)
    _step(agent)
    draws = np.array(seen) - S_T[:2]
    assert draws.shape == (4000, 2)
    # sigma = spread * w: 0.5 * 2 for p, 0.1 * 3 for v (std error ~1.1 % at n = 4000)
    np.testing.assert_allclose(draws.std(axis=0), [1.0, 0.3], rtol=0.05)
    np.testing.assert_allclose(draws.mean(axis=0), [0.0, 0.0], atol=0.05)


@pytest.mark.parametrize("path", PATHS)
def test_at_target_draws_around_the_rewards_target_after_the_visited_ones(
    monkeypatch: pytest.MonkeyPatch, path: str
) -> None:
    """per_step draws around s_t, then at_target around s_desired, from the same stream and
    with the same spreads."""
    table = ImaginationConfig(per_step=2, spread=0.5, spread_by_state={"v": 0.1}, at_target=3000)
    scales = {"p": 2.0, "v": 3.0, "w": 1.0, "u": 1.0, "b": 1.0}
    agent = _agent(table, scales=scales)
    assert agent._imagination is not None
    draw = copy.deepcopy(agent._imagination.rng)
    seen = _recording(monkeypatch, agent, path)
    _step(agent)
    assert len(seen) == 3002
    sigma = np.array([0.5, 0.1]) * np.array([2.0, 3.0])  # spread * w, as the agent forms it
    np.testing.assert_array_equal(seen[0], S_T[:2] + sigma * draw.standard_normal(2))
    np.testing.assert_array_equal(seen[1], S_T[:2] + sigma * draw.standard_normal(2))
    np.testing.assert_array_equal(seen[2], sigma * draw.standard_normal(2))  # s_desired = 0
    at_target = np.array(seen[2:])
    np.testing.assert_allclose(at_target.std(axis=0), sigma, rtol=0.05)
    np.testing.assert_allclose(at_target.mean(axis=0), [0.0, 0.0], atol=0.05)


@pytest.mark.parametrize("at_target", [None, 0])
def test_at_target_left_out_or_zero_is_per_step_alone_bit_for_bit(at_target: int | None) -> None:
    plain = _agent(ImaginationConfig(per_step=2, spread=0.2))
    other = _agent(ImaginationConfig(per_step=2, spread=0.2, at_target=at_target))
    for s in (S_T, S_T + 0.05):
        _step(plain, s)
        _step(other, s)
    for key, value in memory_arrays(plain).items():
        np.testing.assert_array_equal(memory_arrays(other)[key], value, err_msg=key)


def test_at_target_alone_imagines() -> None:
    plain, dyna = _agent(None), _agent(ImaginationConfig(per_step=0, at_target=2))
    assert dyna._imagination is not None
    _step(plain)
    _step(dyna)
    assert len(dyna.critic) == len(plain.critic) + 2


def test_at_target_needs_the_rewards_target() -> None:
    class NoTarget:
        def __call__(self, s: np.ndarray, a: np.ndarray) -> float:
            return 0.0

        def action_gradient(self, s: np.ndarray, a: np.ndarray) -> np.ndarray:
            return np.zeros(2)

    task = dataclasses.replace(make_task(), reward_function=NoTarget())
    table = ImaginationConfig(at_target=1)
    with pytest.raises(ValueError, match=r"'at_target'.*s_desired.*NoTarget.*1"):
        MLACAgent(task, make_config(imagination=table), ["p", "v"], ["u"], np.random.default_rng(0))


def test_nothing_is_imagined_before_the_model_holds_k_samples() -> None:
    agent = MLACAgent(
        make_task(), make_config(imagination=TABLE), ["p", "v"], ["u"], np.random.default_rng(1)
    )
    _step(agent)
    assert len(agent.critic) == len(agent.actor) == 1  # the real step's samples only


def test_holds_and_start_episode() -> None:
    cfg = make_config(imagination=dataclasses.replace(TABLE, start_episode=3))
    assert [EpisodeSettings.of(cfg, episode=e, episodes=5).imagine for e in (1, 2, 3, 5)] == [
        False,
        False,
        True,
        True,
    ]
    assert EpisodeSettings.of(make_config(), episode=1, episodes=5).imagine
    settings_of = {
        "off": EpisodeSettings(2, 0.3, imagine=False),
        "frozen": EpisodeSettings(2, 0.3, hold=True),  # actor_critic: only the model learns
    }
    for settings in settings_of.values():
        plain, dyna = _agent(None), _agent(TABLE)
        for agent in (plain, dyna):
            agent.begin_episode(settings)
            _step(agent)
        for key, value in memory_arrays(plain).items():
            np.testing.assert_array_equal(memory_arrays(dyna)[key], value, err_msg=key)
    plain, dyna = _agent(None, hold_freezes="actor"), _agent(TABLE, hold_freezes="actor")
    for agent in (plain, dyna):
        agent.begin_episode(EpisodeSettings(2, 0.3, hold=True))
        _step(agent)
    # a hold of the actor only: the critic imagines on, the actor does not
    assert len(dyna.actor) == len(plain.actor) == 4
    np.testing.assert_array_equal(dyna.actor.outputs, plain.actor.outputs)
    assert len(dyna.critic) == len(plain.critic) + 3


def test_a_saved_agent_with_imagination_round_trips() -> None:
    agent = _agent(TABLE)
    _step(agent)
    meta, arrays = agent_state(agent)
    assert "imagination_rng" in meta
    back = restore_agent(meta, arrays, agent.task, agent.config)
    for a in (agent, back):
        for s in (S_T + 0.1, S_T - 0.2):
            _step(a, s)
    for key, value in memory_arrays(agent).items():
        np.testing.assert_array_equal(memory_arrays(back)[key], value, err_msg=key)
    # an agent without the table writes no such key (files as they were before it)
    assert "imagination_rng" not in agent_state(_agent(None))[0]
    with pytest.raises(ValueError, match="imagination generator"):
        restore_agent(meta, arrays, agent.task, make_config())


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("agent.imagination.per_step=-1", r"'per_step' parameter of \[agent.imagination\].*>= 0"),
        ("agent.imagination.spread=-0.1", r"'spread' parameter of \[agent.imagination\].*>= 0"),
        (
            "agent.imagination.spread_by_state.zdot=-1.0",
            r"'spread_by_state.zdot' parameter of \[agent.imagination\].*>= 0",
        ),
        ("agent.imagination.per_step=1.5", r"per_step"),
        ("agent.imagination.learn='both'", r"'learn' parameter of \[agent.imagination\]"),
        ("agent.imagination.start_episode=0", r"'start_episode'.*>= 1"),
        ("agent.imagination.at_target=-2", r"'at_target' parameter of \[agent.imagination\].*>= 0"),
    ],
)
def test_bad_tables_are_refused(override: str, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        apply_overrides(load_config("paper-ffa"), [override])


def test_a_spread_of_an_unknown_state_is_refused_when_the_agent_is_built() -> None:
    table = ImaginationConfig(spread_by_state={"q": 0.1})
    with pytest.raises(ValueError, match=r"'spread_by_state'.*environment's states.*'q'"):
        MLACAgent(
            make_task(), make_config(imagination=table), ["p", "v"], ["u"], np.random.default_rng(0)
        )


def test_a_trial_saved_and_continued_with_imagination_is_the_uninterrupted_one(
    tmp_path: Path,
) -> None:
    """Through the saved-agent file: the imagined states' generator is stored and restored."""
    config = apply_overrides(
        load_config("flexhdp-ffa"),
        [
            "episodes=6",
            "curriculum.phases.0.start_episode=5",  # held from 5 on: no imagination then
            "agent.imagination.per_step=2",
            "agent.imagination.start_episode=2",
        ],
    )
    seed = np.random.SeedSequence(31, spawn_key=(5, 0))
    whole = run_trial(config, seed)
    state = start_trial(config, seed)
    continue_trial(state, 2)  # episode 2 imagines; 3 and 4 imagine after the restore
    path = save_trial(tmp_path / "after-2.npz", state, seed)
    state.close()
    loaded, _ = load_trial(path)
    try:
        rest = continue_trial(loaded)
    finally:
        loaded.close()
    # the continued record holds episodes 3-6
    for name in ("returns", "steps"):
        np.testing.assert_array_equal(getattr(rest, name), getattr(whole, name)[2:], err_msg=name)
    for name, sizes in whole.memory_sizes.items():
        np.testing.assert_array_equal(rest.memory_sizes[name], sizes[2:], err_msg=name)
    # and imagination changed the trial (it is not a no-op)
    plain = run_trial(apply_overrides(config, ["agent.imagination.per_step=0"]), seed)
    assert not np.array_equal(plain.memory_sizes["critic"], whole.memory_sizes["critic"])
