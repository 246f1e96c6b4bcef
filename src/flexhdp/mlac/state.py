"""An MLAC agent as plain data, and back: what a saved agent file holds of one agent.

:func:`agent_state` takes an :class:`~flexhdp.mlac.agent.MLACAgent` between two episodes apart
into JSON values (its active variables in the memories' order, the step's parameters a
curriculum may change, whether its policy is held, its generator's state) and float64 arrays
(the three memories, :mod:`flexhdp.llr.state`, or the global plant model's weights and
covariances), and with ``[agent.imagination]`` its imagined states' generator.
:func:`restore_agent` builds the agent back over the same task and configuration,
so that it acts, learns and draws exactly as the saved one would have. Arrays are keyed
``"<memory>/<array>"``; a caller that keeps several agents in one file prefixes the keys.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexhdp.config import AgentConfig
from flexhdp.llr.approximator import LLR
from flexhdp.llr.state import llr_state, restore_llr
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.global_model import GlobalPlantModel
from flexhdp.mlac.settings import EpisodeSettings, MemorySettings
from flexhdp.mlac.task import TaskSpec

__all__ = [
    "agent_state",
    "generator_from_state",
    "generator_state",
    "restore_agent",
    "split_arrays",
]

Arrays = dict[str, np.ndarray]

#: The step's parameters, restored as they were (a curriculum's eps_pm and the episode's
#: settings are restored through the agent's own calls, below).
_SCALARS = ("gamma", "lambda_", "alpha_actor", "alpha_critic", "td_error")


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    """A Generator's bit-generator state (JSON: its integers are Python ints)."""
    return dict(rng.bit_generator.state)


def generator_from_state(state: dict[str, Any]) -> np.random.Generator:
    """The Generator whose bit-generator has ``state`` (PCG64 and numpy's other kinds)."""
    kind = getattr(np.random, str(state["bit_generator"]), None)
    if not (isinstance(kind, type) and issubclass(kind, np.random.BitGenerator)):
        raise ValueError(f"an unknown bit generator {state['bit_generator']!r}")
    bit_generator = kind()
    bit_generator.state = state
    return np.random.Generator(bit_generator)


def split_arrays(arrays: Arrays, prefix: str) -> Arrays:
    """The arrays under ``prefix/``, with the prefix taken off their keys."""
    start = prefix + "/"
    return {k[len(start) :]: v for k, v in arrays.items() if k.startswith(start)}


def _model_state(model: LLR | GlobalPlantModel) -> tuple[dict[str, Any], Arrays]:
    if isinstance(model, LLR):
        meta, arrays = llr_state(model)
        return {"kind": "llr", **meta}, arrays
    meta = {
        "kind": "global",
        "input_names": list(model.input_names),
        "output_names": list(model.output_names),
        "k": model.k,
        "samples": len(model),
    }
    arrays = {
        "scales": model._scales.copy(),
        "theta": model.theta.copy(),
        "covariance": model.covariance.copy(),
    }
    return meta, arrays


def _restore_model(
    meta: dict[str, Any], arrays: Arrays, config: AgentConfig
) -> LLR | GlobalPlantModel:
    if meta["kind"] == "llr":
        return restore_llr(meta, arrays)
    if config.global_model is None:
        raise ValueError("a global plant model in a file whose [agent] has no [agent.global_model]")
    model = GlobalPlantModel(
        meta["input_names"],
        meta["output_names"],
        arrays["scales"],
        config.global_model,
        k=int(meta["k"]),
    )
    theta, covariance = arrays["theta"], arrays["covariance"]
    if theta.shape != model.theta.shape or covariance.shape != model.covariance.shape:
        raise ValueError(f"global model weights of shape {theta.shape}, {covariance.shape}")
    model.theta, model.covariance = theta.copy(), covariance.copy()
    model._n = int(meta["samples"])
    return model


