"""Motor-driven pendulum swing-up, the benchmark MLAC was first shown on (Grondman et al. 2012).

A DC motor with a small weight on its shaft swings it up from hanging down (spec mlac_llr.md §8):

    J thetaddot = m g l sin(theta) - (b + K^2 / R) thetadot + (K / R) u,

with theta = 0 upright, integrated by classical Runge-Kutta with 10 substeps over Ts = 0.03 s, the
angle wrapped to [-pi, pi) after each control step. The reward is quadratic in the wrapped angle,
the angular velocity and the voltage, on the state before the transition. The same parts as the
quadrotor's (a frozen parameter dataclass, pure compiled dynamics, a thin environment), in one
module, as each is a few lines here.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._validation import check_bool, check_int, check_real, check_vector
from flexhdp.envs._arguments import (
    as_finite,
    check_render_mode,
    check_reset_options,
    raise_nonfinite,
    raise_shape,
    resolve_params,
)
from flexhdp.envs.rendering import RENDER_MODES, PendulumScene, StateRendering
from flexhdp.envs.reward import QuadraticReward

__all__ = [
    "MotorPendulumEnv",
    "PendulumParams",
    "pendulum_derivative",
    "pendulum_derivative_kernel",
    "pendulum_reward",
    "pendulum_scene",
    "pendulum_step",
    "pendulum_step_kernel",
    "pendulum_transition_kernel",
    "wrap_angle",
]

STATE_NAMES: tuple[str, ...] = ("theta", "thetadot")
ACTION_NAMES: tuple[str, ...] = ("u",)

# Layout of PendulumParams.as_array().
P_J, P_MGL, P_DAMP, P_GAIN, P_DT, P_SUBSTEPS = 0, 1, 2, 3, 4, 5
N_PACKED = 6
# The environment appends the voltage limit for its transition kernel.
P_U_MAX = 6

_OWNER = "PendulumParams"


@dataclasses.dataclass(frozen=True)
class PendulumParams:
    """Parameters of Grondman's motor-driven pendulum (spec mlac_llr.md §8).

    Parameters
    ----------
    inertia : float, default 1.91e-4
        Moment of inertia J about the shaft [kg m^2].
    mass : float, default 0.055
        Pendulum mass m [kg].
    length : float, default 0.042
        Distance l from the shaft to the centre of mass [m].
    damping : float, default 3e-6
        Viscous friction b [N m s/rad].
    torque_constant : float, default 0.0536
        Motor torque constant K [N m/A].
    resistance : float, default 9.5
        Rotor resistance R [Ohm].
    gravity : float, default 9.81
        Gravitational acceleration g [m/s^2].
    dt : float, default 0.03
        Control step Ts [s].
    substeps : int, default 10
        Runge-Kutta substeps per control step.
    u_max : float, default 3.0
        Voltage limit [V]; the action Box is [-u_max, u_max].
    """

    inertia: float = 1.91e-4
    mass: float = 0.055
    length: float = 0.042
    damping: float = 3e-6
    torque_constant: float = 0.0536
    resistance: float = 9.5
    gravity: float = 9.81
    dt: float = 0.03
    substeps: int = 10
    u_max: float = 3.0

    def __post_init__(self) -> None:
        for name in ("inertia", "mass", "length", "torque_constant", "resistance", "dt", "u_max"):
            value = check_real(getattr(self, name), name, _OWNER, low=0.0, low_inclusive=False)
            object.__setattr__(self, name, value)
        for name in ("damping", "gravity"):
            object.__setattr__(self, name, check_real(getattr(self, name), name, _OWNER, low=0.0))
        object.__setattr__(self, "substeps", check_int(self.substeps, "substeps", _OWNER, low=1))

    @property
    def viscous_coefficient(self) -> float:
        """Total velocity damping b + K^2 / R [N m s/rad] (friction plus back-EMF)."""
        return self.damping + self.torque_constant**2 / self.resistance

    @functools.cached_property
    def _packed(self) -> NDArray[np.float64]:
        p = np.empty(N_PACKED, dtype=np.float64)
        p[P_J] = self.inertia
        p[P_MGL] = self.mass * self.gravity * self.length
        p[P_DAMP] = self.viscous_coefficient
        p[P_GAIN] = self.torque_constant / self.resistance
        p[P_DT] = self.dt
        p[P_SUBSTEPS] = float(self.substeps)
        p.setflags(write=False)
        return p

    def as_array(self) -> NDArray[np.float64]:
        """Packed parameters [J, m g l, b + K^2/R, K/R, dt, substeps], shape (6,), read-only."""
        return self._packed


# ------------------------------------------------------------------------------------------------
# Compiled kernels (no checks).
# ------------------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _thetaddot(theta: float, thetadot: float, u: float, p: NDArray[np.float64]) -> float:
    return (p[P_MGL] * math.sin(theta) - p[P_DAMP] * thetadot + p[P_GAIN] * u) / p[P_J]


@numba.njit(cache=True)
def _wrap(theta: float) -> float:
    # Python-style modulo keeps the result in [-pi, pi) for negative angles as well.
    w = (theta + math.pi) % (2.0 * math.pi) - math.pi
    return -math.pi if w >= math.pi else w


@numba.njit(cache=True)
def pendulum_derivative_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Compiled [thetadot, thetaddot], shape (2,), for state (2,), action (1,), params (6,)."""
    out = np.empty(2)
    out[0] = s[1]
    out[1] = _thetaddot(s[0], s[1], a[0], p)
    return out


