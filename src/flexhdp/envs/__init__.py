"""Environments of flexhdp: the 2D AR.Drone 2.0 hover task and Grondman's motor pendulum.

Importing this package registers ``flexhdp/Quadrotor2D-v0`` and ``flexhdp/MotorPendulum-v0``
with Gymnasium (once; re-importing is harmless). Both environments truncate their episodes
themselves (150 and 100 steps), so no ``TimeLimit`` wrapper is registered.
"""

from __future__ import annotations

import gymnasium

from flexhdp.envs.pendulum import MotorPendulumEnv, PendulumParams
from flexhdp.envs.quadrotor2d import (
    Quadrotor2DEnv,
    QuadrotorParams,
    derivative,
    rotor_speeds,
    step,
)
from flexhdp.envs.reward import QuadraticReward
from flexhdp.envs.task import ModelBasedTask, RewardFunction

__all__ = [
    "MOTOR_PENDULUM_ID",
    "QUADROTOR2D_ID",
    "ModelBasedTask",
    "MotorPendulumEnv",
    "PendulumParams",
    "QuadraticReward",
    "Quadrotor2DEnv",
    "QuadrotorParams",
    "RewardFunction",
    "derivative",
    "register_envs",
    "rotor_speeds",
    "step",
]

QUADROTOR2D_ID = "flexhdp/Quadrotor2D-v0"
MOTOR_PENDULUM_ID = "flexhdp/MotorPendulum-v0"


def register_envs() -> None:
    """Register both environment ids with Gymnasium unless they already are."""
    entries = {
        QUADROTOR2D_ID: "flexhdp.envs.quadrotor2d:Quadrotor2DEnv",
        MOTOR_PENDULUM_ID: "flexhdp.envs.pendulum:MotorPendulumEnv",
    }
    for env_id, entry_point in entries.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)


register_envs()
