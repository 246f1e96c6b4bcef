"""train() and run_trial(): the result record, determinism, and learning on the hover task."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from flexhdp.config import ExperimentConfig, apply_overrides, load_config
from flexhdp.training import TrialResult, run_trial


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
    assert np.all((res.steps >= 1) & (res.steps <= 150))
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
    # exploration: every 2nd step from t = 2 differs from the policy action (a.s.)
    differs = np.any(tr["actions"] != tr["policy_actions"], axis=1)
    assert not differs[0] and not differs[1::2].any()
    assert differs[2::2].mean() > 0.8  # the rest were clipped at a limit
    # the return is the sum of rho(s_t, a_t) on the unperturbed action
    import gymnasium as gym

    import flexhdp.envs  # noqa: F401

    rho = gym.make("flexhdp/Quadrotor2D-v0").unwrapped.reward_function  # type: ignore[attr-defined]
    ret = sum(rho(s, a) for s, a in zip(tr["states"][:-1], tr["policy_actions"], strict=True))
    assert ret == pytest.approx(res.returns[0], rel=1e-12)
    # the memories stay within their capacities after the purge
    assert np.all(res.memory_sizes["actor"] <= 9500)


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


def test_hover_learning() -> None:
    """Phase 1 of the FFA (s = [z, zdot], a = [a1]) learns to climb to the goal.

    Margin and why it cannot pass by chance: the first episodes fly an actor that is random
    at first (medians of episodes 1-3 are -3.6e3 to -1.5e4 for these seeds), and hovering in
    place with a = 0 earns about -750 (spec 9.1). We require, for each of 3 fixed seeds, the
    median return of episodes 16-20 to beat -400 (measured: -135 to -161), i.e. about twice
    better than doing nothing, which needs climbing most of the 1 m within the first second
    and braking at the goal; and to be at least 4x better than the median of episodes 1-3.
    Neither a random nor a constant thrust achieves -400.
    """
    cfg = apply_overrides(load_config("paper-ffa"), ["episodes=20", "curriculum.phases=[]"])
    for seed in (1, 2, 3):
        res = run_trial(cfg, np.random.SeedSequence(seed))
        first, last = np.median(res.returns[:3]), np.median(res.returns[-5:])
        assert last > -400.0, (seed, res.returns.round(1))
        assert last > first / 4.0, (seed, first, last)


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
    import gymnasium as gym

    from flexhdp.config import AgentConfig, CurriculumConfig, MemoryConfig
    from flexhdp.mlac import Curriculum, MLACAgent, TaskSpec
    from flexhdp.training import train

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
    cur = Curriculum(CurriculumConfig(states=("c", "s", "w"), actions=("u",)))
    agent = MLACAgent(task, cfg, cur.states, cur.actions, np.random.default_rng(0))
    assert not agent.counterfactual
    res = train(agent, env, cur, 3, np.random.default_rng(1), record_episodes=[3], env_seed=0)
    assert res.steps.tolist() == [200, 200, 200]
    assert np.all(np.isfinite(res.returns))
    assert res.trajectories[3]["states"].shape == (201, 3)
    assert res.memory_sizes["actor"][-1] == 500