@numba.njit(cache=True)
def _rk4_step(theta: float, omega: float, u: float, p: NDArray[np.float64]) -> tuple[float, float]:
    n = int(p[P_SUBSTEPS])
    h = p[P_DT] / n
    for _ in range(n):
        k1t = omega
        k1w = _thetaddot(theta, omega, u, p)
        k2t = omega + 0.5 * h * k1w
        k2w = _thetaddot(theta + 0.5 * h * k1t, k2t, u, p)
        k3t = omega + 0.5 * h * k2w
        k3w = _thetaddot(theta + 0.5 * h * k2t, k3t, u, p)
        k4t = omega + h * k3w
        k4w = _thetaddot(theta + h * k3t, k4t, u, p)
        theta += h * (k1t + 2.0 * (k2t + k3t) + k4t) / 6.0
        omega += h * (k1w + 2.0 * (k2w + k3w) + k4w) / 6.0
    return _wrap(theta), omega


@numba.njit(cache=True)
def pendulum_step_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Compiled next state (2,) after one control step, angle wrapped to [-pi, pi)."""
    theta, omega = _rk4_step(s[0], s[1], a[0], p)
    out = np.empty(2)
    out[0] = theta
    out[1] = omega
    return out


@numba.njit(cache=True)
def pendulum_transition_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], tp: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float, int]:
    """Compiled transition: finiteness check, clipping to [-u_max, u_max], one control step.

    ``tp`` is the packed parameters (6,) followed by u_max. Returns ``(s_next (2,), u_exec,
    status)`` with status 0 on success, 1 for a non-finite state, 2 for a non-finite action.
    """
    if not (math.isfinite(s[0]) and math.isfinite(s[1])):
        return np.empty(2), 0.0, 1
    if not math.isfinite(a[0]):
        return np.empty(2), 0.0, 2
    u_max = tp[P_U_MAX]
    u = min(max(a[0], -u_max), u_max)
    theta, omega = _rk4_step(s[0], s[1], u, tp)
    out = np.empty(2)
    out[0] = theta
    out[1] = omega
    return out, u, 0


# ------------------------------------------------------------------------------------------------
# Public pure functions.
# ------------------------------------------------------------------------------------------------
def wrap_angle(theta: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return float(_wrap(float(theta)))


def pendulum_derivative(s: ArrayLike, a: ArrayLike, params: PendulumParams) -> NDArray[np.float64]:
    """[thetadot, thetaddot] (rad/s, rad/s^2), shape (2,), for state (2,) and voltage (1,) [V]."""
    return pendulum_derivative_kernel(as_finite(s, "s", 2), as_finite(a, "a", 1), params.as_array())


def pendulum_step(s: ArrayLike, a: ArrayLike, params: PendulumParams) -> NDArray[np.float64]:
    """Next state (2,) after ``params.dt`` by RK4 with ``params.substeps`` substeps, wrapped.

    The voltage is not clipped here.
    """
    return pendulum_step_kernel(as_finite(s, "s", 2), as_finite(a, "a", 1), params.as_array())


def pendulum_reward() -> QuadraticReward:
    """r = -(theta^2 * 5 + thetadot^2 * 0.1 + u^2), written as -1/2 (e^T Ws e + u Wa u)."""
    return QuadraticReward((0.0, 0.0), (10.0, 0.2), (2.0,))


def pendulum_scene(params: PendulumParams | None = None) -> PendulumScene:
    """The front view of the pendulum of ``params`` (default Grondman's)."""
    return PendulumScene(length=(PendulumParams() if params is None else params).length)


# ------------------------------------------------------------------------------------------------
# Environment
# ------------------------------------------------------------------------------------------------
_ENV_OWNER = "MotorPendulumEnv"
_ENV_ARGS = ("params", "initial_state", "random_start", "start_spread", "max_episode_steps")


class MotorPendulumEnv(StateRendering, gym.Env[NDArray[np.float64], NDArray[np.float64]]):
    """Swing-up of an underactuated motor-driven pendulum (Grondman et al. 2012).

    ## Description

    A weight on the shaft of a DC motor hangs down; the motor is too weak to lift it directly
    (max torque K u_max / R = 0.017 N m < m g l = 0.023 N m), so the controller must swing it back
    and forth to bring it upright and hold it there. Dynamics::

        J thetaddot = m g l sin(theta) - (b + K^2/R) thetadot + (K/R) u

    integrated by RK4 with 10 substeps over the control step Ts = 0.03 s.

    ## Action Space

    ``Box(-3, 3, shape=(1,), dtype=float64)``, in volts as in the original benchmark (not
    normalised to [-1, 1]; Gymnasium's checker notes this and it is intended).

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0   | u: motor voltage | -3 | 3 | V |

    Actions outside the Box are clipped to it before they are executed; the reward and
    ``transition`` use the clipped action. A non-finite action raises ``ValueError``.

    ## Observation Space

    ``Box(low=[-pi, -f], high=[pi, f], shape=(2,), dtype=float64)`` with
    ``f = numpy.finfo(float64).max`` (thetadot is unbounded).

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0   | theta: angle from upright, wrapped to [-pi, pi) | rad |
    | 1   | thetadot: angular velocity | rad/s |

    ## Rewards

    ``r = -(5 theta_t^2 + 0.1 thetadot_t^2 + u_t^2)`` on the state *before* the transition and
    the executed (clipped) voltage; the best 3-s return from hanging down is about -749.

    ## Starting State

    Hanging down at rest, (pi, 0), stored wrapped as (-pi, 0); ``reset(options={"state": s})``
    starts from ``s`` (wrapped). With ``random_start=True`` each reset draws the start
    uniformly from ``initial_state +- start_spread`` (from ``self.np_random``); the default
    spread (pi, 0) is a swing-up from anywhere: any angle, at rest.

    ## Episode End

    - Termination: never (the state space is unbounded in thetadot, the angle wraps).
    - Truncation: after ``max_episode_steps`` steps (100, i.e. 3 s).

    ## Rendering

    ``render_mode="rgb_array"``: ``render()`` returns a 400 x 400 x 3 uint8 front view: the
    motor, the rod at its angle (counter-clockwise from the dashed upright) and the weight
    (:class:`~flexhdp.envs.rendering.PendulumScene`). ``"human"`` draws it in a matplotlib
    window after every ``reset`` and ``step``, at ``render_fps = 1 / dt`` (33.3 Hz); it needs a
    display and an interactive backend, and raises ``RuntimeError`` without one.

    ## Arguments

    ```python
    env = MotorPendulumEnv(substeps=20)
    ```

    ``gymnasium.make("flexhdp/MotorPendulum-v0", ...)`` takes the same keywords (importing
    :mod:`flexhdp.envs` registers the id).

    - ``params`` (PendulumParams, optional); any field of :class:`PendulumParams` as a keyword
      overrides it.
    - ``initial_state`` (array (2,), default ``(pi, 0)``).
    - ``random_start`` (bool, default False) and ``start_spread`` (array (2,) >= 0, default
      ``(pi, 0)``): a uniform start in ``initial_state +- start_spread``.
    - ``max_episode_steps`` (int, default 100).
    - ``render_mode`` (None, "human" or "rgb_array"; default None).

    The environment also implements :class:`flexhdp.envs.protocol.ModelBasedTask`.
    """

    # render_fps is the control rate; the constructor sets it from the plant's dt.
    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": list(RENDER_MODES),
        "render_fps": 1.0 / PendulumParams.dt,
    }

    state_names: tuple[str, ...] = STATE_NAMES
    action_names: tuple[str, ...] = ACTION_NAMES

    def __init__(
        self,
        params: PendulumParams | None = None,
        *,
        initial_state: ArrayLike = (math.pi, 0.0),
        random_start: bool = False,
        start_spread: ArrayLike = (math.pi, 0.0),
        max_episode_steps: int = 100,
        render_mode: str | None = None,
        **param_overrides: Any,
    ) -> None:
        owner = _ENV_OWNER
        params = resolve_params(params, param_overrides, owner, PendulumParams, _ENV_ARGS)
        mode = check_render_mode(render_mode, owner, RENDER_MODES)
        self.params: PendulumParams = params
        self.dt: float = params.dt
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / params.dt}
        self.rate_of: dict[str, str] = {"theta": "thetadot"}
        self.reward_function: QuadraticReward = pendulum_reward()
        s0 = check_vector(initial_state, "initial_state", owner, size=2)
        s0[0] = _wrap(s0[0])
        self.initial_state = s0
        self.random_start = check_bool(random_start, "random_start", owner)
        self.start_spread = check_vector(
            start_spread, "start_spread", owner, size=2, nonnegative=True
        )
        self.max_episode_steps = check_int(max_episode_steps, "max_episode_steps", owner, low=1)
        u_max = params.u_max
        self.action_space = spaces.Box(low=-u_max, high=u_max, shape=(1,), dtype=np.float64)
        big = np.finfo(np.float64).max  # thetadot is unbounded
        self.observation_space = spaces.Box(
            low=np.array([-math.pi, -big]), high=np.array([math.pi, big]), dtype=np.float64
        )
        self._p = params.as_array()
        self._tp = np.append(self._p, u_max)
        self._tp.setflags(write=False)
        self._state: NDArray[np.float64] | None = None
        self._elapsed = 0
        self._start_rendering(pendulum_scene(params), mode)

    # -- ModelBasedTask -------------------------------------------------------------------------
    def transition(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Pure next state (2,) for state ``s`` (2,) and voltage ``a`` (1,) clipped to the Box."""
        s_arr = np.asarray(s, dtype=np.float64)
        a_arr = np.asarray(a, dtype=np.float64)
        if s_arr.shape != (2,) or a_arr.shape != (1,):
            raise_shape(_ENV_OWNER, s_arr, a_arr, 2, 1)
        s_next, _, status = pendulum_transition_kernel(s_arr, a_arr, self._tp)
        if status:
            raise_nonfinite(_ENV_OWNER, status, s_arr, a_arr)
        return s_next

    def is_out_of_bounds(self, s: ArrayLike) -> bool:
        """Always False: the swing-up never terminates early."""
        return False

    @property
    def transition_parameters(self) -> NDArray[np.float64]:
        """The packed parameters of
        :func:`~flexhdp.envs.pendulum.pendulum_transition_kernel`
        (read-only), for compiled callers."""
        return self._tp

    # -- Gymnasium API --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Start an episode; ``options={"state": s}`` starts from ``s`` (2,).

        ``options`` must be None or a dict with no key but "state" (``TypeError``,
        ``ValueError`` otherwise).
        """
        opts = check_reset_options(options, "MotorPendulumEnv.reset")
        super().reset(seed=seed)
        if "state" in opts:
            s0 = check_vector(opts["state"], "options['state']", "MotorPendulumEnv.reset", size=2)
            s0[0] = _wrap(s0[0])
        elif self.random_start:
            s0 = self.initial_state + self.start_spread * self.np_random.uniform(-1.0, 1.0, 2)
            s0[0] = _wrap(s0[0])
        else:
            s0 = self.initial_state.copy()
        self._state = s0
        self._elapsed = 0
        if self.render_mode == "human":
            self.render()
        return s0.copy(), {}

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        """Advance one control step with the voltage clipped to [-u_max, u_max]."""
        if self._state is None:
            raise gym.error.ResetNeeded("Call reset() before step().")
        s_t = self._state
        a_arr = np.asarray(action, dtype=np.float64)
        if a_arr.shape != (1,):
            raise_shape(_ENV_OWNER, s_t, a_arr, 2, 1)
        s_tp1, u_exec, status = pendulum_transition_kernel(s_t, a_arr, self._tp)
        if status:
            raise_nonfinite(_ENV_OWNER, status, s_t, a_arr)
        r_tp1 = self.reward_function(s_t, (u_exec,))
        self._state = s_tp1
        self._elapsed += 1
        truncated = self._elapsed >= self.max_episode_steps
        if self.render_mode == "human":
            self.render()
        return s_tp1.copy(), r_tp1, False, truncated, {}

    @property
    def state(self) -> NDArray[np.float64] | None:
        """Copy of the current state (2,), or None before the first reset."""
        return None if self._state is None else self._state.copy()
