"""Environments of flexhdp: the AR.Drone 2.0 hover task in 2D and 3D, Grondman's motor pendulum.

Importing this package registers ``flexhdp/Quadrotor2D-v0``, ``flexhdp/Quadrotor3D-v0`` and
``flexhdp/MotorPendulum-v0`` with Gymnasium (once; re-importing is harmless), with
``max_episode_steps`` 150, 150 and 100 as
Gymnasium's convention asks. The environments also truncate their episodes themselves, at
their ``max_episode_steps`` argument, so the ``TimeLimit`` wrapper that ``gymnasium.make`` adds
truncates at the same step. ``gymnasium.make(id, max_episode_steps=n)`` sets only the wrapper's
limit; :func:`make` hands ``n`` to the environment as well.
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Protocol

import gymnasium
from gymnasium.envs.registration import EnvSpec

from flexhdp._lazy import lazy_exports
from flexhdp._validation import fail, type_name

if TYPE_CHECKING:
    from flexhdp.envs.pendulum import MotorPendulumEnv, PendulumParams
    from flexhdp.envs.protocol import (
        ModelBasedTask,
        RewardFunction,
        StateGradientReward,
        TargetReward,
        UncheckedReward,
        UncheckedStateGradientReward,
    )
    from flexhdp.envs.quadrotor2d import Quadrotor2DEnv
    from flexhdp.envs.quadrotor2d_params import Quadrotor2DParams
    from flexhdp.envs.quadrotor3d import Quadrotor3DEnv
    from flexhdp.envs.quadrotor3d_params import Quadrotor3DParams
    from flexhdp.envs.reward import QuadraticReward

#: The environments and their parts, imported when first used: their modules compile the
#: plants with numba, which an ``import flexhdp`` (or ``flexhdp --help``) should not wait for.
_LAZY = {
    "MotorPendulumEnv": "pendulum",
    "PendulumParams": "pendulum",
    "ModelBasedTask": "protocol",
    "RewardFunction": "protocol",
    "StateGradientReward": "protocol",
    "TargetReward": "protocol",
    "UncheckedReward": "protocol",
    "UncheckedStateGradientReward": "protocol",
    "Quadrotor2DEnv": "quadrotor2d",
    "Quadrotor3DEnv": "quadrotor3d",
    "Quadrotor3DParams": "quadrotor3d_params",
    "Quadrotor2DParams": "quadrotor2d_params",
    "QuadraticReward": "reward",
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)


__all__ = [
    "MOTOR_PENDULUM_ID",
    "QUADROTOR2D_ID",
    "QUADROTOR3D_ID",
    "ModelBasedTask",
    "MotorPendulumEnv",
    "PendulumParams",
    "QuadraticReward",
    "Quadrotor2DEnv",
    "Quadrotor2DParams",
    "Quadrotor3DEnv",
    "Quadrotor3DParams",
    "RewardFunction",
    "StateGradientReward",
    "TargetReward",
    "UncheckedReward",
    "UncheckedStateGradientReward",
    "find_spec",
    "make",
    "make_from_config",
    "register_envs",
]

QUADROTOR2D_ID = "flexhdp/Quadrotor2D-v0"
QUADROTOR3D_ID = "flexhdp/Quadrotor3D-v0"
MOTOR_PENDULUM_ID = "flexhdp/MotorPendulum-v0"


#: Registered episode lengths: the environments' own ``max_episode_steps`` defaults.
_EPISODE_STEPS = {QUADROTOR2D_ID: 150, QUADROTOR3D_ID: 150, MOTOR_PENDULUM_ID: 100}


def register_envs() -> None:
    """Register flexhdp's environment ids with Gymnasium unless they already are."""
    entries = {
        QUADROTOR2D_ID: "flexhdp.envs.quadrotor2d:Quadrotor2DEnv",
        QUADROTOR3D_ID: "flexhdp.envs.quadrotor3d:Quadrotor3DEnv",
        MOTOR_PENDULUM_ID: "flexhdp.envs.pendulum:MotorPendulumEnv",
    }
    for env_id, entry_point in entries.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point=entry_point, max_episode_steps=_EPISODE_STEPS[env_id]
            )


