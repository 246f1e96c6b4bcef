"""Save and load a trained MLAC agent: a trial's state between two episodes, in one file.

:func:`save_trial` writes a :class:`~flexhdp.trial_state.TrialState` to a saved-agent file
(:mod:`flexhdp.agents.file`); :func:`load_trial` reads it back onto an env, checked against it
first. The header holds the configuration, the env (id, keyword arguments, step limit), the
task (variable names, rates, dt, the spaces' bounds among the arrays), the trial's seed and
seeds, the episodes run and the budget, the states of the trial's and the env's generators,
and the curriculum: the scripted one's position is the episode count; the automatic one's is
its whole state (:mod:`flexhdp.mlac.auto_state`). The agent (or, with the automatic
curriculum, every agent it holds) is :mod:`flexhdp.mlac.state`.

The reward and the transition are code, not data: the file names the env, and ``load_trial``
refuses an env whose id, keyword arguments, step limit, spaces, variable names, rates or dt
differ from the saved ones, before any step. A continued trial gives the same numbers, bit for
bit, as the trial that was never interrupted.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from flexhdp._validation import fail
from flexhdp.agents.file import AgentFileError, read_agent_file, write_agent_file
from flexhdp.config import config_from_dict, config_to_dict
from flexhdp.mlac.auto_curriculum import AutoCurriculum
from flexhdp.mlac.auto_state import auto_state, restore_auto_state
from flexhdp.mlac.state import (
    agent_state,
    generator_from_state,
    generator_state,
    restore_agent,
    split_arrays,
)
from flexhdp.mlac.task import TaskSpec
from flexhdp.trial_state import TrialState, start_trial

__all__ = ["env_description", "load_trial", "save_trial", "trial_seed"]

_OWNER = "load_trial"


def _jsonable(value: Any) -> Any:
    """``value`` as JSON, a value JSON cannot hold as its repr (compared as text on load)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    return repr(value)


