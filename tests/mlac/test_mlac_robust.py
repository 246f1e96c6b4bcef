"""The agent's robustness switches: the fit options reach every memory, the actor step bound."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import apply_overrides, load_config
from flexhdp.mlac import MLACAgent, TaskSpec


def _agent(*overrides: str) -> tuple[MLACAgent, gym.Env]:
    cfg = apply_overrides(load_config("paper-sfa"), list(overrides))
    env = gym.make(cfg.env.id, disable_env_checker=True, **cfg.env.kwargs)
    task = TaskSpec.from_env(env)
    rng = np.random.default_rng(5)
    agent = MLACAgent(task, cfg.agent, cfg.curriculum.states, cfg.curriculum.actions, rng)
    return agent, env


def test_the_fit_options_reach_every_memory() -> None:
    agent, _ = _agent(
        "agent.weighting='tricube'",
        "agent.extrapolation='nearest'",
        "agent.max_condition=1e6",
        "agent.ridge=0.01",
    )
    for mem in agent.memories().values():
        assert (mem.weighting, mem.extrapolation, mem.max_condition, mem.ridge) == (
            "tricube",
            "nearest",
            1e6,
            0.01,
        )


def test_the_actor_step_is_bounded_relative_to_the_action_range() -> None:
    limit = 1e-3
    agent, env = _agent(f"agent.actor_step_limit={limit}")
    half = 0.5 * (agent.task.action_high - agent.task.action_low)[agent.action_indices]
    s = env.reset(seed=0)[0]
    largest = np.zeros(2)
    for t in range(300):
        ctx = agent.act(s)
        a = ctx.action
        idx = ctx.actor_query.indices.copy()
        before = agent.actor.outputs[idx].copy()
        a_exec = agent.explore(a, t)
        s_next, _, terminated, truncated, _ = env.step(a_exec)
        agent.learn(ctx, a_exec, s_next)
        if len(idx):
            # a_p += step on the neighbours (then saturated to the limits, which only shrinks it)
            change = np.abs(agent.actor.outputs[idx] - before).max(axis=0)
            assert np.all(change <= limit * half * (1 + 1e-12))
            largest = np.maximum(largest, change)
        s = env.reset()[0] if terminated or truncated else s_next
    # the bound was reached: the test would fail if the step were not clipped
    np.testing.assert_allclose(largest, limit * half, rtol=1e-9)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("agent.actor_step_limit=0", r"'actor_step_limit' parameter of \[agent\].*> 0.*0"),
        ("agent.weighting='gauss'", r"'weighting' parameter of \[agent\].*'tricube'.*'gauss'"),
        ("agent.extrapolation='robust'", r"'extrapolation' parameter of \[agent\].*'robust'"),
        ("agent.max_condition=0.5", r"'max_condition' parameter of \[agent\].*> 1.*0.5"),
    ],
)
def test_bad_switch_values_name_the_key(override: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        apply_overrides(load_config("paper-sfa"), [override])
