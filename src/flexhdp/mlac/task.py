"""The agent's view of an environment: variable names and roles, limits, reward, dynamics.

MLAC (paper Section III) needs, besides the Gymnasium API, the names of the state and action
variables (the flexible agent's active sets are index arrays into them, Section IV), which state is
the rate of which position (the incremental plant model of Section III.C, and the pairing rule of
Section IV.B), the reward as a function with an action gradient (eq. 4) and, for the
counterfactual learning transition of the original code, a pure transition function.

Every flexhdp environment offers these on ``env.unwrapped`` (the ``ModelBasedTask`` protocol);
for any other Gymnasium environment with Box spaces pass them to :meth:`TaskSpec.from_env`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexhdp.envs.task import RewardFunction

__all__ = ["TaskSpec"]

Transition = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True, eq=False)
class TaskSpec:
    """Variable names and roles, action limits, reward and (optional) pure dynamics of a task.

    Parameters
    ----------
    state_names : tuple of str
        Names of the n_s state variables, in observation order.
    action_names : tuple of str
        Names of the n_a action variables, in action order.
    rate_of : dict of str to str
        Position variable -> its time derivative (rate), e.g. ``{"z": "zdot"}``.
    dt : float
        Control step [s]; every memory sample ages by dt per step.
    action_low, action_high : ndarray, shape (n_a,)
        Action limits (the Box bounds); the actor's outputs and the explored actions are
        clipped to them.
    reward_function : RewardFunction
        rho(s, a) over the full state and action, with ``action_gradient(s, a)`` of shape (n_a,).
    transition : callable or None
        Pure next state ``f(s, a) -> s'`` of shape (n_s,), or None if the task has none (then only
        the executed transition can be learned from).
    """

    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    rate_of: Mapping[str, str]
    dt: float
    action_low: NDArray[np.float64]
    action_high: NDArray[np.float64]
    reward_function: RewardFunction
    transition: Transition | None = None

    def __post_init__(self) -> None:
        owner = "TaskSpec"
        n_a = len(self.action_names)
        for name, arr in (("action_low", self.action_low), ("action_high", self.action_high)):
            if np.shape(arr) != (n_a,) or not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"The '{name}' parameter of {owner} must be a finite array of shape ({n_a},). "
                    f"Got {arr!r} instead."
                )
        if np.any(self.action_low >= self.action_high):
            raise ValueError(
                f"The 'action_low' parameter of {owner} must be below 'action_high' everywhere. "
                f"Got {self.action_low!r} and {self.action_high!r} instead."
            )
        if not (np.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"The 'dt' parameter of {owner} must be a float > 0. Got {self.dt!r}.")
        for kind, names in (("state_names", self.state_names), ("action_names", self.action_names)):
            if len(set(names)) != len(names) or not names:
                raise ValueError(
                    f"The '{kind}' parameter of {owner} must be non-empty unique names. "
                    f"Got {names!r} instead."
                )
        for pos, rate in self.rate_of.items():
            if pos not in self.state_names or rate not in self.state_names:
                raise ValueError(
                    f"The 'rate_of' parameter of {owner} must map state names to state names. "
                    f"Got {pos!r} -> {rate!r} (states: {', '.join(self.state_names)})."
                )
        if not callable(getattr(self.reward_function, "action_gradient", None)):
            raise TypeError(
                f"The 'reward_function' parameter of {owner} must have an action_gradient(s, a) "
                f"method. Got {self.reward_function!r} instead."
            )

    @property
    def positions(self) -> frozenset[str]:
        """Names of the position and attitude states (the keys of ``rate_of``)."""
        return frozenset(self.rate_of)

    @classmethod
    def from_env(
        cls,
        env: gym.Env[Any, Any],
        *,
        state_names: Sequence[str] | None = None,
        action_names: Sequence[str] | None = None,
        rate_of: Mapping[str, str] | None = None,
        dt: float | None = None,
        reward_function: RewardFunction | None = None,
        transition: Transition | None = None,
    ) -> TaskSpec:
        """Build the spec of ``env``, taking from ``env.unwrapped`` whatever is not given.

        Parameters
        ----------
        env : gymnasium.Env
            An environment with 1-D Box observation and action spaces.
        state_names, action_names, rate_of, dt, reward_function, transition : optional
            Override or supply the task attributes (see the class docstring). Names default to
            ``s0, s1, ...`` and ``a0, a1, ...`` when the env has none; ``rate_of`` to ``{}``.

        Raises
        ------
        TypeError
            If a space is not a 1-D Box, or no reward function with an action gradient is known.
        """
        base = env.unwrapped
        obs, act = env.observation_space, env.action_space
        for label, space in (("observation_space", obs), ("action_space", act)):
            if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
                raise TypeError(
                    f"The env's {label} must be a 1-D gymnasium.spaces.Box. Got {space!r} instead."
                )
        assert isinstance(obs, gym.spaces.Box) and isinstance(act, gym.spaces.Box)
        n_s, n_a = obs.shape[0], act.shape[0]
        s_names = tuple(
            state_names
            if state_names is not None
            else getattr(base, "state_names", [f"s{i}" for i in range(n_s)])
        )
        a_names = tuple(
            action_names
            if action_names is not None
            else getattr(base, "action_names", [f"a{i}" for i in range(n_a)])
        )
        if len(s_names) != n_s or len(a_names) != n_a:
            raise ValueError(
                f"The env has {n_s} states and {n_a} actions, but {len(s_names)} state names and "
                f"{len(a_names)} action names were given."
            )
        reward = (
            reward_function
            if reward_function is not None
            else getattr(base, "reward_function", None)
        )
        if reward is None:
            raise TypeError(
                "The env has no 'reward_function' (rho(s, a) with action_gradient(s, a)); "
                "pass reward_function= to TaskSpec.from_env."
            )
        step_dt = dt if dt is not None else getattr(base, "dt", None)
        if step_dt is None:
            raise TypeError("The env has no 'dt' attribute; pass dt= to TaskSpec.from_env.")
        dyn = transition if transition is not None else getattr(base, "transition", None)
        return cls(
            state_names=s_names,
            action_names=a_names,
            rate_of=dict(rate_of if rate_of is not None else getattr(base, "rate_of", {})),
            dt=float(step_dt),
            action_low=np.asarray(act.low, dtype=np.float64).copy(),
            action_high=np.asarray(act.high, dtype=np.float64).copy(),
            reward_function=reward,
            transition=dyn,
        )
