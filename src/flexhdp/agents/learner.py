"""``flexhdp.MLAC``: the agent as a Python user holds it, in the manner of Stable-Baselines3.

::

    agent = flexhdp.MLAC("flexhdp-ffa")          # a preset, a TOML file or an ExperimentConfig
    agent.learn(150)                             # episodes
    action, _ = agent.predict(observation)       # greedy; deterministic=False explores
    agent.save("ffa.npz")
    agent = flexhdp.MLAC.load("ffa.npz")         # and learn on, bit for bit

It holds one trial's :class:`~flexhdp.trial_state.TrialState`: the agent, its curriculum, the
trial's generators and envs. ``learn`` runs episodes on it (:func:`~flexhdp.agents.
continue_trial`), ``save`` and ``load`` are :mod:`flexhdp.agents.checkpoint`, so a saved agent
learns on exactly as the one never saved. ``predict`` has SB3's signature, so
``stable_baselines3.common.evaluation.evaluate_policy(agent, env)`` works unmodified.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_instance, check_int, fail, type_name
from flexhdp.agents.checkpoint import load_trial, save_trial
from flexhdp.agents.continuation import continue_trial
from flexhdp.config import ExperimentConfig, load_config
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.task import TaskSpec
from flexhdp.results.trial_result import TrialResult
from flexhdp.seeds import Child, child_rng, trial_seeds
from flexhdp.trial_state import TrialState, start_trial

__all__ = ["MLAC"]


class MLAC:
    """A flexible MLAC agent with its task: build, learn, predict, save, load.

    Parameters
    ----------
    config : str, path or ExperimentConfig
        A preset name (``"flexhdp-ffa"``), a TOML file or a configuration with ``[agent]`` and
        ``[curriculum]``.
    env : gymnasium.Env, optional
        An environment of one's own in place of the configured one (Box spaces; it is the
        caller's to close). Without one the configured env is made.
    task : TaskSpec, optional
        The task of ``env`` where its ``unwrapped`` does not describe itself
        (:meth:`TaskSpec.from_env` with names, rates, dt and the reward).
    seed : int or numpy.random.SeedSequence, optional
        An int is a root seed: the agent is trial 0 of it, as ``flexhdp train --seed`` trains
        (default the configuration's ``seed``).
    """

    def __init__(
        self,
        config: str | os.PathLike[str] | ExperimentConfig,
        *,
        env: gym.Env[Any, Any] | None = None,
        task: TaskSpec | None = None,
        seed: int | np.random.SeedSequence | None = None,
    ) -> None:
        cfg = config if isinstance(config, ExperimentConfig) else _load(config)
        if env is not None:
            check_instance(env, "env", "MLAC", gym.Env)
        if task is not None:
            check_instance(task, "task", "MLAC", TaskSpec)
        if isinstance(seed, np.random.SeedSequence):
            sequence = seed
        else:
            root = cfg.seed if seed is None else check_int(seed, "seed", "MLAC", low=0)
            sequence = trial_seeds(root, [cfg.name], 1)[(cfg.name, 0)]
        self._own_env = env is not None
        self._begin(start_trial(cfg, sequence, env=env, task=task), sequence)

    def _begin(self, state: TrialState, seed: np.random.SeedSequence) -> None:
        self._state = state
        self._seed = seed
        # a child apart from the trial's own, so predicting never changes what the agent learns
        self._predict_rng = child_rng(seed, Child.PREDICT)
        self._steps = np.zeros(0, dtype=np.int64)

    # -- what it holds -------------------------------------------------------------------------
    @property
    def config(self) -> ExperimentConfig:
        """The configuration."""
        return self._state.config

    @property
    def agent(self) -> MLACAgent:
        """The MLAC agent in use (its memories, active variables; :class:`MLACAgent`)."""
        return self._state.agent

    @property
    def env(self) -> gym.Env[Any, Any]:
        """The training env."""
        return self._state.env

    @property
    def episodes_done(self) -> int:
        """Episodes learned so far."""
        return self._state.episodes_done

    @property
    def state(self) -> TrialState:
        """The whole trial state (curriculum, generators, envs)."""
        return self._state

    # -- learning and acting -------------------------------------------------------------------
    def learn(self, episodes: int | None = None) -> TrialResult:
        """Learn for ``episodes`` more episodes (default: to the end of the trial's budget,
        ``config.episodes``, or another ``config.episodes`` past it); returns their record."""
        state = self._state
        if episodes is None:
            left = state.budget - state.episodes_done
            episodes = left if left > 0 else state.config.episodes
        n = check_int(episodes, "episodes", "MLAC.learn", low=1)
        return continue_trial(state, state.episodes_done + n)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float64], None]:
        """The policy's action for ``observation``, as Stable-Baselines3's ``predict``.

        Parameters
        ----------
        observation : array_like, shape (n_s,) or (n_envs, n_s)
            Full env states (one, or a batch).
        state : None
            Unused (the policy has no recurrent state); returned as None.
        episode_start : array_like of bool, shape (n_envs,), optional
            Where a new episode starts: its step count restarts (for ``deterministic=False``).
        deterministic : bool, default True
            True: the greedy policy, changing nothing (:meth:`MLACAgent.greedy_action`). False:
            the training exploration on top, N(0, (fraction * limit)^2) on the active actions
            every j-th step of an episode (Section V.D), from a generator of its own, so that
            predicting never changes what the agent learns.

        Returns
        -------
        (ndarray, None)
            Actions of shape (n_a,) or (n_envs, n_a), and no state.
        """
        agent = self._state.agent
        n_s = len(agent.task.state_names)
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim not in (1, 2) or obs.shape[-1] != n_s:
            expected = f"an array of shape ({n_s},) or (n_envs, {n_s})"
            fail("observation", "MLAC.predict", expected, f"shape {obs.shape}")
        batch = np.atleast_2d(obs)
        actions = np.stack([agent.greedy_action(np.ascontiguousarray(s)) for s in batch])
        if not deterministic:
            self._explore(agent, actions, episode_start)
        return (actions if obs.ndim == 2 else actions[0]), None

    def _explore(self, agent: MLACAgent, actions: NDArray[np.float64], episode_start: Any) -> None:
        n = actions.shape[0]
        if self._steps.shape[0] != n:
            self._steps = np.zeros(n, dtype=np.int64)
        if episode_start is not None:
            starts = np.broadcast_to(np.asarray(episode_start, dtype=bool), (n,))
            self._steps[starts] = 0
        for i in range(n):  # explore perturbs every j-th step, returns the rest as they are
            actions[i] = agent.explore(actions[i], int(self._steps[i]), self._predict_rng)
        self._steps += 1

    # -- keeping it ----------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save the agent, its curriculum position and generators to ``path`` (npz, no pickle;
        docs/agent.md, "Keeping a trained agent"); returns the path."""
        return save_trial(path, self._state, self._seed)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        *,
        env: gym.Env[Any, Any] | None = None,
        task: TaskSpec | None = None,
    ) -> MLAC:
        """The agent saved at ``path``, on ``env`` (default: the saved config's env), checked
        against it before any step; it learns on as if it had never been saved.

        Raises
        ------
        flexhdp.agents.AgentFileError
            If the file is truncated, damaged, foreign or of another format version.
        ValueError
            If ``env`` differs from the saved one (id, keyword arguments, spaces, names).
        """
        if env is not None:
            check_instance(env, "env", "MLAC.load", gym.Env)
        state, seed = load_trial(path, env=env, task=task)
        self = cls.__new__(cls)
        self._own_env = env is not None
        self._begin(state, seed)
        return self

    def close(self) -> None:
        """Close the envs this agent made (not an env passed in)."""
        if self._own_env:
            if self._state.evaluation_env is not None:
                self._state.evaluation_env.close()
        else:
            self._state.close()

    def __repr__(self) -> str:
        agent = self._state.agent
        return (
            f"MLAC({self.config.name!r}, episodes_done={self.episodes_done}, "
            f"states={agent.states}, actions={agent.actions})"
        )


def _load(config: Any) -> ExperimentConfig:
    if not isinstance(config, str | os.PathLike):
        expected = "a preset name, a TOML file or an ExperimentConfig"
        fail("config", "MLAC", expected, type_name(config), TypeError)
    return load_config(config if isinstance(config, str) else Path(config))
