"""train() and run_trial(): the result record, determinism, and learning on the hover task."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from numpy.typing import NDArray

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import (
    AgentConfig,
    CurriculumConfig,
    ExperimentConfig,
    MemoryConfig,
    apply_overrides,
    load_config,
)
from flexhdp.mlac import Curriculum, MLACAgent, TaskSpec
from flexhdp.results import TrialResult
from flexhdp.training import run_trial, train


def _short_ffa(episodes: int = 6, start: int = 4) -> ExperimentConfig:
    return apply_overrides(
        load_config("paper-ffa"),
        [f"episodes={episodes}", f"curriculum.phases.0.start_episode={start}"],
    )


def test_trial_result_record() -> None:
    cfg = _short_ffa()
    res = run_trial(cfg, np.random.SeedSequence(5), record_episodes=[1, 5])
    assert isinstance(res, TrialResult)
    assert res.returns.shape == res.steps.shape == res.wall_time.shape == res.phase.shape == (6,)
    assert res.returns.dtype == np.float64 and np.all(res.returns < 0)
    # at most 150 steps, plus one when the last step leaves the bounds: the out-of-bounds state
    # is learned from too, on the pure dynamics
    assert np.all((res.steps >= 1) & (res.steps <= 151))
    assert set(res.memory_sizes) == {"actor", "critic", "model"}
    assert res.phase.tolist() == [1, 1, 1, 2, 2, 2]
    assert np.all(res.wall_time > 0)
    assert res.state_names == ("x", "z", "xdot", "zdot", "theta", "thetadot")
    assert res.action_names == ("a1", "a2")
    assert set(res.trajectories) == {1, 5}
    for ep, tr in res.trajectories.items():
        t = res.steps[ep - 1]
        assert tr["states"].shape == (t + 1, 6)
        assert tr["actions"].shape == tr["policy_actions"].shape == (t, 2)
        np.testing.assert_array_equal(tr["states"][0], [0.0, -9.0, 0.0, 0.0, 0.0, 0.0])
    # phase 1: a2 inactive, sent as 0, and theta never moves
    tr = res.trajectories[1]
    assert not tr["actions"][:, 1].any() and not tr["states"][:, 4].any()
    # exploration: only every 2nd step from t = 2 is perturbed, and a perturbed step differs
    # from the policy action unless that action sits at a limit and the perturbation points
    # outwards (clipped back onto it). The last step is left out: an episode that leaves the
    # bounds ends with an unperturbed step. (How many steps sit at a limit depends on how the
    # seed's first episode goes: up to 35 % of the perturbed steps over 300 seeds.)
    differs = np.any(tr["actions"] != tr["policy_actions"], axis=1)
    assert not differs[0] and not differs[1::2].any()
    same = ~differs[2:-1:2]
    assert np.all(np.abs(tr["policy_actions"][2:-1:2][same, 0]) == 1.0)
    # the return is the sum of rho(s_t, a_t) on the unperturbed action
    rho = gym.make("flexhdp/Quadrotor2D-v0").unwrapped.reward_function  # type: ignore[attr-defined]
    ret = sum(rho(s, a) for s, a in zip(tr["states"][:-1], tr["policy_actions"], strict=True))
    assert ret == pytest.approx(res.returns[0], rel=1e-12)
    # the memories stay within their capacities after the purge
    assert np.all(res.memory_sizes["actor"] <= 9500)


def test_a_phase_exploration_fraction_sets_the_perturbation_from_its_start() -> None:
    # phase 2 (episodes 4-6) explores with sigma = 0.05 x the half range, phase 1 with 1/3
    cfg = apply_overrides(_short_ffa(), ["curriculum.phases.0.exploration_fraction=0.05"])
    res = run_trial(cfg, np.random.SeedSequence(5), record_episodes=[1, 5])
    half = np.array([1.0, 0.3])  # a1 in [-1, 1], a2 in [-0.3, 0.3]

    def spread(episode: int) -> float:
        tr = res.trajectories[episode]
        z = (tr["actions"] - tr["policy_actions"])[2:-1:2] / half
        inside = np.abs(tr["actions"][2:-1:2]) < half  # steps the clip left alone
        return float(np.std(z[inside]))

    # about 150 perturbations: the sample spread lies within 15 % of sigma with probability
    # 1 - 1e-4 (chi-square); the range is 60 % wide, and the paper's 1/3 lies far outside it
    assert 0.03 < spread(5) < 0.08
    # phase 1 keeps the agent's own fraction: the same flight as without the key
    plain = run_trial(_short_ffa(), np.random.SeedSequence(5), record_episodes=[1])
    for key in ("actions", "policy_actions", "states"):
        np.testing.assert_array_equal(res.trajectories[1][key], plain.trajectories[1][key])
    # a fraction of 0 sends the policy's action itself
    off = run_trial(
        apply_overrides(_short_ffa(), ["curriculum.phases.0.exploration_fraction=0.0"]),
        np.random.SeedSequence(5),
        record_episodes=[5],
    ).trajectories[5]
    np.testing.assert_array_equal(off["actions"], off["policy_actions"])


def test_same_seed_same_result_different_seed_differs() -> None:
    cfg = _short_ffa()
    seed = np.random.SeedSequence(11)
    a = run_trial(cfg, seed)
    b = run_trial(cfg, seed)  # the same object: not consumed
    c = run_trial(cfg, np.random.SeedSequence(11))
    d = run_trial(cfg, np.random.SeedSequence(12))
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.returns, c.returns)
    for k in a.memory_sizes:
        np.testing.assert_array_equal(a.memory_sizes[k], c.memory_sizes[k])
    assert not np.array_equal(a.returns, d.returns)


def test_seed_type_checked() -> None:
    with pytest.raises(TypeError, match="'seed' parameter of run_trial"):
        run_trial(load_config("paper-sfa"), 3)  # type: ignore[arg-type]


def test_executed_transition_runs_and_differs() -> None:
    cfg = apply_overrides(load_config("paper-ffa"), ["episodes=4", "curriculum.phases=[]"])
    cf = run_trial(cfg, np.random.SeedSequence(2))
    ex = run_trial(apply_overrides(cfg, ['agent.transition="executed"']), np.random.SeedSequence(2))
    assert np.all(np.isfinite(ex.returns))
    assert not np.array_equal(cf.returns, ex.returns)


#: Seeds of the hover-learning test: disjoint from the 400 seeds (1000-1399) its margins come from.
HOVER_SEEDS = range(20)
#: Bar of a learned hover (median return of episodes 16-20) and how many seeds must clear it.
HOVER_BAR, HOVER_MIN_LEARNED = -400.0, 5


def test_hover_learning() -> None:
    """Phase 1 of the FFA (s = [z, zdot], a = [a1]) learns to climb to the goal, over 20 seeds.

    One trial is chaotic: a run that has learned can crash at any later episode (one measured
    run flies -231 at episode 18 and -43,746 at episode 19), and results differ in the last bits
    across CPUs, so which seeds learn differs between machines. The test therefore asserts
    statistics over ``n = 20`` seeds (0-19) of 20-episode trials, 12-14 s in all.

    Measured distribution (seeds 1000-1399, 400 trials): the median return of episodes 16-20, L,
    has quantiles 1 %: -21,167, 10 %: -11,329, 25 %: -1,505, 50 %: -249, 75 %: -163, 90 %: -134,
    99 %: -111. It is bimodal: 256 of 400 (p = 0.64; one-sided 99 % Clopper-Pearson lower bound
    0.58) have L > -400 (those: -398 to -106, median -176); the others have not learned yet or
    have just crashed (median -6,016). The median of episodes 1-3, F, has quantiles 1 %: -44,059,
    50 %: -16,113, 90 %: -3,347, 99 %: -353; F > -1,600 for 21 of 400 (5 %) seeds, whose first
    episodes are already good because the agent learns within episode 1.

    Assertions and false-failure estimates (seeds treated as independent draws from that
    distribution):

    1. at least 5 of the 20 seeds have L > -400. The count is Binomial(20, p): P(count < 5) is
       7e-5 at p = 0.64, 6e-4 at the lower bound 0.58 and 1e-4 under the beta-binomial
       posterior predictive (uniform prior on p); a bootstrap of 4,000,000 sets of 20 seeds
       drawn from the 400 gives 7e-5 as well.
    2. the median of F over the 20 seeds is below 4 x -400 = -1,600: the first episodes are
       at least 4 times worse than the bar, so the seeds that clear it improved on their start
       (the per-seed ratio L > F / 4 adds nothing: it is implied by L > -400 whenever F < -1,600,
       and it is meaningless for the seeds whose first episodes are already good). It fails
       only if at least 10 of 20 seeds have F > -1,600: 2e-6 at the 99 % upper bound 0.084 of
       that fraction (the largest median in the 4,000,000 bootstrap sets is -2,614).

    Why it cannot pass without learning: hovering in place with a = 0 earns -750 per episode
    (spec 9.1), a random actor -3.6e3 to -1.5e4; neither a constant nor a random thrust reaches
    -400, which needs climbing most of the 1 m within the first second and braking at the goal.
    A non-learning agent clears the bar on 0 of 20 seeds; one that learns on 10 % of seeds
    passes with probability 0.04, on 20 % with 0.37.
    """
    cfg = apply_overrides(load_config("paper-ffa"), ["episodes=20", "curriculum.phases=[]"])
    first, last = [], []
    for seed in HOVER_SEEDS:
        returns = run_trial(cfg, np.random.SeedSequence(seed)).returns
        first.append(np.median(returns[:3]))
        last.append(np.median(returns[-5:]))
    summary = {"first": np.round(first), "last": np.round(last)}
    assert np.sum(np.array(last) > HOVER_BAR) >= HOVER_MIN_LEARNED, summary
    assert np.median(first) < 4.0 * HOVER_BAR, summary


class _PendulumCost:
    """rho = -(theta^2 + 0.1 thetadot^2 + 0.001 u^2) for gymnasium's Pendulum-v1 observation
    (cos theta, sin theta, thetadot)."""

    def __call__(self, s: Any, a: Any) -> float:
        theta = np.arctan2(s[1], s[0])
        return -float(theta**2 + 0.1 * s[2] ** 2 + 0.001 * a[0] ** 2)

    def action_gradient(self, s: Any, a: Any) -> NDArray[np.float64]:
        return np.array([-0.002 * a[0]])


def test_train_on_a_plain_gymnasium_env() -> None:
    """Any Box-space env works given the variable roles; without a pure transition the agent
    learns from the executed transition."""
    env = gym.make("Pendulum-v1")
    task = TaskSpec.from_env(
        env, state_names=("c", "s", "w"), action_names=("u",), reward_function=_PendulumCost()
    )
    assert task.transition is None and task.dt == pytest.approx(0.05)
    cfg = AgentConfig(
        gamma=0.97,
        lambda_=0.65,
        alpha_actor=0.05,
        alpha_critic=0.3,
        scales={"c": 1.0, "s": 1.0, "w": 8.0, "u": 2.0},
        actor=MemoryConfig(10, 500, 0.0),
        critic=MemoryConfig(10, 500, 0.0),
        model=MemoryConfig(10, 300, 0.0),
    )
    cur = Curriculum(CurriculumConfig(states=("c", "s", "w"), actions=("u",)), task)
    agent = MLACAgent(task, cfg, cur.states, cur.actions, np.random.default_rng(0))
    assert not agent.counterfactual
    res = train(agent, env, cur, 3, np.random.default_rng(1), record_episodes=[3], env_seed=0)
    assert res.steps.tolist() == [200, 200, 200]
    assert np.all(np.isfinite(res.returns))
    assert res.trajectories[3]["states"].shape == (201, 3)
    assert res.memory_sizes["actor"][-1] == 500
