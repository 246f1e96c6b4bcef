"""The hover task of the 2D AR.Drone 2.0 and its Gymnasium environment (Helmer et al. 2018, V).

The task: climb from 9 m to 10 m and hover there (paper Section V, Table 1). As in Gymnasium's
functional ``phys2d`` environments, the dynamics (:mod:`flexhdp.envs.quadrotor2d_dynamics`), the
reward, the observation and the termination test are separate pure functions over the frozen
:class:`~flexhdp.envs.quadrotor2d_params.Quadrotor2DParams`; :class:`Quadrotor2DEnv` only holds the
episode state.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from flexhdp._validation import check_bool, check_int, check_vector
from flexhdp.envs._arguments import (
    check_render_mode,
    check_reset_options,
    raise_nonfinite,
    raise_shape,
    resolve_params,
)
from flexhdp.envs.quadrotor2d_dynamics import (
    env_step_kernel,
    rotor_speeds_kernel,
    transition_kernel,
)
from flexhdp.envs.quadrotor2d_params import Quadrotor2DParams
from flexhdp.envs.rendering import RENDER_MODES, HoverScene, StateRendering
from flexhdp.envs.reward import QuadraticReward

__all__ = [
    "ACTION_NAMES",
    "STATE_NAMES",
    "Quadrotor2DEnv",
    "hover_scene",
    "is_out_of_bounds",
    "observation",
    "paper_reward",
]

STATE_NAMES: tuple[str, ...] = ("x", "z", "xdot", "zdot", "theta", "thetadot")
ACTION_NAMES: tuple[str, ...] = ("a1", "a2")


#: Termination bounds of the hover task (the original's state bounds).
Z_MIN, Z_MAX, SPEED_MAX = -25.0, 0.0, 15.0

#: Paper Table 1 reward (exact values of the original code), over STATE_NAMES and ACTION_NAMES.
PAPER_S_DESIRED = (0.0, -10.0, 0.0, 0.0, 0.0, 0.0)
PAPER_WS = (0.0, 10.0, 0.0, 0.449165, 7.0, 0.3)
PAPER_WA = (3.551383, 4.983189)
#: Action Box of the hover task (the original agent's limits).
ACTION_LOW = (-1.0, -0.3)
ACTION_HIGH = (1.0, 0.3)
#: Start state of the paper's episodes.
PAPER_START = (0.0, -9.0, 0.0, 0.0, 0.0, 0.0)


def observation(s: ArrayLike) -> NDArray[np.float64]:
    """Observation of the hover task: the full state, as a new float64 array of shape (6,)."""
    return np.array(s, dtype=np.float64)


def is_out_of_bounds(s: ArrayLike) -> bool:
    """Termination test of the hover task: z outside [-25, 0] m or |xdot| or |zdot| > 15 m/s."""
    s_arr = np.asarray(s, dtype=np.float64)
    z = float(s_arr[1])
    return bool(z < Z_MIN or z > Z_MAX or abs(s_arr[2]) > SPEED_MAX or abs(s_arr[3]) > SPEED_MAX)


def paper_reward() -> QuadraticReward:
    """The reward of paper eq. 18 with the Table 1 weights, towards hover at z = -10 m."""
    return QuadraticReward(PAPER_S_DESIRED, PAPER_WS, PAPER_WA)


def hover_scene(params: Quadrotor2DParams | None = None) -> HoverScene:
    """The side view of the hover task: the airframe of ``params`` (default the AR.Drone's)
    and the goal of the paper's reward."""
    p = Quadrotor2DParams() if params is None else params
    return HoverScene(
        arm_length=p.arm_length,
        rotor_radius=p.rotor_radius,
        goal_x=PAPER_S_DESIRED[0],
        goal_z=PAPER_S_DESIRED[1],
    )


# ------------------------------------------------------------------------------------------------
# Environment
# ------------------------------------------------------------------------------------------------
_ENV_OWNER = "Quadrotor2DEnv"
_ENV_ARGS = ("params", "initial_state", "random_start", "start_std", "max_episode_steps")


class Quadrotor2DEnv(StateRendering, gym.Env[NDArray[np.float64], NDArray[np.float64]]):
    """Hover of a 2D longitudinal Parrot AR.Drone 2.0 at 10 m (Helmer et al. 2018, Section V).

    ## Description

    A quadrotor in plus configuration moves in the vertical x-z plane of a north-east-down frame
    (z down, so altitude is -z). The front and rear rotors are driven differentially for pitch; all
    four share the collective command. Thrust follows momentum theory with an empirical
    thrust-ratio law; blade flapping, body drag and body lift act on the airframe (spec
    quadrotor_plant.md). The task is to climb from 9 m to 10 m and hover there.

    ## Action Space

    ``Box(low=[-1, -0.3], high=[1, 0.3], shape=(2,), dtype=float64)``. Rotor speeds [RPM] are
    ``omega_lo + kappa * (a1 +- a2)`` for the front/rear rotors and ``omega_lo + kappa * a1``
    for the side rotors, each saturated to [0, 3400]; omega_lo = 1922.547, kappa = 1477.453.

    | Num | Action | Min  | Max |
    |-----|--------|------|-----|
    | 0   | a1: collective rotor speed command | -1 | 1 |
    | 1   | a2: front-minus-rear speed command (pitch) | -0.3 | 0.3 |

    Actions outside the Box are clipped to it before they are executed; the reward and
    ``transition`` use the clipped action. A non-finite action raises ``ValueError``.

    ## Observation Space

    ``Box(-f, f, shape=(6,), dtype=float64)`` with ``f = numpy.finfo(float64).max`` (unbounded),
    the full state:

    | Num | Observation | Unit | Terminates outside |
    |-----|-------------|------|--------------------|
    | 0   | x: north position | m | - |
    | 1   | z: down position (altitude is -z) | m | [-25, 0] |
    | 2   | xdot: north velocity | m/s | [-15, 15] |
    | 3   | zdot: down velocity | m/s | [-15, 15] |
    | 4   | theta: pitch, nose-up positive (unwrapped, or in [-pi/2, pi/2] when folded) | rad | - |
    | 5   | thetadot: pitch rate | rad/s | - |

    ## Rewards

    Paper eq. 18: ``r = -1/2 (e^T Ws e + a^T Wa a)`` with ``e = s_desired - s_t`` on the state
    *before* the transition and the executed (clipped) action; ``s_desired = [0, -10, 0, 0, 0, 0]``,
    ``Ws = diag(0, 10, 0, 0.449165, 7, 0.3)``, ``Wa = diag(3.551383, 4.983189)`` (Table 1).
    Hovering at the start state earns -5 per step.

    ## Starting State

    ``[0, -9, 0, 0, 0, 0]`` (at rest, 9 m up). With ``random_start=True`` each reset adds
    ``start_std * N(0, 1)`` noise drawn from ``self.np_random``; ``reset(options={"state": s})``
    starts from a given state instead.

    ## Episode End

    - Termination: z leaves [-25, 0] m, or |xdot| > 15 m/s, or |zdot| > 15 m/s.
    - Truncation: after ``max_episode_steps`` steps (150, i.e. 3 s at 50 Hz).

    ``info["rotor_speeds"]`` holds the four rotor speeds [RPM] of the executed action
    (of the zero action after ``reset``).

    ## Rendering

    ``render_mode="rgb_array"``: ``render()`` returns a 450 x 600 x 3 uint8 side view of the
    x-z plane, altitude (-z) up: the airframe at its pitch (front rotor red), the goal and the
    ground (:class:`~flexhdp.envs.rendering.HoverScene`). ``"human"`` draws the same picture in
    a matplotlib window after every ``reset`` and ``step``, at ``render_fps = 1 / dt`` (50 Hz);
    it needs a display and an interactive backend, and raises ``RuntimeError`` without one.

    ## Arguments

    ```python
    env = Quadrotor2DEnv(integrator="rk4", blade_flapping=False)
    env = Quadrotor2DEnv(pitch="folded")  # the original's pitch fold
    ```

    ``gymnasium.make("flexhdp/Quadrotor2D-v0", ...)`` takes the same keywords (importing
    :mod:`flexhdp.envs` registers the id).

    - ``params`` (Quadrotor2DParams, optional): the plant; defaults to ``Quadrotor2DParams()``.
    - any field of :class:`Quadrotor2DParams` as a keyword (``dt``, ``integrator``, ``pitch``,
      ``blade_flapping``, ``mass``, ...), overriding ``params``.
    - ``initial_state`` (array (6,), default ``[0, -9, 0, 0, 0, 0]``).
    - ``random_start`` (bool, default False) and ``start_std`` (array (6,) >= 0, default
      ``[0.5, 0.5, 0.2, 0.2, 0.05, 0.1]``): Gaussian start-state noise.
    - ``max_episode_steps`` (int, default 150).
    - ``render_mode`` (None, "human" or "rgb_array"; default None).

    Unknown keywords raise ``TypeError``; non-physical values raise ``ValueError``.

    The environment also implements :class:`flexhdp.envs.protocol.ModelBasedTask`.
    """

    # render_fps is the control rate; the constructor sets it from the plant's dt.
    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 50}  # noqa: RUF012

    state_names: tuple[str, ...] = STATE_NAMES
    action_names: tuple[str, ...] = ACTION_NAMES

    def __init__(
        self,
        params: Quadrotor2DParams | None = None,
        *,
        initial_state: ArrayLike = PAPER_START,
        random_start: bool = False,
        start_std: ArrayLike = (0.5, 0.5, 0.2, 0.2, 0.05, 0.1),
        max_episode_steps: int = 150,
        render_mode: str | None = None,
        **param_overrides: Any,
    ) -> None:
        owner = _ENV_OWNER
        params = resolve_params(params, param_overrides, owner, Quadrotor2DParams, _ENV_ARGS)
        mode = check_render_mode(render_mode, owner, RENDER_MODES)
        self.params: Quadrotor2DParams = params
        self.dt: float = params.dt
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / params.dt}
        self.rate_of: dict[str, str] = {"x": "xdot", "z": "zdot", "theta": "thetadot"}
        self.reward_function: QuadraticReward = paper_reward()
        self.initial_state = check_vector(initial_state, "initial_state", owner, size=6)
        self.random_start = check_bool(random_start, "random_start", owner)
        self.start_std = check_vector(start_std, "start_std", owner, size=6, nonnegative=True)
        self.max_episode_steps = check_int(max_episode_steps, "max_episode_steps", owner, low=1)

        self.action_space = spaces.Box(
            low=np.array(ACTION_LOW), high=np.array(ACTION_HIGH), dtype=np.float64
        )
        # The state is unbounded (termination bounds are checked on it, not imposed), so the Box
        # spans all finite floats, as classic-control CartPole does for its velocities.
        big = np.finfo(np.float64).max
        self.observation_space = spaces.Box(low=-big, high=big, shape=(6,), dtype=np.float64)
        # Cached for the hot path: transition() is called twice per control step by the agent.
        self._p = params.as_array()
        self._tp = np.concatenate([self._p, ACTION_LOW, ACTION_HIGH])
        self._tp.setflags(write=False)
        self._state: NDArray[np.float64] | None = None
        self._elapsed = 0
        self._start_rendering(hover_scene(params), mode)

    # -- ModelBasedTask -------------------------------------------------------------------------
    def transition(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Pure next state for state ``s`` (6,) and action ``a`` (2,) clipped to the Box.

        Uses no random numbers and does not touch the episode state. Raises ``ValueError`` for a
        wrong shape or a non-finite entry.
        """
        s_arr = np.asarray(s, dtype=np.float64)
        a_arr = np.asarray(a, dtype=np.float64)
        if s_arr.shape != (6,) or a_arr.shape != (2,):
            raise_shape(_ENV_OWNER, s_arr, a_arr, 6, 2)
        s_next = transition_kernel(s_arr, a_arr, self._tp)
        if s_next.shape[0] == 0:
            raise_nonfinite(_ENV_OWNER, 1 if not np.all(np.isfinite(s_arr)) else 2, s_arr, a_arr)
        return s_next

    def is_out_of_bounds(self, s: ArrayLike) -> bool:
        """Termination test: z outside [-25, 0] m, or |xdot| or |zdot| > 15 m/s."""
        return is_out_of_bounds(s)

    @property
    def transition_parameters(self) -> NDArray[np.float64]:
        """The packed parameters of :func:`~flexhdp.envs.quadrotor2d_dynamics.transition_kernel`
        (plant parameters, then the action Box low and high; read-only), for compiled callers."""
        return self._tp

    # -- Gymnasium API --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Start an episode; ``options={"state": s}`` starts from ``s`` (6,).

        ``options`` must be None or a dict with no key but "state" (``TypeError``,
        ``ValueError`` otherwise).
        """
        opts = check_reset_options(options, "Quadrotor2DEnv.reset")
        super().reset(seed=seed)
        if "state" in opts:
            s0 = check_vector(opts["state"], "options['state']", "Quadrotor2DEnv.reset", size=6)
        elif self.random_start:
            s0 = self.initial_state + self.start_std * self.np_random.standard_normal(6)
        else:
            s0 = self.initial_state.copy()
        self._state = s0
        self._elapsed = 0
        info = {"rotor_speeds": rotor_speeds_kernel(np.zeros(2), self._p)}
        if self.render_mode == "human":
            self.render()
        return observation(s0), info

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        """Advance one control step with ``action`` clipped to the Box."""
        if self._state is None:
            raise gym.error.ResetNeeded("Call reset() before step().")
        s_t = self._state
        a_arr = np.asarray(action, dtype=np.float64)
        if a_arr.shape != (2,):
            raise_shape(_ENV_OWNER, s_t, a_arr, 6, 2)
        s_tp1, a_exec, omega, status = env_step_kernel(s_t, a_arr, self._tp)
        if status:
            raise_nonfinite(_ENV_OWNER, status, s_t, a_arr)
        r_tp1 = self.reward_function(s_t, a_exec)
        self._state = s_tp1
        self._elapsed += 1
        terminated = is_out_of_bounds(s_tp1)
        truncated = self._elapsed >= self.max_episode_steps
        info = {"rotor_speeds": omega}
        if self.render_mode == "human":
            self.render()
        return observation(s_tp1), r_tp1, terminated, truncated, info

    @property
    def state(self) -> NDArray[np.float64] | None:
        """Copy of the current state (6,), or None before the first reset."""
        return None if self._state is None else self._state.copy()
