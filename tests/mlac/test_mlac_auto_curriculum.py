"""The automatic curriculum (``[curriculum.auto]``): the stall test on synthetic curves, the
TD-error relevance, exact copies and reverts, forward selection against a control, forgetting,
the decision log and its file, and the configuration's errors."""

from __future__ import annotations

import copy
import pickle
import types

import gymnasium as gym
import numpy as np
import pytest
from _mlac_helpers import double_integrator, make_config, make_task

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import (
    AutoCurriculumConfig,
    CurriculumConfig,
    apply_overrides,
    config_from_dict,
    config_to_dict,
    load_config,
)
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.auto_curriculum import AutoCurriculum
from flexhdp.mlac.decision import Decision
from flexhdp.mlac.relevance import td_relevance
from flexhdp.mlac.settings import EpisodeSettings
from flexhdp.mlac.stall import stall_test
from flexhdp.mlac.task import TaskSpec
from flexhdp.results import (
    TrialIdentity,
    TrialRecord,
    TrialResult,
    active_at,
    read_decisions,
    write_decisions,
)
from flexhdp.training import run_trial
from flexhdp.trial_state import check_config

# -- the stall test ---------------------------------------------------------------------------


def _curves(slope: float, n_curves: int, window: int, seed: int) -> np.ndarray:
    """Synthetic returns: -500 + slope * episode + N(0, 20^2) noise, one curve per row."""
    rng = np.random.default_rng(seed)
    return -500.0 + slope * np.arange(window) + rng.normal(0.0, 20.0, (n_curves, window))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_stall_test_on_synthetic_curves(seed: int) -> None:
    """Over 400 curves of 10 episodes: a climb of 15 per episode (noise sd 20) is almost never
    called a stall, a flat curve is called one at about 1 - alpha, a falling one always."""
    stalled = {
        name: np.mean([stall_test(c, 0.05).stalled for c in _curves(slope, 400, 10, seed)])
        for name, slope in (("climb", 15.0), ("flat", 0.0), ("fall", -15.0))
    }
    # measured over seeds 1-3: climb 0.00, flat 0.96-0.97, fall 1.00
    assert stalled["climb"] < 0.05
    assert 0.90 <= stalled["flat"] <= 0.99
    assert stalled["fall"] == 1.0


def test_the_stall_test_ignores_the_scale_of_a_diverged_episode() -> None:
    climb = [-900.0, -700.0, -500.0, -400.0, -300.0, -250.0, -200.0, -180.0, -150.0, -140.0]
    diverged = [*climb[:4], -1e6, *climb[5:]]  # one rank out of place, whatever its size
    assert not stall_test(climb).stalled
    assert not stall_test(diverged).stalled
    assert stall_test([-100.0] * 5) == stall_test([-7.0] * 5)
    assert stall_test([-100.0] * 5).stalled and stall_test([-100.0] * 5).p_value == 1.0
    # exact: 10 increasing returns have p = 1 / 10!
    assert stall_test(climb).p_value == pytest.approx(1.0 / 3628800.0)


@pytest.mark.parametrize(
    ("returns", "alpha", "param"),
    [
        ([1.0, 2.0], 0.05, "returns"),
        ([1.0, np.nan, 2.0], 0.05, "returns"),
        ([1, 2, 3], 1.0, "alpha"),
    ],
)
def test_the_stall_test_refuses_bad_input(returns: list[float], alpha: float, param: str) -> None:
    with pytest.raises(ValueError, match=f"'{param}' parameter of stall_test"):
        stall_test(returns, alpha)


# -- the relevance signal ---------------------------------------------------------------------


def test_td_relevance_finds_the_variable_behind_the_td_errors() -> None:
    rng = np.random.default_rng(0)
    n = 3000
    behind, unrelated = rng.normal(0, 1, n), rng.normal(0, 1, n)
    delta = 3.0 * np.abs(behind) * rng.choice([-1.0, 1.0], n) + rng.normal(0, 0.5, n)
    rel = td_relevance(delta, {"behind": behind, "unrelated": unrelated, "still": np.zeros(n)})
    # |rho| of |delta| with |behind|: about 0.8 here; an independent variable: about 0 +- 0.02
    assert rel["behind"] > 0.6
    assert rel["unrelated"] < 0.1
    assert rel["still"] == 0.0  # no variation, no evidence
    # steps where the critic did not learn (NaN) are left out
    held = delta.copy()
    held[:10] = np.nan
    assert td_relevance(held, {"behind": behind})["behind"] > 0.6


