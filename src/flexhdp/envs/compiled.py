"""flexhdp's own plants as compiled steps, for compiled callers that fly or train on them.

A compiled loop over a plant (the greedy flights of :mod:`flexhdp.held_out.compiled`, the training
episode of :mod:`flexhdp.mlac.episode_kernel`) needs what the env's Python ``step`` does, as
kernels: its transition (finiteness check, clipping to the Box, the control step), its
termination test and its truncation. :func:`compiled_plant` reads them off an env: which plant it
is (the 2D and the 3D quadrotor, the motor pendulum), its packed parameters, whether the 3D
quadrotor integrates Euler angles, and the step at which the episode is truncated. It returns
None for any other env, for a wrapper that may change what a step returns (only
``gymnasium.make``'s passive ones and its TimeLimit are seen through) and for a render mode, where
the caller keeps the env's own ``step``. :func:`plant_step` and :func:`out_of_bounds` are the
kernels themselves, the ones the envs' ``step`` calls, so a compiled caller gets the env's numbers
bit for bit.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit
from numpy.typing import NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.envs.pendulum import MotorPendulumEnv, pendulum_transition_kernel
from flexhdp.envs.quadrotor2d import SPEED_MAX, Z_MAX, Z_MIN, Quadrotor2DEnv
from flexhdp.envs.quadrotor2d_dynamics import transition_kernel
from flexhdp.envs.quadrotor3d import Quadrotor3DEnv
from flexhdp.envs.quadrotor3d_dynamics import transition_kernel as transition_kernel_3d

__all__ = ["CompiledPlant", "compiled_plant", "out_of_bounds", "plant_step"]

#: The wrappers a compiled step may see through unchanged (``gymnasium.make``'s; TimeLimit's
#: length is taken into account).
_PASSIVE_WRAPPERS = (OrderEnforcing, PassiveEnvChecker)

#: The plants with compiled steps, by the code of their kernels in :func:`plant_step`.
_QUADROTOR_2D, _QUADROTOR_3D, _PENDULUM = 0, 1, 2
_PLANTS: dict[type, int] = {
    Quadrotor2DEnv: _QUADROTOR_2D,
    Quadrotor3DEnv: _QUADROTOR_3D,
    MotorPendulumEnv: _PENDULUM,
}

#: ``(kind, packed parameters, Euler attitude, truncation step)``: what the kernels take.
CompiledPlant = tuple[int, NDArray[np.float64], bool, int]


@numba.njit(cache=True)
def out_of_bounds(kind: int, s: NDArray[np.float64]) -> bool:
    """The env's termination test, as its ``is_out_of_bounds`` (the 2D and the 3D quadrotor's
    hover bounds; the pendulum never terminates)."""
    if kind == _QUADROTOR_2D:
        z = s[1]
        return z < Z_MIN or z > Z_MAX or abs(s[2]) > SPEED_MAX or abs(s[3]) > SPEED_MAX
    if kind == _QUADROTOR_3D:
        z, fast = s[2], abs(s[3]) > SPEED_MAX or abs(s[4]) > SPEED_MAX or abs(s[5]) > SPEED_MAX
        return z < Z_MIN or z > Z_MAX or fast
    return False


@numba.njit(cache=True)
def plant_step(
    kind: int, s: NDArray[np.float64], a: NDArray[np.float64], tp: NDArray[np.float64], euler: bool
) -> NDArray[np.float64]:
    """The env's own transition kernel (checks, clipping, one control step); an empty array
    where it rejects the state or the action."""
    if kind == _QUADROTOR_2D:
        return transition_kernel(s, a, tp)
    if kind == _QUADROTOR_3D:
        s_next, status = transition_kernel_3d(s, a, tp, euler)
        return s_next if status == 0 else np.empty(0)
    s_next, _, status = pendulum_transition_kernel(s, a, tp)
    return s_next if status == 0 else np.empty(0)


def compiled_plant(env: gym.Env[Any, Any]) -> CompiledPlant | None:
    """``(kind, packed parameters, Euler attitude, truncation step)`` of a compiled step on
    ``env``; None for an env or a wrapper the kernels do not reproduce."""
    horizon = None
    while isinstance(env, gym.Wrapper):
        if isinstance(env, TimeLimit):
            horizon = env._max_episode_steps
        elif not isinstance(env, _PASSIVE_WRAPPERS):
            return None
        env = env.env
    kind = _PLANTS.get(type(env))
    if kind is None or env.render_mode is not None:
        return None
    own = int(env.max_episode_steps)  # type: ignore[attr-defined]
    euler = getattr(env, "attitude", None) == "euler"
    tp = env.transition_parameters  # type: ignore[attr-defined]
    return kind, tp, euler, own if horizon is None else min(own, int(horizon))
