"""The model-based task protocol that every flexhdp environment satisfies on ``env.unwrapped``.

Model-based actor-critic methods (MLAC, paper Section III) need more from an environment than the
Gymnasium ``step``: the names of the variables (to build the agent's index masks, Section IV), which
rate belongs to which position (the incremental plant model learns rates), the reward as a function
with an action gradient (the policy gradient), and a pure transition function (for counterfactual
evaluations and tests).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ModelBasedTask",
    "RewardFunction",
    "StateGradientReward",
    "TargetReward",
    "UncheckedReward",
    "UncheckedStateGradientReward",
]


@runtime_checkable
class RewardFunction(Protocol):
    """A reward rho(s, a) with its gradient with respect to the action."""

    def __call__(self, s: ArrayLike, a: ArrayLike) -> float:
        """Reward for state ``s`` (n_s,) and action ``a`` (n_a,)."""
        ...

    def action_gradient(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """d rho / d a, shape (n_a,)."""
        ...


@runtime_checkable
class UncheckedReward(RewardFunction, Protocol):
    """A reward that also offers its two methods without argument checks, for per-step callers.

    The agent's step passes float64 arrays of the full state and action, right by construction;
    a reward with these methods is called through them, any other through the two above. Both
    pairs must give the same numbers.
    """

    def reward_unchecked(self, s: NDArray[np.float64], a: NDArray[np.float64]) -> float:
        """rho(s, a) for float64 arrays of shapes (n_s,) and (n_a,)."""
        ...

    def action_gradient_unchecked(
        self, s: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """d rho / d a for float64 arrays of shapes (n_s,) and (n_a,)."""
        ...


@runtime_checkable
class StateGradientReward(RewardFunction, Protocol):
    """A reward that also gives its gradient with respect to the state, which the policy
    gradient over several plant-model steps needs (``agent.lookahead``)."""

    def state_gradient(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """d rho / d s, shape (n_s,)."""
        ...


@runtime_checkable
class UncheckedStateGradientReward(StateGradientReward, Protocol):
    """A state-gradient reward that also offers the gradient without argument checks (the same
    numbers), as :class:`UncheckedReward` does for the reward and its action gradient."""

    def state_gradient_unchecked(
        self, s: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """d rho / d s for float64 arrays of shapes (n_s,) and (n_a,)."""
        ...


@runtime_checkable
class TargetReward(RewardFunction, Protocol):
    """A reward with a target state, around which the agent may imagine transitions
    (``[agent.imagination] at_target``)."""

    @property
    def s_desired(self) -> NDArray[np.float64]:
        """The target state, shape (n_s,)."""
        ...


@runtime_checkable
class ModelBasedTask(Protocol):
    """What an agent may rely on besides the Gymnasium API.

    Attributes
    ----------
    state_names : tuple of str
        Names of the state variables, in state order.
    action_names : tuple of str
        Names of the action variables, in action order.
    rate_of : dict of str to str
        Position variable -> its time derivative, e.g. ``{"z": "zdot"}``.
    dt : float
        Control step [s].
    reward_function : RewardFunction
        The reward ``env.step`` returns, rho(s_t, clip(a_t)) on the pre-transition state.
    """

    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    rate_of: dict[str, str]
    dt: float
    reward_function: RewardFunction

    def transition(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Pure next state, shape (n_s,), for state ``s`` and action ``a`` clipped to the Box.

        Uses no random numbers and leaves the environment's state unchanged.
        """
        ...

    def is_out_of_bounds(self, s: ArrayLike) -> bool:
        """The environment's termination test applied to state ``s``."""
        ...
