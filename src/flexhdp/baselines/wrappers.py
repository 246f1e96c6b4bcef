"""The environment as a baseline sees it: the wrappers a Stable-Baselines3 user would apply.

From the inside out (:func:`wrap_env`):

1. the configured env, made as for MLAC (:func:`flexhdp.envs.make_from_config`, with its
   ``TimeLimit``);
2. ``stable_baselines3.common.monitor.Monitor``, which SB3 adds itself when it is missing; its
   per-episode returns and lengths are the trial's training returns and steps (the sum of the
   env's rewards on the executed actions, in float64);
3. :class:`EpisodeRecorder`, which keeps the last episode's states and executed actions in the
   env's own units for the recorded flights;
4. ``gymnasium.wrappers.RescaleAction`` to [-1, 1] on every action dimension: SAC and TD3 squash
   their actions into [-1, 1] and SB3 recommends a normalised action space for all its
   algorithms (the quadrotor's a2 spans only [-0.3, 0.3]);
5. ``gymnasium.wrappers.TransformObservation`` to float32: SB3's networks compute in float32,
   and its buffers store observations in the space's dtype. (``DtypeObservation`` would be the
   shorter spelling, but it casts the Box bounds too, and the quadrotor's unbounded Box,
   +-float64 max, has no float32 value; the float32 Box here is unbounded instead.)

The greedy evaluation maps a raw state to a raw action through the same two wrappers
(:meth:`BaselineEnv.policy`), so that it measures the policy exactly as it acts in training.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import RescaleAction, TransformObservation
from numpy.typing import NDArray

from flexhdp._validation import fail

__all__ = ["BaselineEnv", "EpisodeRecorder", "check_spaces", "float32_box", "wrap_env"]


class EpisodeRecorder(gym.Wrapper[Any, Any, Any, Any]):
    """Keeps the states and executed actions of the current and of the last finished episode.

    SB3's vectorised env resets an episode inside the step that ends it, before any callback
    sees the end, so the step that ends an episode copies it to :attr:`last_episode`, and
    :attr:`acted_on` (the state the last step's action was applied to) survives that reset.
    """

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.state: NDArray[np.float64] | None = None
        self.acted_on: NDArray[np.float64] | None = None
        self._states: list[NDArray[np.float64]] = []
        self._actions: list[NDArray[np.float64]] = []
        self.last_episode: dict[str, NDArray[np.float64]] = {}

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.state = np.array(obs, dtype=np.float64)
        self._states, self._actions = [self.state], []
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        self.acted_on = self.state
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._actions.append(np.array(action, dtype=np.float64))
        self.state = np.array(obs, dtype=np.float64)
        self._states.append(self.state)
        if terminated or truncated:
            self.last_episode = {
                "states": np.array(self._states),
                "actions": np.array(self._actions),
            }
        return obs, reward, terminated, truncated, info


def float32_box(space: gym.spaces.Box) -> gym.spaces.Box:
    """``space`` in float32; bounds beyond float32's range become infinite."""
    info = np.finfo(np.float32)
    low = np.where(space.low < info.min, -np.inf, space.low).astype(np.float32)
    high = np.where(space.high > info.max, np.inf, space.high).astype(np.float32)
    return gym.spaces.Box(low=low, high=high, shape=space.shape, dtype=np.float32)


def check_spaces(env: gym.Env[Any, Any], algorithm: str) -> None:
    """Refuse spaces the wrappers (and so the baselines) cannot handle.

    Raises
    ------
    TypeError
        If the observation space is not a 1-D Box, or the action space not a Box.
    ValueError
        If an action bound is infinite (``RescaleAction`` needs a finite range).
    """
    owner = f"the {algorithm} baseline"
    obs, act = env.observation_space, env.action_space
    if not isinstance(obs, gym.spaces.Box) or len(obs.shape) != 1:
        expected = "a 1-D gymnasium.spaces.Box (a flat vector for SB3's MlpPolicy)"
        fail("env.observation_space", owner, expected, obs, TypeError)
    if not isinstance(act, gym.spaces.Box):
        expected = (
            "a gymnasium.spaces.Box (continuous actions, rescaled to [-1, 1] with RescaleAction)"
        )
        fail("env.action_space", owner, expected, act, TypeError)
    if not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
        fail("env.action_space", owner, "a Box with finite bounds (RescaleAction needs them)", act)


@dataclass(frozen=True, eq=False)
class BaselineEnv:
    """The wrapped env of a baseline and the wrappers the runner reads.

    Attributes
    ----------
    env : gymnasium.Env
        The outermost wrapper, what SB3 trains on.
    monitor : stable_baselines3.common.monitor.Monitor
    recorder : EpisodeRecorder
    rescale : gymnasium.wrappers.RescaleAction
    """

    env: gym.Env[Any, Any]
    monitor: Any
    recorder: EpisodeRecorder
    rescale: RescaleAction[Any, Any, Any]

    def observation(self, state: NDArray[np.float64]) -> Any:
        """A raw state as the policy sees it (float32)."""
        assert isinstance(self.env, TransformObservation)
        return self.env.observation(state)

    def action(self, action: Any) -> NDArray[np.float64]:
        """A policy action in [-1, 1] as the env receives it, in the env's units."""
        return np.asarray(self.rescale.action(action), dtype=np.float64)

    def policy(self, model: Any) -> Any:
        """``policy(s) -> a``: ``model``'s deterministic action at raw state ``s``, in raw units."""

        def act(state: NDArray[np.float64]) -> NDArray[np.float64]:
            scaled, _ = model.predict(self.observation(state), deterministic=True)
            return self.action(scaled)

        return act


def wrap_env(env: gym.Env[Any, Any]) -> BaselineEnv:
    """``env`` in the wrappers of the module docstring (Monitor, recorder, rescale, float32)."""
    from stable_baselines3.common.monitor import Monitor  # the optional [baselines] extra

    monitor = Monitor(env)
    recorder = EpisodeRecorder(monitor)
    rescale = RescaleAction(recorder, min_action=np.float64(-1.0), max_action=np.float64(1.0))
    assert isinstance(rescale.observation_space, gym.spaces.Box)
    outer = TransformObservation(
        rescale,
        functools.partial(np.asarray, dtype=np.float32),
        float32_box(rescale.observation_space),
    )
    return BaselineEnv(env=outer, monitor=monitor, recorder=recorder, rescale=rescale)
