"""Learning from the plant's mirror image (``agent.mirror_states``).

Some plants are the same under a reflection: the motor pendulum's dynamics and reward do not
change under (theta, thetadot, u) -> (-theta, -thetadot, -u). A policy for one half of its state
space is then a policy for the other, but the local memories learn each half only from the
states visited there. In particular, at rest near hanging the better swing-up goes the way
gravity pulls, so the best action changes sign at the bottom; an agent that learnt only one
side well swings up the same way from both and pays an extra swing from the other
(docs/generalisation.md measures it).

With ``mirror_states`` the agent learns, after each real step (and its imagined transitions),
also from the mirrored state s~ = M s_t: the named states negated, the periodic ones wrapped.
It is one imagined transition (:func:`flexhdp.mlac.imagination.imagined_step`): the actor's own
action at s~ (so the action's reflection is not needed), the plant model's prediction, the
critic's trace-free TD update and the actor's update through the model. As for imagined
transitions, and for the same reasons, nothing ages, the plant model learns nothing, no
generator is drawn from, and nothing is mirrored before the actor and the plant model each hold
k samples, nor while a hold freezes both the actor and the critic.

Nothing is mirrored either while no active state is one the reflection negates: the mirrored
state would then be s_t itself as the memories see it, and the "mirrored" transition a second
update from the same state. A flexible agent that gains the mirrored states later (the 2D
hover's pitch, in its second phase) mirrors from then on.
"""

from __future__ import annotations

import numpy as np

from flexhdp._types import Array
from flexhdp.config import AgentConfig
from flexhdp.mlac.imagination import Learner, can_imagine, imagined_step
from flexhdp.mlac.step import StepContext
from flexhdp.mlac.task import TaskSpec
from flexhdp.mlac.variables import ActiveVariables

__all__ = ["Mirror", "mirror_of"]


def mirror_of(config: AgentConfig, task: TaskSpec) -> Mirror | None:
    """The agent's mirror, or None when ``config.mirror_states`` is None or empty (the names
    are checked against the task's states with the other variables)."""
    names = config.mirror_states
    if not names:
        return None
    signs = np.array([-1.0 if n in names else 1.0 for n in task.state_names])
    return Mirror(signs)


class Mirror:
    """The reflection M of the full state, and the transition learned from at M s_t.

    Parameters
    ----------
    signs : ndarray (n_s,)
        -1 for each state the reflection negates, +1 for the others.
    """

    def __init__(self, signs: Array) -> None:
        self.signs = signs
        self._moves = False
        self._moves_of: ActiveVariables | None = None

    def moves(self, v: ActiveVariables) -> bool:
        """Whether the reflection negates an active state of ``v`` (else it is the identity on
        what the memories see). Recomputed only when the variables change."""
        if self._moves_of is not v:
            self._moves = bool(np.any(self.signs[v.s_idx] < 0.0))
            self._moves_of = v
        return self._moves

    def state(self, step: StepContext) -> tuple[Array, Array]:
        """The mirrored full state of ``step`` and its active part, the periodic states wrapped
        to the range the environment reports."""
        v = step.variables
        s_full = self.signs * step.state
        s = v.wrap(s_full[v.s_idx])
        s_full[v.s_idx] = s
        return s_full, s

    def run(self, agent: Learner, step: StepContext, learn_critic: bool) -> None:
        """Learn from the mirrored state of ``step`` as an imagined transition (module
        docstring); ``learn_critic`` is False while a hold freezes the critic."""
        learn_actor = agent._learn_actor
        learns = learn_critic or learn_actor
        if not (learns and self.moves(step.variables) and can_imagine(agent)):
            return
        s_full, s = self.state(step)
        imagined_step(agent, step.variables, s_full, s, learn_critic, learn_actor)
