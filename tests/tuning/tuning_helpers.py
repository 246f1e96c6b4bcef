"""Helpers of the tuning tests: a cheap synthetic objective and tiny training configs (a module
of its own: conftest names are not unique across test folders)."""

from __future__ import annotations

import math

#: Branin's global minimum value (continuous x2).
BRANIN_MIN = 0.397887


def branin(x1: float, x2: float) -> float:
    """The Branin-Hoo function on [-5, 10] x [0, 15]."""
    b, c, t = 5.1 / (4 * math.pi**2), 5 / math.pi, 1 / (8 * math.pi)
    return (x2 - b * x1**2 + c * x1 - 6) ** 2 + 10 * (1 - t) * math.cos(x1) + 10


def synthetic(params: dict) -> float:
    """Maximised: minus Branin with an integer x2, plus a log-scale bowl at x3 = 3e-3."""
    return -(
        branin(params["x1"], params["x2"]) + 10.0 * (math.log10(params["x3"]) + 2.5228787) ** 2
    )


def synthetic_optimum() -> float:
    """Best value of :func:`synthetic` with x2 restricted to integers (x1 on a fine grid)."""
    best = -math.inf
    for x2 in range(16):
        for i in range(30001):
            x1 = -5.0 + 15.0 * i / 30000
            best = max(best, -branin(x1, x2))
    return best


#: Overrides for a training trial that takes a fraction of a second: 4 episodes, the FFA's
#: phase 2 (expansion + one hold episode) from episode 3, small memories.
TINY_FFA = [
    "episodes=4",
    "curriculum.phases.0.start_episode=3",
    "curriculum.phases.0.hold_episodes=1",
    "record_episodes=[]",
]
TINY_SFA = ["episodes=4", "record_episodes=[]"]

#: A two-parameter space of the SFA (the actor's rate and the critic's k).
SMALL_SFA_SPACE = """
[[parameter]]
name = "alpha_actor"
key = "agent.alpha_actor"
low = 0.01
high = 1.0
log = true

[[parameter]]
name = "k_critic"
key = "agent.critic.k"
type = "int"
low = 10
high = 35
"""
