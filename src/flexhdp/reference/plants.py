"""The plants a reference is optimised on: s_{t+1} = f(s_t, a_t), its rollout and Jacobians.

The adjoint solver (:mod:`flexhdp.reference.adjoint`) needs only two things of a plant: the
trajectory of an action sequence and the Jacobians A_t = df/ds, B_t = df/da along it. Three
plants provide them: a linear one with exact Jacobians (for tests with known answers), any pure
transition function with central differences (generic, slow), and the 2D quadrotor's compiled
one-step map, whose central differences run in one numba kernel (16 one-step evaluations per
time step, so a gradient costs about as much as 17 rollouts). The motor pendulum's compiled map
wraps its angle, so its central differences take the angle difference modulo 2 pi: the wrap is a
relabelling of the same physical angle and has derivative one wherever it is defined.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numba
import numpy as np
from numpy.typing import NDArray

from flexhdp.envs.pendulum import pendulum_step_kernel
from flexhdp.envs.quadrotor_dynamics import step_kernel

__all__ = ["FunctionPlant", "LinearPlant", "PendulumPlant", "Plant", "QuadrotorPlant"]


class Plant(Protocol):
    """A deterministic discrete-time plant s_{t+1} = f(s_t, a_t) with its Jacobians."""

    @property
    def n_states(self) -> int:
        """Number of state variables n_s."""
        ...

    @property
    def n_actions(self) -> int:
        """Number of action variables n_a."""
        ...

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States s_0 .. s_T, shape (T+1, n_s), for actions (T, n_a) from s0 (n_s,)."""
        ...

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """A_t = df/ds (T, n_s, n_s) and B_t = df/da (T, n_s, n_a) at (s_t, a_t), t < T."""
        ...


