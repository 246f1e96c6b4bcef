"""The hover task of the 3D AR.Drone 2.0 and its Gymnasium environment.

The 2D task of the paper (Helmer et al. 2018, Section V, Table 1: climb from 9 m to 10 m and hover)
in the full 3D model of the original implementation (:mod:`flexhdp.envs.quadrotor3d_dynamics`).
The reward extends Table 1 symmetrically; with y, roll and yaw at zero and a3 = a4 = 0 the task
is the 2D one. As for 2D, the dynamics, the reward, the observation and the termination test are
pure functions over frozen parameters; :class:`Quadrotor3DEnv` only holds the episode state.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from flexhdp._validation import check_bool, check_choice, check_int, check_vector
from flexhdp.envs._arguments import (
    check_render_mode,
    check_reset_options,
    raise_nonfinite,
    raise_shape,
    resolve_params,
)
from flexhdp.envs.attitude import euler_to_quaternion, quaternion_to_euler
from flexhdp.envs.quadrotor2d import PAPER_WA, PAPER_WS, SPEED_MAX, Z_MAX, Z_MIN
from flexhdp.envs.quadrotor3d_dynamics import (
    env_step_kernel,
    rotor_speeds_kernel,
    transition_kernel,
)
from flexhdp.envs.quadrotor3d_params import Quadrotor3DParams
from flexhdp.envs.rendering import RENDER_MODES, StateRendering
from flexhdp.envs.rendering3d import Hover3DScene
from flexhdp.envs.reward import QuadraticReward

__all__ = [
    "ACTION_NAMES",
    "ATTITUDES",
    "EulerStateReward",
    "Quadrotor3DEnv",
    "hover3d_scene",
    "is_out_of_bounds",
    "paper_reward_3d",
    "state_names",
]

ACTION_NAMES: tuple[str, ...] = ("a1", "a2", "a3", "a4")
#: The attitude in the state: Euler angles (12 states) or the original's quaternion (13).
ATTITUDES: tuple[str, ...] = ("euler", "quaternion")
_COMMON = ("x", "y", "z", "xdot", "ydot", "zdot")
#: phidot, thetadot, psidot are the body rates p, q, r, as the original labels them.
_RATES = ("phidot", "thetadot", "psidot")
_NAMES = {
    "euler": (*_COMMON, "phi", "theta", "psi", *_RATES),
    "quaternion": (*_COMMON, "q0", "q1", "q2", "q3", *_RATES),
}

#: Action Box: a1 as in 2D; pitch and roll as the 2D a2; yaw with the same range.
ACTION_LOW = (-1.0, -0.3, -0.3, -0.3)
ACTION_HIGH = (1.0, 0.3, 0.3, 0.3)

#: Weight of the yaw rate psidot (= r): that of the pitch and roll rates, so the rate term is
#: 0.15 |omega|^2, the same whichever body axis the vehicle turns about.
YAW_RATE_WEIGHT = PAPER_WS[5]
#: Weight of the yaw command a4: that of the pitch and roll commands a2 and a3.
YAW_ACTION_WEIGHT = PAPER_WA[1]
# Table 1 over the Euler 12-state: z, zdot and pitch as in 2D, roll as pitch, no weight on
# x, y (as Table 1 on x) or the heading psi; (x, y, z, xdot, ydot, zdot, phi, theta, psi, p, q, r).
PAPER_S_DESIRED_3D = (0.0, 0.0, -10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
PAPER_WS_3D = (
    0.0, 0.0, PAPER_WS[1], 0.0, 0.0, PAPER_WS[3],
    PAPER_WS[4], PAPER_WS[4], 0.0, PAPER_WS[5], PAPER_WS[5], YAW_RATE_WEIGHT,
)  # fmt: skip
PAPER_WA_3D = (PAPER_WA[0], PAPER_WA[1], PAPER_WA[1], YAW_ACTION_WEIGHT)
#: Default start-state noise, per Euler-state entry (the 2D defaults, extended symmetrically).
START_STD = (0.5, 0.5, 0.5, 0.2, 0.2, 0.2, 0.05, 0.05, 0.05, 0.1, 0.1, 0.1)


def state_names(attitude: str = "euler") -> tuple[str, ...]:
    """Names of the state variables for ``attitude`` "euler" (12) or "quaternion" (13)."""
    return _NAMES[check_choice(attitude, "attitude", "state_names", ATTITUDES)]


def _to_euler_state(s: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate([s[:6], quaternion_to_euler(s[6:10]), s[10:]])


def _to_quaternion_state(s: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate([s[:6], euler_to_quaternion(s[6:9]), s[9:]])


def is_out_of_bounds(s: ArrayLike) -> bool:
    """Termination test: z outside [-25, 0] m or a velocity component beyond 15 m/s."""
    s_arr = np.asarray(s, dtype=np.float64)
    z = float(s_arr[2])
    return bool(z < Z_MIN or z > Z_MAX or np.any(np.abs(s_arr[3:6]) > SPEED_MAX))


def paper_reward_3d() -> QuadraticReward:
    """Paper eq. 18 over the Euler 12-state and (a1..a4), Table 1 extended symmetrically."""
    return QuadraticReward(PAPER_S_DESIRED_3D, PAPER_WS_3D, PAPER_WA_3D)


def hover3d_scene(params: Quadrotor3DParams | None = None) -> Hover3DScene:
    """The three views of the hover task: the airframe of ``params`` (default the AR.Drone's)
    and the goal of the reward, with a track of its own."""
    p = Quadrotor3DParams() if params is None else params
    goal = (PAPER_S_DESIRED_3D[0], PAPER_S_DESIRED_3D[1], PAPER_S_DESIRED_3D[2])
    return Hover3DScene(arm_length=p.arm_length, rotor_radius=p.rotor_radius, goal=goal)


class EulerStateReward:
    """A reward on the Euler 12-state, evaluated on the quaternion 13-state.

    The hover reward weighs roll and pitch angles, which the quaternion does not hold; the state
    is converted (:func:`~flexhdp.envs.attitude.quaternion_to_euler`) and ``inner`` applied.
    The action gradient does not depend on the state and is ``inner``'s.
    """

    def __init__(self, inner: QuadraticReward) -> None:
        self.inner = inner

    def __call__(self, s: ArrayLike, a: ArrayLike) -> float:
        """rho(s, a) for the 13-state ``s`` and action ``a`` (4,)."""
        s_arr = np.asarray(s, dtype=np.float64)
        if s_arr.shape != (13,):
            raise_shape("EulerStateReward", s_arr, np.asarray(a), 13, 4)
        return self.inner(_to_euler_state(s_arr), a)

    def action_gradient(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """d rho / d a = -Wa a, shape (4,)."""
        return self.inner.action_gradient(np.zeros(12), a)

    def reward_unchecked(self, s: NDArray[np.float64], a: NDArray[np.float64]) -> float:
        """:meth:`__call__` for float64 arrays of shapes (13,) and (4,)."""
        return self.inner.reward_unchecked(_to_euler_state(s), a)

    def action_gradient_unchecked(
        self, s: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """:meth:`action_gradient` without checks."""
        return self.inner.action_gradient_unchecked(s, a)


# ------------------------------------------------------------------------------------------------
# Environment
# ------------------------------------------------------------------------------------------------
_ENV_OWNER = "Quadrotor3DEnv"
_ENV_ARGS = (
    "params",
    "attitude",
    "initial_state",
    "random_start",
    "start_std",
    "max_episode_steps",
)


class Quadrotor3DEnv(StateRendering, gym.Env[NDArray[np.float64], NDArray[np.float64]]):
    """Hover of the 3D Parrot AR.Drone 2.0 at 10 m: the original's full model.

    ## Description

    The quadrotor of :class:`~flexhdp.envs.quadrotor2d.Quadrotor2DEnv`, free in 3D: the model of
    the original ``QuadRotor3DPlant`` (amchelmer/FHDP) that the paper's 2D plant is confined
    from, with the quaternion attitude, four rotor speeds, momentum-theory thrust with the
    thrust-ratio law, rotor reaction torques, blade flapping, body drag and lift, and the
    fuselage yaw damping (derived term by term in :mod:`flexhdp.envs.quadrotor3d_dynamics`).
    North-east-down frame, z down (altitude is -z). The task is to climb from 9 m to 10 m and
    hover there.

    ## Action Space

    ``Box(low=[-1, -0.3, -0.3, -0.3], high=[1, 0.3, 0.3, 0.3], shape=(4,), dtype=float64)``:
    a1 collective, a2 pitch (front minus rear), a3 roll (left minus right), a4 yaw (side pair
    minus front/rear pair), each in units of kappa = 1477.453 RPM around omega_lo = 1922.547 RPM:

        omega = (omega_lo + kappa (a1 + a2 - a4), ... (a1 - a3 + a4), ... (a1 - a2 - a4),
                 ... (a1 + a3 + a4))    front, right, rear, left, each saturated to [0, 3400]

    (the original's inputs are u = (a1, a3, a2, a4)). (a1, a2) is the 2D action; a3 = a4 = 0 is
    the 2D plant's mixing. Actions outside the Box are clipped; a non-finite action raises.

    ## Observation Space

    The full state, ``Box(-f, f)`` of float64 with ``f = numpy.finfo(float64).max``:

    - ``attitude="euler"`` (default), 12 entries: x, y, z [m], xdot, ydot, zdot [m/s] (earth
      frame), phi, theta, psi [rad] (roll, pitch, yaw; 3-2-1 Euler angles, theta in [-pi/2,
      pi/2], phi and psi in [-pi, pi]), phidot, thetadot, psidot [rad/s].
    - ``attitude="quaternion"``, 13 entries: the original's state, with the unit quaternion
      q0, q1, q2, q3 (scalar first) in place of the Euler angles.

    phidot, thetadot and psidot are the *body* rates p, q, r (the original's labels); they
    equal the Euler-angle rates only near level attitude. The plant integrates the quaternion in
    both modes; in Euler mode the angles are converted to it before each step and back after.

    ## Rewards

    Paper eq. 18 on the Euler state before the transition and the executed action, Table 1
    extended symmetrically: ``s_desired`` hover at z = -10 m;
    ``Ws = diag(0, 0, 10, 0, 0, 0.449165, 7, 7, 0, 0.3, 0.3, 0.3)`` (roll as pitch, the yaw rate
    as the other body rates, no weight on x, y and the heading psi) and
    ``Wa = diag(3.551383, 4.983189, 4.983189, 4.983189)``. In the x-z plane this is the 2D
    reward; hovering at the start earns -5 per step.

    ## Starting State

    At rest 9 m up, level. ``random_start=True`` adds ``start_std * N(0, 1)`` to the Euler form
    of the start state (12 entries); ``reset(options={"state": s})`` starts from ``s`` (in the
    observation's form; a quaternion is normalised).

    ## Episode End

    Termination: z leaves [-25, 0] m, or a velocity component exceeds 15 m/s. Truncation: after
    ``max_episode_steps`` (150). ``info["rotor_speeds"]`` holds the executed rotor speeds [RPM].

    ## Rendering

    ``render_mode="rgb_array"``: ``render()`` returns a 450 x 600 x 3 uint8 three-view picture
    (:class:`~flexhdp.envs.rendering3d.Hover3DScene`): top (looking down), rear (looking north)
    and side (looking west, the 2D view) views with altitude (-z) up, each showing the airframe
    to scale at its attitude (front rotor red, rear blue), the goal, the ground and the track
    drawn since the last ``reset``, under a readout of the position, altitude and roll, pitch
    and yaw. ``"human"`` draws the same picture in a matplotlib window after every ``reset``
    and ``step``, at ``render_fps = 1 / dt`` (50 Hz); it needs a display and an interactive
    backend, and raises ``RuntimeError`` without one.

    ## Arguments

    ``params`` (Quadrotor3DParams) or any of its fields as keywords (``dt``, ``integrator``,
    ``blade_flapping``, ...), ``attitude``, ``initial_state``, ``random_start``, ``start_std``,
    ``max_episode_steps``, ``render_mode`` (None, "human" or "rgb_array"; default None). Unknown
    keywords raise ``TypeError``, non-physical values ``ValueError``.

    The environment implements :class:`flexhdp.envs.protocol.ModelBasedTask`.
    """

    # render_fps is the control rate; the constructor sets it from the plant's dt.
    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 50}  # noqa: RUF012

    action_names: tuple[str, ...] = ACTION_NAMES

    def __init__(
        self,
        params: Quadrotor3DParams | None = None,
        *,
        attitude: str = "euler",
        initial_state: ArrayLike | None = None,
        random_start: bool = False,
        start_std: ArrayLike = START_STD,
        max_episode_steps: int = 150,
        render_mode: str | None = None,
        **param_overrides: Any,
    ) -> None:
        owner = _ENV_OWNER
        params = resolve_params(params, param_overrides, owner, Quadrotor3DParams, _ENV_ARGS)
        mode = check_render_mode(render_mode, owner, RENDER_MODES)
        self.attitude = check_choice(attitude, "attitude", owner, ATTITUDES)
        self._euler = self.attitude == "euler"
        self.params: Quadrotor3DParams = params
        self.dt: float = params.dt
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / params.dt}
        self.state_names: tuple[str, ...] = _NAMES[self.attitude]
        self._n = len(self.state_names)
        # The quaternion has no single rate per entry; the Euler angles pair with p, q, r.
        positions = ("x", "y", "z", "phi", "theta", "psi")[: 6 if self._euler else 3]
        rates = ("xdot", "ydot", "zdot", *_RATES)[: len(positions)]
        self.rate_of: dict[str, str] = dict(zip(positions, rates, strict=True))
        euler_reward = paper_reward_3d()
        self.reward_function: QuadraticReward | EulerStateReward = (
            euler_reward if self._euler else EulerStateReward(euler_reward)
        )
        start = np.zeros(12)
        start[2] = -9.0
        if initial_state is None:
            initial_state = start if self._euler else _to_quaternion_state(start)
        self.initial_state = self._check_state(initial_state, "initial_state", owner)
        self.random_start = check_bool(random_start, "random_start", owner)
        self.start_std = check_vector(start_std, "start_std", owner, size=12, nonnegative=True)
        self.max_episode_steps = check_int(max_episode_steps, "max_episode_steps", owner, low=1)

        self.action_space = spaces.Box(
            low=np.array(ACTION_LOW), high=np.array(ACTION_HIGH), dtype=np.float64
        )
        big = np.finfo(np.float64).max
        self.observation_space = spaces.Box(low=-big, high=big, shape=(self._n,), dtype=np.float64)
        self._p = params.as_array()
        self._tp = np.concatenate([self._p, ACTION_LOW, ACTION_HIGH])
        self._tp.setflags(write=False)
        self._state: NDArray[np.float64] | None = None
        self._elapsed = 0
        scene = hover3d_scene(params)
        # The track is the picture's one memory: reset() clears it, so each episode draws its own.
        self._track = scene.track
        self._start_rendering(scene, mode)

    def _check_state(self, s: Any, param: str, owner: str) -> NDArray[np.float64]:
        arr = check_vector(s, param, owner, size=self._n)
        if self._euler:
            return arr
        norm = float(np.linalg.norm(arr[6:10]))
        if norm == 0.0:
            raise ValueError(
                f"The '{param}' parameter of {owner} must hold a quaternion of non-zero norm in "
                f"entries 6..9. Got {arr[6:10].tolist()} instead."
            )
        arr[6:10] /= norm
        return arr

    # -- ModelBasedTask -------------------------------------------------------------------------
    def _raise(self, status: int, s: NDArray[np.float64], a: NDArray[np.float64]) -> None:
        if status == 3:
            raise ValueError(
                f"The 'state' parameter of {_ENV_OWNER} must hold a quaternion of non-zero norm. "
                f"Got {s[6:10].tolist()} instead."
            )
        raise_nonfinite(_ENV_OWNER, status, s, a)

    def transition(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Pure next state for state ``s`` (12 or 13,) and action ``a`` (4,) clipped to the Box.

        Uses no random numbers and does not touch the episode state. Raises ``ValueError`` for a
        wrong shape, a non-finite entry or a zero quaternion.
        """
        s_arr = np.asarray(s, dtype=np.float64)
        a_arr = np.asarray(a, dtype=np.float64)
        if s_arr.shape != (self._n,) or a_arr.shape != (4,):
            raise_shape(_ENV_OWNER, s_arr, a_arr, self._n, 4)
        s_next, status = transition_kernel(s_arr, a_arr, self._tp, self._euler)
        if status:
            self._raise(status, s_arr, a_arr)
        return s_next

    def is_out_of_bounds(self, s: ArrayLike) -> bool:
        """Termination test: z outside [-25, 0] m, or a velocity component beyond 15 m/s."""
        return is_out_of_bounds(s)

    @property
    def transition_parameters(self) -> NDArray[np.float64]:
        """The packed parameters of
        :func:`~flexhdp.envs.quadrotor3d_dynamics.transition_kernel`
        (read-only), for compiled callers."""
        return self._tp

    # -- Gymnasium API --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Start an episode; ``options={"state": s}`` starts from ``s`` (the observation's form)."""
        where = "Quadrotor3DEnv.reset"
        opts = check_reset_options(options, where)
        super().reset(seed=seed)
        if "state" in opts:
            s0 = self._check_state(opts["state"], "options['state']", where)
        elif self.random_start:
            base = self.initial_state if self._euler else _to_euler_state(self.initial_state)
            noisy = base + self.start_std * self.np_random.standard_normal(12)
            s0 = noisy if self._euler else _to_quaternion_state(noisy)
        else:
            s0 = self.initial_state.copy()
        self._state = s0
        self._elapsed = 0
        info = {"rotor_speeds": rotor_speeds_kernel(np.zeros(4), self._p)}
        self._track.clear()
        if self.render_mode == "human":
            self.render()
        return s0.copy(), info

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        """Advance one control step with ``action`` clipped to the Box."""
        if self._state is None:
            raise gym.error.ResetNeeded("Call reset() before step().")
        s_t = self._state
        a_arr = np.asarray(action, dtype=np.float64)
        if a_arr.shape != (4,):
            raise_shape(_ENV_OWNER, s_t, a_arr, self._n, 4)
        s_tp1, a_exec, omega, status = env_step_kernel(s_t, a_arr, self._tp, self._euler)
        if status:
            self._raise(status, s_t, a_arr)
        r_tp1 = self.reward_function(s_t, a_exec)
        self._state = s_tp1
        self._elapsed += 1
        terminated = is_out_of_bounds(s_tp1)
        truncated = self._elapsed >= self.max_episode_steps
        if self.render_mode == "human":
            self.render()
        return s_tp1.copy(), r_tp1, terminated, truncated, {"rotor_speeds": omega}

    @property
    def state(self) -> NDArray[np.float64] | None:
        """Copy of the current state, or None before the first reset."""
        return None if self._state is None else self._state.copy()
