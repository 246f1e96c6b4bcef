"""The agent's actor and critic memories, built from its configuration over active variables.

The actor maps the active states to the active actions, its outputs saturated to the action
limits; the critic maps them to V, with replacing eligibility traces, its output saturated to
``config.critic_bounds``. Both share the key scales and local-fit settings of the configuration
(:mod:`flexhdp.mlac.variables`). The plant model is :func:`flexhdp.mlac.global_model.plant_model`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flexhdp.config import AgentConfig
from flexhdp.llr import LLR
from flexhdp.mlac.task import TaskSpec
from flexhdp.mlac.variables import action_bounds, fit_options, scales

__all__ = ["actor_memory", "critic_memory"]


def actor_memory(
    task: TaskSpec, config: AgentConfig, states: Sequence[str], actions: Sequence[str]
) -> LLR:
    """Active states -> active actions, outputs saturated to the action limits."""
    return LLR(
        len(states),
        len(actions),
        k=config.actor.k,
        capacity=config.actor.capacity,
        scales=scales(config, states),
        tolerance=config.actor.tolerance,
        output_bounds=action_bounds(task, actions),
        **fit_options(config),
        input_names=tuple(states),
        output_names=tuple(actions),
    )


def critic_memory(config: AgentConfig, states: Sequence[str]) -> LLR:
    """Active states -> V, with replacing eligibility traces over the samples."""
    return LLR(
        len(states),
        1,
        k=config.critic.k,
        capacity=config.critic.capacity,
        scales=scales(config, states),
        tolerance=config.critic.tolerance,
        output_bounds=np.array([config.critic_bounds], dtype=np.float64),
        **fit_options(config),
        input_names=tuple(states),
        output_names=("V",),
        traces=True,
    )