@dataclass(frozen=True)
class LinearPlant:
    """s_{t+1} = A s_t + B a_t, exact Jacobians (for tests with known answers).

    Parameters
    ----------
    A : ndarray, shape (n_s, n_s)
    B : ndarray, shape (n_s, n_a)
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])

    @property
    def n_actions(self) -> int:
        """Number of actions."""
        return int(self.B.shape[1])

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (T+1, n_s)."""
        states = np.empty((actions.shape[0] + 1, self.n_states))
        states[0] = s0
        for t in range(actions.shape[0]):
            states[t + 1] = self.A @ states[t] + self.B @ actions[t]
        return states

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Constant Jacobians repeated over the T steps."""
        horizon = actions.shape[0]
        return (
            np.broadcast_to(self.A, (horizon, *self.A.shape)).copy(),
            np.broadcast_to(self.B, (horizon, *self.B.shape)).copy(),
        )


@dataclass(frozen=True)
class FunctionPlant:
    """Any pure transition function, with Jacobians by central differences (slow, generic).

    Parameters
    ----------
    transition : callable
        ``transition(s (n_s,), a (n_a,)) -> s' (n_s,)``, e.g. ``env.unwrapped.transition``.
    n_states, n_actions : int
    step : float
        Relative finite-difference step.
    """

    transition: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]
    n_states: int
    n_actions: int
    step: float = 1e-6

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (T+1, n_s)."""
        states = np.empty((actions.shape[0] + 1, self.n_states))
        states[0] = s0
        for t in range(actions.shape[0]):
            states[t + 1] = self.transition(states[t], actions[t])
        return states

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Central-difference Jacobians."""
        horizon = actions.shape[0]
        jac_s = np.empty((horizon, self.n_states, self.n_states))
        jac_a = np.empty((horizon, self.n_states, self.n_actions))
        for t in range(horizon):
            s, a = states[t], actions[t]
            for i in range(self.n_states):
                h = self.step * max(1.0, abs(s[i]))
                sp, sm = s.copy(), s.copy()
                sp[i] += h
                sm[i] -= h
                jac_s[t, :, i] = (self.transition(sp, a) - self.transition(sm, a)) / (2 * h)
            for j in range(self.n_actions):
                h = self.step * max(1.0, abs(a[j]))
                ap, am = a.copy(), a.copy()
                ap[j] += h
                am[j] -= h
                jac_a[t, :, j] = (self.transition(s, ap) - self.transition(s, am)) / (2 * h)
        return jac_s, jac_a


@numba.njit(cache=True)
def _quad_rollout(
    s0: NDArray[np.float64], actions: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    horizon = actions.shape[0]
    states = np.empty((horizon + 1, s0.shape[0]))
    states[0] = s0
    for t in range(horizon):
        states[t + 1] = step_kernel(states[t], actions[t], p)
    return states


@numba.njit(cache=True)
def _quad_linearize(
    states: NDArray[np.float64], actions: NDArray[np.float64], p: NDArray[np.float64], rel: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    horizon = actions.shape[0]
    n_s = states.shape[1]
    n_a = actions.shape[1]
    jac_s = np.empty((horizon, n_s, n_s))
    jac_a = np.empty((horizon, n_s, n_a))
    x = np.empty(n_s + n_a)
    for t in range(horizon):
        # central differences over the stacked (state, action) vector, one column at a time
        x[:n_s] = states[t]
        x[n_s:] = actions[t]
        for i in range(n_s + n_a):
            h = rel * max(1.0, abs(x[i]))
            keep = x[i]
            x[i] = keep + h
            fp = step_kernel(x[:n_s].copy(), x[n_s:].copy(), p)
            x[i] = keep - h
            fm = step_kernel(x[:n_s].copy(), x[n_s:].copy(), p)
            x[i] = keep
            jac = jac_s[t] if i < n_s else jac_a[t]
            col = i if i < n_s else i - n_s
            for r in range(n_s):
                jac[r, col] = (fp[r] - fm[r]) / (2.0 * h)
    return jac_s, jac_a


@dataclass(frozen=True)
class QuadrotorPlant:
    """The 2D quadrotor's one-step map, compiled.

    The map is :func:`flexhdp.envs.quadrotor_dynamics.step_kernel`, the one the env steps with.

    Parameters
    ----------
    params : ndarray, shape (17,)
        ``QuadrotorParams.as_array()`` (integrator and dt included).
    step : float
        Relative central-difference step for the Jacobians.
    """

    params: NDArray[np.float64]
    step: float = 1e-6
    n_states: int = 6
    n_actions: int = 2

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (T+1, 6)."""
        return _quad_rollout(
            np.ascontiguousarray(s0, dtype=np.float64),
            np.ascontiguousarray(actions, dtype=np.float64),
            self.params,
        )

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Central-difference Jacobians (T, 6, 6) and (T, 6, 2)."""
        return _quad_linearize(
            np.ascontiguousarray(states, dtype=np.float64),
            np.ascontiguousarray(actions, dtype=np.float64),
            self.params,
            self.step,
        )


@numba.njit(cache=True)
def _pendulum_rollout(
    s0: NDArray[np.float64], actions: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    horizon = actions.shape[0]
    states = np.empty((horizon + 1, 2))
    states[0] = s0
    for t in range(horizon):
        states[t + 1] = pendulum_step_kernel(states[t], actions[t], p)
    return states


@numba.njit(cache=True)
def _pendulum_linearize(
    states: NDArray[np.float64], actions: NDArray[np.float64], p: NDArray[np.float64], rel: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    horizon = actions.shape[0]
    jac_s = np.empty((horizon, 2, 2))
    jac_a = np.empty((horizon, 2, 1))
    x = np.empty(3)
    two_pi = 2.0 * np.pi
    for t in range(horizon):
        x[:2] = states[t]
        x[2] = actions[t, 0]
        for i in range(3):
            h = rel * max(1.0, abs(x[i]))
            keep = x[i]
            x[i] = keep + h
            fp = pendulum_step_kernel(x[:2].copy(), x[2:].copy(), p)
            x[i] = keep - h
            fm = pendulum_step_kernel(x[:2].copy(), x[2:].copy(), p)
            x[i] = keep
            # the two successors may lie either side of the cut at +-pi
            d0 = (fp[0] - fm[0] + np.pi) % two_pi - np.pi
            jac = jac_s[t] if i < 2 else jac_a[t]
            col = i if i < 2 else 0
            jac[0, col] = d0 / (2.0 * h)
            jac[1, col] = (fp[1] - fm[1]) / (2.0 * h)
    return jac_s, jac_a


@dataclass(frozen=True)
class PendulumPlant:
    """The motor pendulum's one-step map, compiled, angle wrapped to [-pi, pi).

    The map is :func:`flexhdp.envs.pendulum.pendulum_step_kernel`, the one the env steps with
    (the env clips the voltage first; keep the actions in the box).

    Parameters
    ----------
    params : ndarray, shape (6,)
        ``PendulumParams.as_array()`` (integrator and dt included).
    step : float
        Relative central-difference step for the Jacobians.
    """

    params: NDArray[np.float64]
    step: float = 1e-6
    n_states: int = 2
    n_actions: int = 1

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (T+1, 2)."""
        return _pendulum_rollout(
            np.ascontiguousarray(s0, dtype=np.float64),
            np.ascontiguousarray(actions, dtype=np.float64),
            self.params,
        )

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Central-difference Jacobians (T, 2, 2) and (T, 2, 1), angle differences wrapped."""
        return _pendulum_linearize(
            np.ascontiguousarray(states, dtype=np.float64),
            np.ascontiguousarray(actions, dtype=np.float64),
            self.params,
            self.step,
        )