def find_spec(env_id: Any, *, param: str = "env_id") -> EnvSpec:
    """The registered :class:`~gymnasium.envs.registration.EnvSpec` that ``gymnasium.make``
    would use for ``env_id`` (``"module:Name-v0"`` imports ``module`` first).

    Raises
    ------
    TypeError
        If ``env_id`` is not a str.
    ValueError
        If no environment is registered under ``env_id``; the message names ``param``, lists
        flexhdp's ids and the closest registered ones.
    """
    if not isinstance(env_id, str):
        raise TypeError(
            f"The '{param}' parameter must be a str, a registered Gymnasium environment id. "
            f"Got {env_id!r} ({type(env_id).__name__}) instead."
        )
    # "module:Name-v0" registers Name-v0 by importing module, as gymnasium.make does
    module, _, name = env_id.rpartition(":")
    try:
        if module:
            importlib.import_module(module)
        return gymnasium.spec(name)
    except (gymnasium.error.Error, ImportError) as exc:
        close = difflib.get_close_matches(env_id, list(gymnasium.registry), n=3, cutoff=0.7)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        detail = f" ({exc})" if isinstance(exc, ImportError) else ""
        raise ValueError(
            f"The '{param}' parameter must be a registered Gymnasium environment id: flexhdp's "
            f"are {QUADROTOR2D_ID!r}, {QUADROTOR3D_ID!r} and {MOTOR_PENDULUM_ID!r} "
            "('flexhdp/<Name>-v<N>'), "
            "Gymnasium's own such as 'Pendulum-v1', or 'module:Name-v0' for an environment "
            f"that importing 'module' registers. Got {env_id!r} instead{detail}.{hint}"
        ) from exc


def make(env_id: str, *, param: str = "env_id", **kwargs: Any) -> gymnasium.Env[Any, Any]:
    """``gymnasium.make(env_id, **kwargs)``, with ``max_episode_steps`` reaching flexhdp's envs.

    ``gymnasium.make`` keeps a ``max_episode_steps`` keyword for its ``TimeLimit`` wrapper and
    does not pass it to the environment. flexhdp's environments truncate their episodes
    themselves, so for their ids the value goes to both, and both truncate at the same step.
    Other ids are made exactly as ``gymnasium.make`` makes them.

    Raises
    ------
    ValueError
        If ``env_id`` is not registered (see :func:`find_spec`; the message names ``param``).
    """
    spec = find_spec(env_id, param=param)
    steps = kwargs.pop("max_episode_steps", None)
    if steps is None:
        return gymnasium.make(spec, **kwargs)
    if spec.namespace != "flexhdp":
        return gymnasium.make(spec, max_episode_steps=steps, **kwargs)
    # The environment checks the value (an int >= 1) before the wrapper is built.
    spec = dataclasses.replace(
        spec, max_episode_steps=steps, kwargs={**spec.kwargs, "max_episode_steps": steps}
    )
    return gymnasium.make(spec, **kwargs)


class EnvTable(Protocol):
    """A configuration's ``[env]`` table as :func:`make_from_config` reads it
    (:class:`flexhdp.config.EnvConfig`)."""

    @property
    def id(self) -> str: ...

    @property
    def kwargs(self) -> Mapping[str, Any]: ...


def make_from_config(env: EnvTable) -> gymnasium.Env[Any, Any]:
    """The env of a configuration's ``[env]`` table (``config.env``): :func:`make` of its id
    with its kwargs, without Gymnasium's env checker (the envs check themselves).

    The one place a configuration becomes an env: MLAC's trial, a baseline's, the held-out
    flights, the preflight checks and ``flexhdp fly`` all make theirs here.

    Raises
    ------
    TypeError
        If ``env`` is not an ``[env]`` table (``id`` and ``kwargs``).
    ValueError
        If ``env.id`` is not a registered environment id (the message names ``env.id``).
    """
    env_id, kwargs = getattr(env, "id", None), getattr(env, "kwargs", None)
    if not isinstance(env_id, str) or not isinstance(kwargs, Mapping):
        expected = "a configuration's [env] table (config.env, a flexhdp.config.EnvConfig)"
        fail("env", "make_from_config", expected, type_name(env), TypeError)
    return make(env_id, param="env.id", disable_env_checker=True, **kwargs)


register_envs()
