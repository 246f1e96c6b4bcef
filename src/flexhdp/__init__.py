"""flexhdp: flexible model-based reinforcement learning.

Local Linear Regression function approximators that gain and lose variables while keeping their
experience, the Model-Learning Actor-Critic built from three of them, and the AR.Drone 2.0
hover task of Helmer, de Visser & van Kampen, *Flexible Heuristic Dynamic Programming for
Reinforcement Learning in Quadrotors* (AIAA 2018-2134), in 2D and 3D.

Importing the package registers the Gymnasium environments ``flexhdp/Quadrotor2D-v0``,
``flexhdp/Quadrotor3D-v0`` and ``flexhdp/MotorPendulum-v0``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import flexhdp.envs  # noqa: F401  (registers the environments with Gymnasium)
from flexhdp._lazy import lazy_exports
from flexhdp._version import __version__

if TYPE_CHECKING:
    from flexhdp.agents import MLAC
    from flexhdp.config import (
        AgentConfig,
        ExperimentConfig,
        apply_overrides,
        list_presets,
        load_config,
    )
    from flexhdp.envs import (
        MotorPendulumEnv,
        QuadraticReward,
        Quadrotor2DEnv,
        Quadrotor2DParams,
        Quadrotor3DEnv,
    )
    from flexhdp.experiment import run_study
    from flexhdp.llr import LLR, LLRQuery
    from flexhdp.mlac import Curriculum, MLACAgent, TaskSpec
    from flexhdp.results.trial_result import TrialResult
    from flexhdp.training import run_trial, train

#: The public names and the part each comes from, imported when first used, so that
#: ``import flexhdp`` and ``flexhdp --help`` do not wait for numba, scipy or the compiled plants.
_LAZY = {
    "MLAC": "agents",
    "AgentConfig": "config",
    "ExperimentConfig": "config",
    "apply_overrides": "config",
    "list_presets": "config",
    "load_config": "config",
    "MotorPendulumEnv": "envs",
    "QuadraticReward": "envs",
    "Quadrotor2DEnv": "envs",
    "Quadrotor2DParams": "envs",
    "Quadrotor3DEnv": "envs",
    "run_study": "experiment",
    "LLR": "llr",
    "LLRQuery": "llr",
    "Curriculum": "mlac",
    "MLACAgent": "mlac",
    "TaskSpec": "mlac",
    "TrialResult": "results.trial_result",
    "run_trial": "training",
    "train": "training",
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)


__all__ = [
    "LLR",
    "MLAC",
    "AgentConfig",
    "Curriculum",
    "ExperimentConfig",
    "LLRQuery",
    "MLACAgent",
    "MotorPendulumEnv",
    "QuadraticReward",
    "Quadrotor2DEnv",
    "Quadrotor2DParams",
    "Quadrotor3DEnv",
    "TaskSpec",
    "TrialResult",
    "__version__",
    "apply_overrides",
    "list_presets",
    "load_config",
    "run_study",
    "run_trial",
    "train",
]
