"""The plants a reference is optimised on: s_{t+1} = f(s_t, a_t), its rollout and Jacobians.

The adjoint solver (:mod:`flexhdp.reference.adjoint`) needs only two things of a plant: the
trajectory of an action sequence and the Jacobians A_t = df/ds, B_t = df/da along it. Three
plants provide them: a linear one with exact Jacobians (for tests with known answers), any pure
transition function with central differences (generic, slow), and the 2D quadrotor's compiled
one-step map, whose central differences run in one numba kernel (16 one-step evaluations per
time step, so a gradient costs about as much as 17 rollouts). The motor pendulum's compiled map
wraps its angle, so its central differences take the angle difference modulo 2 pi: the wrap is a
relabelling of the same physical angle and has derivative one wherever it is defined.

The 3D quadrotor (:class:`Quadrotor3DPlant`) is compiled the same way, on the Euler 12-state the
env observes and the reward weighs: 32 one-step evaluations per time step. Its Jacobians are
central differences too rather than analytic: the one-step map chains the Euler-to-quaternion
conversion, the thrust-ratio law on each rotor, blade flapping, fuselage drag and lift (with
their branches in the angle of attack), the quaternion normalisations and the conversion back,
and an analytic derivative of all that would be a second copy of the model to keep in step with
the env's. Differences of the very kernel the env steps with cannot drift from it; their error
(about 1e-9 relative at the step 1e-6) is far below what L-BFGS-B resolves. The generic
:class:`FunctionPlant` on the same env computes the same numbers but calls the checked Python
transition 32 times per time step, which made one optimisation take 80 s instead of a few.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numba
import numpy as np
from numpy.typing import NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.envs.attitude import euler_to_quaternion_into, quaternion_to_euler_into
from flexhdp.envs.pendulum import pendulum_step_kernel
from flexhdp.envs.quadrotor2d_dynamics import step_kernel
from flexhdp.envs.quadrotor3d_dynamics import step_kernel as step_kernel_3d

__all__ = [
    "FunctionPlant",
    "LinearPlant",
    "PendulumPlant",
    "Plant",
    "Quadrotor3DPlant",
    "QuadrotorPlant",
]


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


#: Which compiled one-step map the kernels below take. One rollout and one Jacobian kernel serve
#: all three compiled plants; the map is picked by this code rather than passed as a function,
#: because numba cannot cache a kernel that takes a function argument across processes.
QUADROTOR_2D, QUADROTOR_3D, PENDULUM = 0, 1, 2


@numba.njit(cache=True)
def _quad3d_step(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    # The env's Euler-mode transition (transition_kernel with euler=True) without its checks and
    # its clip to the action box: clipping would halve a central difference taken at the bound.
    s13 = np.empty(13)
    s13[:6] = s[:6]
    euler_to_quaternion_into(s[6], s[7], s[8], s13, 6)
    s13[10:] = s[9:]
    n13 = step_kernel_3d(s13, a, p)
    out = np.empty(12)
    out[:6] = n13[:6]
    quaternion_to_euler_into(n13, 6, out, 6)
    out[9:] = n13[10:]
    return out


@numba.njit(cache=True)
def _step(
    plant: int, s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    if plant == QUADROTOR_2D:
        return step_kernel(s, a, p)
    if plant == QUADROTOR_3D:
        return _quad3d_step(s, a, p)
    return pendulum_step_kernel(s, a, p)


@numba.njit(cache=True)
def _rollout(
    plant: int, s0: NDArray[np.float64], actions: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    horizon = actions.shape[0]
    states = np.empty((horizon + 1, s0.shape[0]))
    states[0] = s0
    for t in range(horizon):
        states[t + 1] = _step(plant, states[t], actions[t], p)
    return states


@numba.njit(cache=True)
def _linearize(
    plant: int,
    states: NDArray[np.float64],
    actions: NDArray[np.float64],
    p: NDArray[np.float64],
    rel: float,
    wrapped: NDArray[np.bool_],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    horizon = actions.shape[0]
    n_s = states.shape[1]
    n_a = actions.shape[1]
    jac_s = np.empty((horizon, n_s, n_s))
    jac_a = np.empty((horizon, n_s, n_a))
    x = np.empty(n_s + n_a)
    two_pi = 2.0 * np.pi
    for t in range(horizon):
        # central differences over the stacked (state, action) vector, one column at a time
        x[:n_s] = states[t]
        x[n_s:] = actions[t]
        for i in range(n_s + n_a):
            h = rel * max(1.0, abs(x[i]))
            keep = x[i]
            x[i] = keep + h
            fp = _step(plant, x[:n_s].copy(), x[n_s:].copy(), p)
            x[i] = keep - h
            fm = _step(plant, x[:n_s].copy(), x[n_s:].copy(), p)
            x[i] = keep
            jac = jac_s[t] if i < n_s else jac_a[t]
            col = i if i < n_s else i - n_s
            for r in range(n_s):
                d = fp[r] - fm[r]
                if wrapped[r]:
                    # an angle read back in [-pi, pi): the two successors may lie either side
                    # of the cut
                    d = (d + np.pi) % two_pi - np.pi
                jac[r, col] = d / (2.0 * h)
    return jac_s, jac_a


class _CompiledPlant:
    """Rollout and Jacobians of a compiled one-step map, for the frozen plant records below."""

    params: NDArray[np.float64]
    step: float
    #: The map (QUADROTOR_2D, QUADROTOR_3D or PENDULUM) and the state rows that are angles
    #: wrapped to [-pi, pi), whose differences are taken modulo 2 pi.
    _plant: ClassVar[int]
    _wrapped: ClassVar[tuple[int, ...]] = ()

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (T+1, n_s) from s0 (n_s,) under actions (T, n_a)."""
        return _rollout(
            self._plant,
            np.ascontiguousarray(s0, dtype=np.float64),
            np.ascontiguousarray(actions, dtype=np.float64),
            self.params,
        )

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Central-difference Jacobians (T, n_s, n_s) and (T, n_s, n_a); wrapped rows mod 2 pi."""
        states = np.ascontiguousarray(states, dtype=np.float64)
        wrapped = np.zeros(states.shape[1], dtype=np.bool_)
        wrapped[list(self._wrapped)] = True
        return _linearize(
            self._plant,
            states,
            np.ascontiguousarray(actions, dtype=np.float64),
            self.params,
            self.step,
            wrapped,
        )


@dataclass(frozen=True)
class QuadrotorPlant(_CompiledPlant):
    """The 2D quadrotor's one-step map, compiled.

    The map is :func:`flexhdp.envs.quadrotor2d_dynamics.step_kernel`, the one the env steps with.

    Parameters
    ----------
    params : ndarray, shape (17,)
        ``Quadrotor2DParams.as_array()`` (integrator and dt included).
    step : float
        Relative central-difference step for the Jacobians.
    """

    params: NDArray[np.float64]
    step: float = 1e-6
    n_states: int = 6
    n_actions: int = 2
    _plant: ClassVar[int] = QUADROTOR_2D


@dataclass(frozen=True)
class Quadrotor3DPlant(_CompiledPlant):
    """The 3D quadrotor's one-step map on the Euler 12-state, compiled.

    The state is the env's ``attitude="euler"`` observation (x, y, z, xdot, ydot, zdot, phi,
    theta, psi, p, q, r); each step converts the angles to the quaternion, takes
    :func:`flexhdp.envs.quadrotor3d_dynamics.step_kernel` (the map the env steps with) and
    converts back, exactly as ``Quadrotor3DEnv.transition`` does, less its checks and its clip
    to the action box (keep the actions in the box, as :func:`solve_open_loop` does). The
    Jacobians are compiled central differences (the module docstring says why); roll and yaw
    are read back in [-pi, pi], so their differences are wrapped.

    Parameters
    ----------
    params : ndarray, shape (22,)
        ``Quadrotor3DParams.as_array()`` (integrator and dt included).
    step : float
        Relative central-difference step for the Jacobians.
    """

    params: NDArray[np.float64]
    step: float = 1e-6
    n_states: int = 12
    n_actions: int = 4
    _plant: ClassVar[int] = QUADROTOR_3D
    _wrapped: ClassVar[tuple[int, ...]] = (6, 8)


@dataclass(frozen=True)
class PendulumPlant(_CompiledPlant):
    """The motor pendulum's one-step map, compiled, angle wrapped to [-pi, pi).

    The map is :func:`flexhdp.envs.pendulum.pendulum_step_kernel`, the one the env steps with
    (the env clips the voltage first; keep the actions in the box). Its angle differences are
    wrapped.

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
    _plant: ClassVar[int] = PENDULUM
    _wrapped: ClassVar[tuple[int, ...]] = (0,)
