"""Model-Learning Actor-Critic over LLR memories and the flexible curriculum (paper III-IV)."""

from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum import Curriculum
from flexhdp.mlac.task import TaskSpec

__all__ = ["Curriculum", "MLACAgent", "TaskSpec"]