def env_description(
    env: gym.Env[Any, Any], task: TaskSpec
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """What a saved agent records of its env and task, as JSON values and arrays."""
    spec = env.spec
    meta = {
        "id": None if spec is None else spec.id,
        "kwargs": None if spec is None else _jsonable(dict(spec.kwargs)),
        "max_episode_steps": None if spec is None else spec.max_episode_steps,
        "state_names": list(task.state_names),
        "action_names": list(task.action_names),
        "rate_of": dict(task.rate_of),
        "dt": task.dt,
    }
    obs, act = env.observation_space, env.action_space
    arrays = {
        "env/observation_low": np.asarray(getattr(obs, "low", np.nan), dtype=np.float64),
        "env/observation_high": np.asarray(getattr(obs, "high", np.nan), dtype=np.float64),
        "env/action_low": np.asarray(getattr(act, "low", np.nan), dtype=np.float64),
        "env/action_high": np.asarray(getattr(act, "high", np.nan), dtype=np.float64),
    }
    return meta, arrays


def check_env(
    saved: tuple[dict[str, Any], dict[str, np.ndarray]],
    found: tuple[dict[str, Any], dict[str, np.ndarray]],
    owner: str = _OWNER,
) -> None:
    """Refuse an env that differs from the saved one, naming the first difference."""
    (meta, arrays), (now, now_arrays) = saved, found
    for key, value in meta.items():
        if now[key] != value:
            expected = f"an env whose {key} is {value!r}, as in the saved agent"
            fail("env", owner, expected, now[key])
    for key, value in arrays.items():
        other = now_arrays[key]
        if other.shape != value.shape or not np.array_equal(other, value, equal_nan=True):
            name = key.split("/")[1].replace("_", " ")
            expected = f"an env whose {name} is {value.tolist()!r}, as in the saved agent"
            fail("env", owner, expected, other.tolist())


def trial_seed(meta: dict[str, Any]) -> np.random.SeedSequence:
    """The trial's SeedSequence from its header entry."""
    return np.random.SeedSequence(
        int(meta["entropy"]), spawn_key=tuple(meta["spawn_key"]), pool_size=int(meta["pool_size"])
    )


def _env_generator(env: gym.Env[Any, Any]) -> dict[str, Any] | None:
    rng = getattr(env.unwrapped, "_np_random", None)
    return None if rng is None else generator_state(rng)


def save_trial(
    path: str | os.PathLike[str], state: TrialState, seed: np.random.SeedSequence
) -> Path:
    """Write ``state`` (a trial of the SeedSequence ``seed``) to ``path``; returns the path."""
    task = state.agent.task
    env_meta, arrays = env_description(state.env, task)
    cur = state.curriculum
    if isinstance(cur, AutoCurriculum):
        cur_meta, cur_arrays = auto_state(cur)
        curriculum: dict[str, Any] = {"kind": "auto", "state": cur_meta}
        arrays.update({f"curriculum/{k}": v for k, v in cur_arrays.items()})
    else:
        curriculum = {"kind": "phases"}
    agent_meta, agent_arrays = agent_state(state.agent)
    arrays.update({f"agent/{k}": v for k, v in agent_arrays.items()})
    header = {
        "config": config_to_dict(state.config),
        "env": env_meta,
        "seed": {
            "entropy": int(seed.entropy),  # type: ignore[arg-type]
            "spawn_key": [int(k) for k in seed.spawn_key],
            "pool_size": int(seed.pool_size),
        },
        "env_seed": state.env_seed,
        "evaluation_seed": state.evaluation_seed,
        "episodes_done": state.episodes_done,
        "budget": state.budget,
        "generators": {"trial": generator_state(state.rng), "env": _env_generator(state.env)},
        "curriculum": curriculum,
        "agent": agent_meta,
    }
    return write_agent_file(path, header, arrays)


def read_header(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and arrays of a saved MLAC agent (:func:`read_agent_file`)."""
    header, arrays = read_agent_file(path)
    if "config" not in header or "agent" not in header:
        raise AgentFileError(f"'{path}' is not a saved MLAC agent: it has no config or agent.")
    return header, arrays


def load_trial(
    path: str | os.PathLike[str],
    *,
    env: gym.Env[Any, Any] | None = None,
    task: TaskSpec | None = None,
) -> tuple[TrialState, np.random.SeedSequence]:
    """The trial state saved at ``path``, on ``env`` (default: made from the saved config).

    Parameters
    ----------
    path : path-like
    env : gymnasium.Env, optional
        The env to continue on; it must be the saved one (id, keyword arguments, step limit,
        spaces). Needed for an env of one's own, which the configuration does not name.
    task : TaskSpec, optional
        The task of an env of one's own, as given when it was trained.

    Returns
    -------
    (TrialState, numpy.random.SeedSequence)
        The state, ready for :func:`flexhdp.agents.continue_trial`, and the trial's seed.

    Raises
    ------
    AgentFileError
        If the file is truncated, damaged, foreign, of another format version, or holds values
        that do not fit together.
    ValueError
        If ``env`` (or ``task``) differs from the saved env, naming what differs.
    """
    header, arrays = read_header(path)
    try:
        config = config_from_dict(header["config"])
        seed = trial_seed(header["seed"])
    except (KeyError, ValueError, TypeError) as exc:
        raise AgentFileError(f"'{path}' holds a configuration flexhdp cannot read: {exc}") from exc
    saved = (header["env"], split_env(arrays))
    if env is not None:  # an env passed in is checked before anything is built on it
        check_env(saved, env_description(env, TaskSpec.from_env(env) if task is None else task))
    state = start_trial(config, seed, env=env, task=task)
    try:
        check_env(saved, env_description(state.env, state.agent.task))
        _restore(state, header, arrays, path)
    except BaseException:
        if env is None:
            state.close()
        raise
    return state, seed


def split_env(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The env's arrays of a saved agent (its spaces' bounds)."""
    return {k: v for k, v in arrays.items() if k.startswith("env/")}


def _restore(
    state: TrialState,
    header: dict[str, Any],
    arrays: dict[str, np.ndarray],
    path: str | os.PathLike[str],
) -> None:
    """Put the saved position into the freshly started ``state`` (same config and seed)."""
    task = state.agent.task
    config = state.config.agent
    assert config is not None
    try:
        state.agent = restore_agent(header["agent"], split_arrays(arrays, "agent"), task, config)
        cur = state.curriculum
        if isinstance(cur, AutoCurriculum):
            own = split_arrays(arrays, "curriculum")
            restore_auto_state(cur, header["curriculum"]["state"], own, task, config)
            if cur._lineage is not None:
                state.agent = cur._lineage.agent
        state.rng = generator_from_state(header["generators"]["trial"])
        env_rng = header["generators"]["env"]
        if env_rng is not None:
            state.env.unwrapped.np_random = generator_from_state(env_rng)
        state.episodes_done = int(header["episodes_done"])
        state.budget = int(header["budget"])
        if state.budget < state.episodes_done:
            raise ValueError(f"a budget of {state.budget} below {state.episodes_done} episodes")
    except (KeyError, ValueError, TypeError, IndexError, AssertionError) as exc:
        raise AgentFileError(
            f"'{path}' holds an agent that does not fit together ({type(exc).__name__}: {exc})."
        ) from exc
