"""Experiment configuration: frozen dataclasses, TOML presets, validation and overrides.

One :class:`ExperimentConfig` describes a whole study of one agent: the environment, the
learning parameters of the Model-Learning Actor-Critic (paper Section III, Tables 1-2), the
three LLR memories, the flexible curriculum (Section IV, Section V.C) and the run sizes; or,
instead of the agent and curriculum, a Stable-Baselines3 baseline (``[baseline]``,
docs/baselines.md). Presets live in ``flexhdp/presets/*.toml`` (``paper-sfa``, ``paper-ffa``,
``pendulum``, ``sac-default``, ...).

Episode numbers are 1-based everywhere in a configuration, as in the paper ("after 75 episodes
phase two starts" means ``start_episode = 76``).

The package holds the dataclasses, each checking its own values (:mod:`.schema` for the
environment and the agent, :mod:`.curriculum` for its scripted curriculum, :mod:`.baseline` for
a baseline, :mod:`.experiment` for the whole,
with the ranges declared in :mod:`._ranges`), the dict form (:mod:`.serialization`, built by
:mod:`._builder`), the presets and TOML loading (:mod:`.presets`) and dotted keys
(:mod:`.overrides`: :func:`apply_overrides` and :func:`lookup`).

Examples
--------
>>> from flexhdp.config import apply_overrides, load_config, lookup
>>> cfg = load_config("paper-ffa")
>>> cfg = apply_overrides(cfg, ["agent.alpha_actor=0.2", "trials=4"])
>>> cfg.trials
4
>>> lookup(cfg, "agent.alpha_actor")
0.2
"""

from flexhdp.config.auto_curriculum import ASSESSMENTS, AutoCurriculumConfig
from flexhdp.config.baseline import (
    ALGORITHMS,
    LIBRARIES,
    NOISE_KINDS,
    SBX_ALGORITHMS,
    ActionNoiseConfig,
    BaselineConfig,
)
from flexhdp.config.curriculum import CurriculumConfig, PhaseConfig, VariableChange
from flexhdp.config.evaluation import DISTRIBUTIONS, EvaluationConfig
from flexhdp.config.experiment import ExperimentConfig
from flexhdp.config.global_model import GLOBAL_BASES, GlobalModelConfig
from flexhdp.config.imagination import IMAGINATION_LEARNERS, ImaginationConfig
from flexhdp.config.overrides import apply_overrides, learner_table, lookup
from flexhdp.config.presets import list_presets, load_config
from flexhdp.config.schema import MEMORY_NAMES, AgentConfig, EnvConfig, MemoryConfig
from flexhdp.config.serialization import config_from_dict, config_to_dict

__all__ = [
    "ALGORITHMS",
    "ASSESSMENTS",
    "DISTRIBUTIONS",
    "GLOBAL_BASES",
    "IMAGINATION_LEARNERS",
    "LIBRARIES",
    "MEMORY_NAMES",
    "NOISE_KINDS",
    "SBX_ALGORITHMS",
    "ActionNoiseConfig",
    "AgentConfig",
    "AutoCurriculumConfig",
    "BaselineConfig",
    "CurriculumConfig",
    "EnvConfig",
    "EvaluationConfig",
    "ExperimentConfig",
    "GlobalModelConfig",
    "ImaginationConfig",
    "MemoryConfig",
    "PhaseConfig",
    "VariableChange",
    "apply_overrides",
    "config_from_dict",
    "config_to_dict",
    "learner_table",
    "list_presets",
    "load_config",
    "lookup",
]
