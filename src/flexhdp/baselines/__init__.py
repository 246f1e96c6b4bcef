"""Stable-Baselines3 baselines (SAC, TD3, PPO, A2C, DDPG) as trials of the experiment runner.

A configuration with a ``[baseline]`` table (:class:`flexhdp.config.BaselineConfig`) names an
SB3 algorithm and its hyperparameters instead of the MLAC agent. Its trial,
:func:`run_baseline_trial`, returns the same :class:`~flexhdp.results.TrialResult` as
:func:`flexhdp.training.run_trial`, from the same trial seed, on the same env, so a study may
hold both kinds of agent and its results files, report and ``compare`` treat them alike
(docs/baselines.md).

The package is the optional ``[baselines]`` extra (stable-baselines3 and torch); importing it
imports neither, so the study runner and the command line stay as light as before. They are
imported when a baseline is checked or trained.

* :mod:`~flexhdp.baselines.algorithms`: the algorithms by name, their hyperparameter check;
* :mod:`~flexhdp.baselines.wrappers`: the env as SB3 sees it (``RescaleAction``, float32);
* :mod:`~flexhdp.baselines.trial`: :func:`check_baseline`, :func:`train_baseline`,
  :func:`run_baseline_trial`.
"""

from flexhdp.baselines.algorithms import check_hyperparameters, hyperparameter_names
from flexhdp.baselines.trial import BaselineRun, check_baseline, run_baseline_trial, train_baseline
from flexhdp.baselines.wrappers import BaselineEnv, wrap_env

__all__ = [
    "BaselineEnv",
    "BaselineRun",
    "check_baseline",
    "check_hyperparameters",
    "hyperparameter_names",
    "run_baseline_trial",
    "train_baseline",
    "wrap_env",
]