# -- the curriculum on a toy task -------------------------------------------------------------


def _toy(**auto: object) -> tuple[TaskSpec, AutoCurriculum, MLACAgent]:
    task = make_task()
    table = {"pool": ("w", "b"), "warmup": 3, "window": 3, "try_episodes": 2, "score_episodes": 1}
    table["hold_episodes"] = 0
    table.update(auto)
    cfg = CurriculumConfig(("p", "v"), ("u",), auto=AutoCurriculumConfig(**table))  # type: ignore[arg-type]
    agent = MLACAgent(task, make_config(), ["p", "v"], ["u"], rng=np.random.default_rng(1))
    _experience(agent, np.random.default_rng(2), 40)
    return task, AutoCurriculum(cfg, task), agent


def _experience(agent: MLACAgent, rng: np.random.Generator, steps: int) -> None:
    """Train ``agent`` on the double integrator from random states."""
    agent.begin_episode(EpisodeSettings.of(agent.config))
    s = rng.normal(0.0, 1.0, 3)
    for t in range(steps):
        ctx = agent.act(s)
        a = ctx.action
        a_exec = agent.explore(a, t)
        s_next = double_integrator(s, a_exec)
        agent.learn(ctx, a_exec, s_next)
        s = s_next


def _run(
    cur: AutoCurriculum,
    agent: MLACAgent,
    returns: list[float],
    rng: np.random.Generator,
    *,
    start: int = 1,
    total: int | None = None,
) -> list[MLACAgent]:
    """Drive the curriculum through episodes ``start``, ... of ``total`` with these returns; each
    agent it hands back gains experience. Returns the agents trained, one per episode."""
    total = start - 1 + len(returns) if total is None else total
    used = []
    for episode, ret in enumerate(returns, start=start):
        agent = cur.begin_episode(agent, episode, rng, total - episode + 1).agent
        used.append(agent)
        _experience(agent, rng, 5)
        n = 5
        cur.end_episode(episode, ret, np.zeros(n), np.zeros((n, 3)))
    return used


def _state(agent: MLACAgent) -> dict[str, object]:
    """Every attribute of ``agent`` as bytes; a bound method (the step's switches) as its name
    and, unless it is bound to ``agent`` itself (not to the agent it was copied from), its
    object's bytes."""
    out: dict[str, object] = {}
    for name, value in vars(agent).items():
        if isinstance(value, types.MethodType):
            owner = value.__self__
            out[name] = (value.__func__.__name__, b"" if owner is agent else pickle.dumps(owner))
            assert owner is agent or not isinstance(owner, MLACAgent), name
        else:
            out[name] = pickle.dumps(value)
    return out


def test_copies_for_a_try_are_the_agent_bit_for_bit() -> None:
    _, _, agent = _toy()
    twin = copy.deepcopy(agent, {id(agent.task): agent.task, id(agent.config): agent.config})
    assert _state(twin) == _state(agent)
    assert twin.actor is not agent.actor and twin.rng is not agent.rng
    # and they go on alike: the same experience gives the same agent
    _experience(twin, np.random.default_rng(3), 10)
    _experience(agent, np.random.default_rng(3), 10)
    assert _state(twin) == _state(agent)


def _flat_then(after: list[float]) -> list[float]:
    """Three flat returns (a stall at episode 4), then ``after``."""
    return [-100.0, -100.0, -100.0, *after]


def test_a_reverted_round_leaves_the_agent_before_untouched_and_goes_on_with_the_control() -> None:
    _, cur, agent = _toy(max_tries=3)
    rng = np.random.default_rng(5)
    returns = _flat_then([-100.0, -100.0, *[-1000.0] * 6, -100.0])
    agent = _run(cur, agent, returns[:3], rng, total=len(returns))[-1]
    before = _state(agent)  # the agent at the stall
    # control (episodes 4-5) scores -100; each candidate scores -1000: all rejected
    used = [agent, agent, agent, *_run(cur, agent, returns[3:], rng, start=4)]
    assert _state(agent) == before, "the agent at the stall was changed by the tries"
    events = [(d.episode, d.event, d.candidate) for d in cur.decisions]
    assert events[:3] == [(1, "start", ""), (4, "stall", ""), (4, "try", "control")]
    tried = [c for _, e, c in events if e == "try"]
    assert tried == ["control", "+b+w", "+w", "+b"]  # larger first, then pool order (no evidence)
    assert events[-1] == (12, "revert", "")
    # the control's agent goes on, with the start variables; no copy was the agent itself
    assert used[-1] is used[3] and used[-1].states == ("p", "v") and used[-1].actions == ("u",)
    assert all(a is not agent for a in used[3:])
    # the candidates of a reverted round are not tried again: the next stall has none
    assert set(tried[1:]) <= {c.label for c in cur._rejected}


