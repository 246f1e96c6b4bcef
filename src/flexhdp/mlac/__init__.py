"""Model-Learning Actor-Critic over LLR memories and the flexible curriculum (paper III-IV).

The exports are imported when first used, so that a module that needs only the data of the
agent's part (:mod:`flexhdp.mlac.decision`, which :mod:`flexhdp.results` reads) does not wait
for the compiled memories.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from flexhdp._lazy import lazy_exports

if TYPE_CHECKING:
    from flexhdp.mlac.agent import MLACAgent
    from flexhdp.mlac.auto_curriculum import AutoCurriculum
    from flexhdp.mlac.curriculum import Curriculum
    from flexhdp.mlac.curriculum_protocol import CurriculumProtocol, EpisodePlan
    from flexhdp.mlac.decision import Decision
    from flexhdp.mlac.settings import EpisodeSettings, MemorySettings
    from flexhdp.mlac.step import StepContext, TerminalStep
    from flexhdp.mlac.task import TaskSpec

_LAZY = {
    "AutoCurriculum": "auto_curriculum",
    "Curriculum": "curriculum",
    "CurriculumProtocol": "curriculum_protocol",
    "Decision": "decision",
    "EpisodePlan": "curriculum_protocol",
    "EpisodeSettings": "settings",
    "MLACAgent": "agent",
    "MemorySettings": "settings",
    "StepContext": "step",
    "TaskSpec": "task",
    "TerminalStep": "step",
}

__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)

__all__ = [
    "AutoCurriculum",
    "Curriculum",
    "CurriculumProtocol",
    "Decision",
    "EpisodePlan",
    "EpisodeSettings",
    "MLACAgent",
    "MemorySettings",
    "StepContext",
    "TaskSpec",
    "TerminalStep",
]
