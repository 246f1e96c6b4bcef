"""A toy task with exactly linear dynamics, so that every number of an MLAC step can be worked
out by hand: a double integrator p' = p + dt v, v' = v + dt u with a quadratic reward."""

from __future__ import annotations

import numpy as np

from flexhdp.config import AgentConfig, MemoryConfig
from flexhdp.envs.reward import QuadraticReward
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.task import TaskSpec

DT = 0.1


def double_integrator(s: np.ndarray, a: np.ndarray) -> np.ndarray:
    a = np.clip(a, -1.0, 1.0)
    return np.array([s[0] + DT * s[1], s[1] + DT * a[0], s[2]])


def make_task(transition: bool = True) -> TaskSpec:
    """States p, v and an unused w; actions u and an unused b (to check inactive variables)."""
    return TaskSpec(
        state_names=("p", "v", "w"),
        action_names=("u", "b"),
        rate_of={"p": "v"},
        dt=DT,
        action_low=np.array([-1.0, -0.5]),
        action_high=np.array([1.0, 0.5]),
        reward_function=QuadraticReward([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.2]),
        transition=double_integrator if transition else None,
    )


def make_config(**kw: object) -> AgentConfig:
    base: dict[str, object] = dict(
        gamma=0.9,
        lambda_=0.5,
        alpha_actor=0.1,
        alpha_critic=0.2,
        scales={"p": 1.0, "v": 1.0, "w": 1.0, "u": 1.0, "b": 1.0},
        actor=MemoryConfig(k=3, capacity=100, tolerance=0.0),
        critic=MemoryConfig(k=3, capacity=100, tolerance=0.0),
        model=MemoryConfig(k=3, capacity=100, tolerance=1e-12),
        max_age=45.0,
    )
    base.update(kw)
    return AgentConfig(**base)  # type: ignore[arg-type]


def memory_arrays(agent: MLACAgent) -> dict[str, np.ndarray]:
    """Copies of every memory's inputs, outputs and ages and of the critic's traces: what a test
    compares sample by sample between two agents."""
    out = {}
    for name, mem in agent.memories().items():
        for field in ("inputs", "outputs", "ages"):
            out[f"{name}.{field}"] = np.array(getattr(mem, field))
    out["critic.traces"] = np.array(agent.critic.traces)
    return out