def agent_state(agent: MLACAgent) -> tuple[dict[str, Any], Arrays]:
    """``(meta, arrays)`` of ``agent`` between two episodes (the module docstring)."""
    meta: dict[str, Any] = {
        "states": list(agent.states),
        "actions": list(agent.actions),
        **{name: float(getattr(agent, name)) for name in _SCALARS},
        "eps_pm": float(agent.eps_pm),
        "exploration_interval": int(agent.exploration_interval),
        "exploration_fraction": float(agent.exploration_fraction),
        "learn_actor": agent._learn_actor,
        "learn_critic": agent._learn_critic,
        "rng": generator_state(agent.rng),
        "memories": {},
    }
    # [agent.imagination] only (a file of an agent without it is what it was before them)
    imagination = agent._imagination
    if imagination is not None:
        meta["imagination_rng"] = generator_state(imagination.rng)
        meta["imagine"] = agent._settings.imagine
    # agent.learning_final_scale only, likewise
    if agent._settings.learning_scale != 1.0:
        meta["learning_scale"] = agent._settings.learning_scale
    arrays: Arrays = {}
    for name, memory in agent.memories().items():
        if name == "model":
            m_meta, m_arrays = _model_state(memory)
        else:
            assert isinstance(memory, LLR)
            m_meta, m_arrays = llr_state(memory)
        meta["memories"][name] = m_meta
        arrays.update({f"{name}/{k}": v for k, v in m_arrays.items()})
    return meta, arrays


def restore_agent(
    meta: dict[str, Any], arrays: Arrays, task: TaskSpec, config: AgentConfig
) -> MLACAgent:
    """The agent :func:`agent_state` took apart, over ``task`` and ``config``.

    Raises
    ------
    KeyError, ValueError, TypeError
        If an entry is missing or does not fit the task (a variable it lacks, a wrong shape).
    """
    rng = generator_from_state(meta["rng"])
    agent = MLACAgent(task, config, meta["states"], meta["actions"], rng=rng)
    # before the memories are restored: begin_episode clears the fresh critic's traces
    hold = not bool(meta["learn_actor"])
    imagine = bool(meta.get("imagine", True))
    settings = EpisodeSettings(
        int(meta["exploration_interval"]),
        float(meta["exploration_fraction"]),
        hold,
        imagine,
        float(meta.get("learning_scale", 1.0)),
    )
    agent.begin_episode(settings)
    _restore_imagination(agent, meta)
    memories = meta["memories"]
    agent.actor = restore_llr(memories["actor"], split_arrays(arrays, "actor"))
    agent.critic = restore_llr(memories["critic"], split_arrays(arrays, "critic"))
    agent.model = _restore_model(memories["model"], split_arrays(arrays, "model"), config)
    for name in _SCALARS:
        setattr(agent, name, float(meta[name]))
    agent.set_memories(MemorySettings(tolerance={"model": float(meta["eps_pm"])}))
    if agent._learn_critic != bool(meta["learn_critic"]):
        saved = (meta["learn_actor"], meta["learn_critic"])
        raise ValueError(f"a hold {saved} that hold_freezes = {config.hold_freezes!r} cannot give")
    expected = (tuple(agent.states), tuple(agent.actions))
    for name, memory in (("actor", agent.actor), ("critic", agent.critic)):
        if memory.input_names != expected[0]:
            raise ValueError(f"the {name}'s inputs {memory.input_names}, not {expected[0]}")
    if agent.actor.output_names != expected[1]:
        raise ValueError(f"the actor's outputs {agent.actor.output_names}, not {expected[1]}")
    agent._reindex()
    return agent


def _restore_imagination(agent: MLACAgent, meta: dict[str, Any]) -> None:
    """The imagined states' generator as saved (a file without one: the agent has none)."""
    imagination = agent._imagination
    saved = meta.get("imagination_rng")
    if (imagination is None) != (saved is None):
        has = "a" if saved is not None else "no"
        raise ValueError(f"{has} saved imagination generator for an [agent] that does not match")
    if imagination is not None and saved is not None:
        imagination.rng = generator_from_state(saved)