def test_the_first_candidate_that_beats_the_control_goes_on() -> None:
    _, cur, agent = _toy(max_tries=3, margin=0.05)
    # control -100; "+b+w" -96 (within the 5 % margin), then "+w" -50 (beats it): kept
    used = _run(
        cur,
        agent,
        _flat_then([-100.0, -100.0, -96.0, -96.0, -50.0, -50.0, -50.0]),
        np.random.default_rng(5),
    )
    keep = [d for d in cur.decisions if d.event == "keep"]
    assert [(d.episode, d.candidate, d.score, d.baseline) for d in keep] == [
        (10, "+w", -50.0, -100.0)
    ]
    assert used[-1] is used[7]  # the copy that tried "+w" goes on
    assert used[-1].states == ("p", "v", "w") and keep[0].active == "p,v,w|u"
    assert "+b" not in {d.candidate for d in cur.decisions}  # forward selection stops


def test_forgetting_removes_what_costs_nothing() -> None:
    _, cur, agent = _toy(max_tries=1, forget=True, margin=0.05)
    # round 1 keeps "+b+w"; round 2 (stall after the warmup) tries the removal first
    returns = _flat_then([-100.0, -100.0, -50.0, -50.0])  # control, then "+b+w" kept at 8
    returns += [-50.0, -50.0, -50.0]  # warmup and window of the new set: a stall at 11
    returns += [-50.0, -50.0, -51.0, -51.0, -50.0]  # control -50, removal -51 (within 5 %)
    used = _run(cur, agent, returns, np.random.default_rng(6))
    kept = [d.candidate for d in cur.decisions if d.event == "keep"]
    assert kept == ["+b+w", "-b-w"]
    assert used[-1].states == ("p", "v") and used[-1].actions == ("u",)


def test_no_round_starts_without_the_episodes_to_finish_it() -> None:
    _, cur, agent = _toy()
    _run(cur, agent, _flat_then([-100.0]), np.random.default_rng(5))  # 1 episode left at the stall
    assert [d.event for d in cur.decisions] == ["start", "stall", "none"]


def test_td_correlation_adds_the_most_relevant_candidate_without_a_try() -> None:
    _, cur, agent = _toy(assessment="td_correlation", min_relevance=0.1)
    rng = np.random.default_rng(7)
    for episode in range(1, 4):
        agent = cur.begin_episode(agent, episode, rng, 10).agent
        w = rng.normal(0, 1, 200)
        delta = 2.0 * np.abs(w) + rng.normal(0, 0.1, 200)
        states = np.column_stack([np.zeros(200), np.zeros(200), w])
        cur.end_episode(episode, -100.0, delta, states)
    agent = cur.begin_episode(agent, 4, rng, 10).agent
    add = [d for d in cur.decisions if d.event == "add"]
    assert len(add) == 1 and add[0].candidate == "+b+w" and add[0].relevance > 0.9
    assert agent.states == ("p", "v", "w") and agent.actions == ("u", "b")


def test_the_decisions_file_round_trips_and_gives_the_active_set_of_every_episode(tmp_path) -> None:
    _, cur, agent = _toy(max_tries=3)
    _run(
        cur,
        agent,
        _flat_then([-100.0, -100.0, -96.0, -96.0, -50.0, -50.0, -50.0]),
        np.random.default_rng(5),
    )
    assert all(isinstance(d, Decision) for d in cur.decisions)
    record = TrialRecord(
        identity=TrialIdentity("auto", 3, 1, (3,), 10, None),
        result=TrialResult(
            returns=np.zeros(10), steps=np.zeros(10, dtype=np.int64),
            phase=np.ones(10, dtype=np.int64), wall_time=np.zeros(10), decisions=cur.decisions,
        ),
    )  # fmt: skip
    path = tmp_path / "decisions.csv"
    assert write_decisions(path, [record])
    rows = read_decisions(path)
    assert [(r["episode"], r["event"], r["candidate"]) for r in rows] == [
        (d.episode, d.event, d.candidate) for d in cur.decisions
    ]
    assert rows[0]["trial"] == 3 and np.isnan(rows[0]["score"])
    active = active_at(rows, 10)
    # the start set, "+b+w" tried in 6-7, "+w" tried from 8 and kept at 10
    assert active[:3] == ["p,v|u"] * 3
    assert active[5] == "p,v,w|u,b" and active[7:] == ["p,v,w|u"] * 3
    assert not write_decisions(tmp_path / "none.csv", [])


