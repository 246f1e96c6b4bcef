"""The agent's step as data: what :meth:`act` saw and chose, handed to :meth:`learn`.

:meth:`MLACAgent.act <flexhdp.mlac.agent.MLACAgent.act>` returns a :class:`StepContext`;
:meth:`MLACAgent.learn <flexhdp.mlac.agent.MLACAgent.learn>` takes it back with the executed
action and the next state. Nothing of the step is kept in the agent between the two calls, so a
step is the context plus the memories, and a context from another variable set is refused rather
than learned from. Every field is an array or a scalar (the actor's neighbours are an
:class:`~flexhdp.llr.LLRQuery`, a tuple of arrays), so that the whole step can be one compiled
function of the memories' arrays, the context and a generator's state.
"""

from __future__ import annotations

from typing import NamedTuple

from flexhdp._types import Array
from flexhdp.llr import LLRQuery
from flexhdp.mlac.variables import ActiveVariables

__all__ = ["StepContext", "TerminalStep"]


class StepContext(NamedTuple):
    """One step between :meth:`act` and :meth:`learn` (step 1 of the agent's numbered steps).

    Attributes
    ----------
    state : ndarray, shape (n_s,)
        s_t, the full environment state given to ``act``.
    action : ndarray, shape (n_a,)
        a_t, the full policy action (inactive actions 0): what ``act`` returns to be executed or
        perturbed by ``explore``.
    active_state : ndarray
        s_t over the active states, in the memories' order (the actor's and critic's key).
    active_action : ndarray
        a_t over the active actions: the actor's prediction, or the random initial action while
        the actor holds fewer than k samples.
    actor_query : LLRQuery
        The actor's query at s_t: its neighbours K_ac (updated by eq. 12 and reused by the new
        sample's insertion) and their distances.
    variables : ActiveVariables
        The index masks the context was made with (:mod:`flexhdp.mlac.variables`, arrays
        only); ``learn`` refuses a context made before a change of the variables.
    """

    state: Array
    action: Array
    active_state: Array
    active_action: Array
    actor_query: LLRQuery
    variables: ActiveVariables


class TerminalStep(NamedTuple):
    """The step from the out-of-bounds state that ends an episode (spec mlac_llr.md 4.13):
    the reward it counts, the policy action and the next state of the pure dynamics."""

    reward: float
    action: Array
    next_state: Array
