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

from flexhdp._types import Transition
from flexhdp._validation import check_array, check_real, fail
from flexhdp.envs.protocol import (
    RewardFunction,
    StateGradientReward,
    UncheckedReward,
    UncheckedStateGradientReward,
)
from flexhdp.envs.reward import QuadraticReward

__all__ = [
    "GradientFn",
    "RewardFn",
    "RewardWeights",
    "TaskSpec",
    "Transition",
    "quadratic_weights",
    "reward_functions",
    "state_gradient_function",
]

#: rho(s, a) and d rho / d a over the full state and action, as the step calls them.
RewardFn = Callable[[NDArray[np.float64], NDArray[np.float64]], float]
GradientFn = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]
#: A :class:`~flexhdp.envs.reward.QuadraticReward`'s ``(s_desired, Ws, Wa)`` over the full state
#: and action: what the compiled parts of the step (the look-ahead, the imagined transitions)
#: evaluate the reward and its gradients from.
RewardWeights = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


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
            check_array(arr, name, owner, (n_a,))
        if np.any(self.action_low >= self.action_high):
            fail("action_low", owner, "below 'action_high' everywhere", self.action_low)
        check_real(self.dt, "dt", owner, low=0.0, low_inclusive=False)
        for kind, names in (("state_names", self.state_names), ("action_names", self.action_names)):
            if len(set(names)) != len(names) or not names:
                fail(kind, owner, "non-empty unique names", names)
        for pos, rate in self.rate_of.items():
            if pos not in self.state_names or rate not in self.state_names:
                expected = f"a map of state names to state names ({', '.join(self.state_names)})"
                fail("rate_of", owner, expected, {pos: rate})
        if not callable(getattr(self.reward_function, "action_gradient", None)):
            expected = "a reward with an action_gradient(s, a) method"
            fail("reward_function", owner, expected, self.reward_function, TypeError)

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
        owner = "TaskSpec.from_env"
        base = env.unwrapped
        obs, act = env.observation_space, env.action_space
        for label, space in (("observation_space", obs), ("action_space", act)):
            if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
                fail(f"env.{label}", owner, "a 1-D gymnasium.spaces.Box", space, TypeError)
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
        for param, names, n in (("state_names", s_names, n_s), ("action_names", a_names, n_a)):
            if len(names) != n:
                fail(param, owner, f"{n} names, one per {param[:-7]} of the env", names)
        reward = (
            reward_function
            if reward_function is not None
            else getattr(base, "reward_function", None)
        )
        if reward is None:
            expected = "given: the env has no 'reward_function' (rho(s, a) with action_gradient)"
            fail("reward_function", owner, expected, None, TypeError)
        step_dt = dt if dt is not None else getattr(base, "dt", None)
        if step_dt is None:
            fail("dt", owner, "given: the env has no 'dt' attribute", None, TypeError)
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


def reward_functions(reward: RewardFunction) -> tuple[RewardFn, GradientFn]:
    """rho(s, a) and d rho / d a of a task's reward, as the per-step path calls them.

    The step passes float64 arrays of the full state and action, right by construction, so a
    reward with the optional :class:`~flexhdp.envs.protocol.UncheckedReward` methods (as
    :class:`flexhdp.envs.QuadraticReward` has) is called through those; any other reward through
    ``__call__`` and ``action_gradient``. Both give the same numbers; the unchecked ones skip
    the conversions and shape checks.
    """
    if isinstance(reward, UncheckedReward):
        return reward.reward_unchecked, reward.action_gradient_unchecked

    def checked_rho(s: NDArray[np.float64], a: NDArray[np.float64]) -> float:
        return float(reward(s, a))

    def checked_gradient(s: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(reward.action_gradient(s, a), dtype=np.float64)

    return checked_rho, checked_gradient


def state_gradient_function(reward: RewardFunction) -> GradientFn | None:
    """d rho / d s of a task's reward as the look-ahead calls it, or None where the reward has
    no ``state_gradient`` (:class:`~flexhdp.envs.protocol.StateGradientReward`).

    As in :func:`reward_functions`, a reward with the unchecked method
    (:class:`~flexhdp.envs.protocol.UncheckedStateGradientReward`, as
    :class:`flexhdp.envs.QuadraticReward` is) is called through it: the same numbers without
    the conversions and shape checks.
    """
    if isinstance(reward, UncheckedStateGradientReward):
        return reward.state_gradient_unchecked
    if not isinstance(reward, StateGradientReward):
        return None

    def checked_gradient(s: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(reward.state_gradient(s, a), dtype=np.float64)

    return checked_gradient


def quadratic_weights(reward: RewardFunction) -> RewardWeights | None:
    """The weights of a :class:`~flexhdp.envs.reward.QuadraticReward` (eq. 18, every flexhdp
    task's reward), or None for any other reward (a subclass too, which may override it): the
    step's compiled parts then keep the reward's own methods."""
    if type(reward) is not QuadraticReward:
        return None
    return (reward.s_desired, reward.Ws, reward.Wa)
