"""Bayesian optimisation of the learning parameters (paper Section V.C).

A Gaussian process with the expected-improvement acquisition (from the ``bayes_opt`` package)
searches a declared :class:`SearchSpace` of configuration keys; each candidate is scored by
training a few trials on a fixed seed set (:class:`ObjectiveSpec`). Runs are resumable from
their history file, export the best parameters as a full preset, draw a convergence plot, and
can tune several agents under the same goal and budget (:func:`tune_fair`).
"""

from flexhdp.tuning.convergence import plot_convergence
from flexhdp.tuning.fair import AgentSetup, tune_fair
from flexhdp.tuning.history import EvaluationRecord, TuningHistory, TuningResult
from flexhdp.tuning.objective import EvaluationOutcome, ObjectiveSpec
from flexhdp.tuning.optimiser import WARPS
from flexhdp.tuning.settings import TuningSettings
from flexhdp.tuning.space import Parameter, SearchSpace
from flexhdp.tuning.space_files import default_space, list_default_spaces, load_space
from flexhdp.tuning.tuner import evaluation_seeds, tune, tune_config, tune_function

__all__ = [
    "WARPS",
    "AgentSetup",
    "EvaluationOutcome",
    "EvaluationRecord",
    "ObjectiveSpec",
    "Parameter",
    "SearchSpace",
    "TuningHistory",
    "TuningResult",
    "TuningSettings",
    "default_space",
    "evaluation_seeds",
    "list_default_spaces",
    "load_space",
    "plot_convergence",
    "tune",
    "tune_config",
    "tune_fair",
    "tune_function",
]
