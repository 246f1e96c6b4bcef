"""Trained agents one can keep: save, load, continue, predict (docs/agent.md).

:mod:`~flexhdp.agents.file` is the saved-agent file (npz arrays and a JSON header, versioned,
no pickle), :mod:`~flexhdp.agents.checkpoint` saves and loads a trial's state in it.
"""

from flexhdp.agents.checkpoint import load_trial, save_trial
from flexhdp.agents.continuation import continue_trial
from flexhdp.agents.file import FORMAT_VERSION, AgentFileError
from flexhdp.agents.learner import MLAC

__all__ = [
    "FORMAT_VERSION",
    "MLAC",
    "AgentFileError",
    "continue_trial",
    "load_trial",
    "save_trial",
]