# -- through the configuration and a real trial -----------------------------------------------


def _auto_ffa(**auto: object):
    d = config_to_dict(load_config("ffa-auto"))
    d["curriculum"]["auto"].update(auto)
    return config_from_dict(d)


def test_an_automatic_trial_runs_and_its_log_follows_the_rules() -> None:
    cfg = apply_overrides(_auto_ffa(warmup=10, try_episodes=6, score_episodes=3), ["episodes=60"])
    result = run_trial(cfg, np.random.SeedSequence(11), record_episodes=())
    log = result.decisions
    assert log[0].event == "start" and log[0].active == "z,zdot|a1"
    for i, d in enumerate(log):
        if d.event == "try":  # every try ends try_episodes later with its score
            end = next(e for e in log[i + 1 :] if e.event == "tried")
            assert end.candidate == d.candidate and end.episode == d.episode + 6
        if d.event == "stall":
            assert d.p_value >= 0.05 and d.episode > 10
    # the same seed gives the same trial, decisions included
    again = run_trial(cfg, np.random.SeedSequence(11), record_episodes=())
    assert [repr(d) for d in again.decisions] == [repr(d) for d in log]  # NaN where no number
    np.testing.assert_array_equal(again.returns, result.returns)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"pool": ["theta", "nope"]}, r"pool.*'nope' does not exist"),
        ({"pool": ["z", "theta"]}, r"holds 'z', which is active from the start"),
    ],
)
def test_a_bad_pool_is_refused_before_training(change: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_config(_auto_ffa(**change))


@pytest.mark.parametrize(
    ("table", "param"),
    [
        ({"pool": ("a",), "score_episodes": 30}, "score_episodes"),
        ({"pool": ("a",), "hold_episodes": 20}, "hold_episodes"),
        ({"pool": ("a",), "assessment": "guess"}, "assessment"),
        ({"pool": ("a",), "k": {"actor": 50}, "capacity": {"actor": 10}}, "k.actor"),
        ({"pool": ()}, "pool"),
    ],
)
def test_bad_auto_tables_name_the_parameter(table: dict, param: str) -> None:
    with pytest.raises(ValueError, match=f"'{param}' parameter of AutoCurriculumConfig"):
        AutoCurriculumConfig(**table)


def test_phases_and_an_automatic_curriculum_exclude_each_other() -> None:
    d = config_to_dict(load_config("paper-ffa"))
    d["curriculum"]["auto"] = {"pool": ["x", "xdot"]}
    with pytest.raises(ValueError, match=r"'phases' parameter of \[curriculum\].*no phases"):
        config_from_dict(d)


def test_the_pool_units_follow_the_model_inputs() -> None:
    env_task = TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))
    cfg = load_config("ffa-auto").curriculum
    assert cfg is not None
    paired = AutoCurriculum(cfg, env_task, model_inputs="rates")._additions(["z", "zdot"], ["a1"])
    single = AutoCurriculum(cfg, env_task, model_inputs="rates_and_unpaired")._additions(
        ["z", "zdot"], ["a1"]
    )
    assert ("theta",) not in paired and ("theta", "thetadot") in paired
    assert ("theta",) in single and ("a2", "theta") in single
    assert ("thetadot",) in paired and ("a2",) in paired and ("a2", "x", "xdot") in paired


def test_the_pendulum_can_grow_its_angle_automatically() -> None:
    """The second environment: the motor pendulum from its rate alone, the angle in the pool."""
    d = config_to_dict(load_config("pendulum"))
    d["episodes"] = 30
    d["curriculum"]["states"] = ["thetadot"]
    d["curriculum"]["auto"] = {
        "pool": ["theta"], "warmup": 5, "window": 5, "try_episodes": 5, "score_episodes": 2,
        "hold_episodes": 1, "alpha": 0.5,
    }  # fmt: skip
    result = run_trial(config_from_dict(d), np.random.SeedSequence(2), record_episodes=())
    assert result.decisions[0].active == "thetadot|u"
    tried = [x.candidate for x in result.decisions if x.event == "try"]
    assert tried[:2] == ["control", "+theta"]
    kept = [x for x in result.decisions if x.event in ("keep", "revert")]
    assert kept and kept[0].active in ("thetadot,theta|u", "thetadot|u")
