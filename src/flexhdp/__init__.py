"""flexhdp: flexible model-based reinforcement learning.

Local Linear Regression function approximators that gain and lose variables while keeping their
experience, the Model-Learning Actor-Critic built from three of them, and the 2D AR.Drone 2.0
hover task of Helmer, de Visser & van Kampen, *Flexible Heuristic Dynamic Programming for
Reinforcement Learning in Quadrotors* (AIAA 2018-2134).

Importing the package registers the Gymnasium environments ``flexhdp/Quadrotor2D-v0`` and
``flexhdp/MotorPendulum-v0``.
"""

from flexhdp._version import __version__
from flexhdp.agents import MLAC
from flexhdp.config import ExperimentConfig, apply_overrides, list_presets, load_config
from flexhdp.envs import (
    MotorPendulumEnv,
    QuadraticReward,
    Quadrotor2DEnv,
    QuadrotorParams,
)
from flexhdp.llr import LLR, LLRQuery
from flexhdp.mlac import Curriculum, MLACAgent, TaskSpec
from flexhdp.training import TrialResult, run_trial, train

__all__ = [
    "LLR",
    "MLAC",
    "Curriculum",
    "ExperimentConfig",
    "LLRQuery",
    "MLACAgent",
    "MotorPendulumEnv",
    "QuadraticReward",
    "Quadrotor2DEnv",
    "QuadrotorParams",
    "TaskSpec",
    "TrialResult",
    "__version__",
    "apply_overrides",
    "list_presets",
    "load_config",
    "run_trial",
    "train",
]
