"""Dyna-style imagined transitions through the learned plant model (``[agent.imagination]``).

After each real learning step the agent learns from ``per_step`` transitions it imagines around
the visited state (Sutton's Dyna; the model-based agent's natural advantage). Each one:

1. s~ = s_t + N(0, diag(spread w)^2) over the active states, w the keys' scales (the task has
   no state bounds to clip to; the inactive states keep s_t's values); then ``at_target`` more
   with the reward's target state s_desired in place of s_t;
2. a~ = the actor's policy action at s~, with no exploration;
3. s~' = s~ + model(s~, a~), the plant model's prediction (the same memory the real step uses);
4. r~ = rho(s~, a~);
5. the critic's TD update at s~ toward r~ + gamma V(s~') (eq. 5, 13) and the actor's update by the
   policy gradient through the model (eq. 4, 12), by the functions of the real step
   (:mod:`flexhdp.mlac.learning`, :mod:`flexhdp.mlac.equations`, :mod:`flexhdp.mlac.targets`) and
   with its insertion rules into the actor's and critic's memories.

What differs from a real step, and why:

- no eligibility traces: the critic's update is trace-free (the samples visited at s~ gain
  alpha_cr delta), so an imagined state neither enters nor decays the traces of the real
  trajectory;
- the plant model learns nothing: its samples are measured transitions, and an imagined one
  would be the model's own prediction fed back to it;
- no ages change: the queries reset no age and nothing ages, since an age counts the real time
  since a sample was last used on the trajectory (what the purge of eq. 15 weighs); a new
  imagined sample enters at age 0, as every new sample does;
- nothing is imagined until the actor and the plant model each hold k samples (there is no
  policy to follow, or no model to predict with, before that), nor while a hold freezes the
  critic; a hold that freezes the actor only leaves the critic's imagined updates;
- the imagined states are drawn from a generator of their own, spawned once from the agent's
  when the table is given, so that the real steps' draws, and every number of an agent without
  imagination, are what they were without it.

With the paper's plant model (an LLR memory), a quadratic reward and ``update_order = "code"``
(every flexhdp preset's) the transitions of a step run as one compiled call
(:mod:`flexhdp.mlac.imagination_kernel`), with the same numbers; any other agent runs
:func:`imagined_step` for each, through the memories' and the reward's methods.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from flexhdp._types import Array
from flexhdp._validation import describe, fail
from flexhdp.config import AgentConfig, ImaginationConfig
from flexhdp.envs.protocol import TargetReward
from flexhdp.llr import LLR, LLRQuery
from flexhdp.llr.records import VIEW_N_LIVE, MemoryView
from flexhdp.mlac.equations import td_error
from flexhdp.mlac.global_model import PlantModel
from flexhdp.mlac.imagination_kernel import (
    BAD_ACTOR_QUERY,
    BAD_CRITIC_QUERY,
    BAD_LOOKAHEAD,
    BAD_MODEL_QUERY,
    BAD_NEXT_VALUE,
    imagined_transitions,
)
from flexhdp.mlac.learning import predict, update_critic_without_traces
from flexhdp.mlac.lookahead import Lookahead
from flexhdp.mlac.step import StepContext
from flexhdp.mlac.step_kernels import BAD_INCREMENT, BAD_SAMPLE, STEP_DONE
from flexhdp.mlac.targets import TdTarget, value_at
from flexhdp.mlac.task import RewardFn, RewardWeights, TaskSpec, quadratic_weights
from flexhdp.mlac.variables import ActiveVariables, scales

__all__ = ["Imagination", "Learner", "can_imagine", "imagination_of"]


class Learner(Protocol):
    """What an imagined transition uses of the agent (:class:`~flexhdp.mlac.agent.MLACAgent`):
    its memories and parameters, and the functions its real step was built with."""

    @property
    def actor(self) -> LLR: ...
    @property
    def critic(self) -> LLR: ...
    @property
    def model(self) -> PlantModel: ...
    @property
    def gamma(self) -> float: ...
    @property
    def alpha_critic(self) -> float: ...
    @property
    def alpha_actor(self) -> float: ...
    @property
    def actor_step_bound(self) -> Array: ...
    @property
    def states(self) -> tuple[str, ...]: ...
    @property
    def _lookahead(self) -> Lookahead | None: ...
    @property
    def _learn_actor(self) -> bool: ...
    @property
    def _rho(self) -> RewardFn: ...
    @property
    def _v_next(self) -> TdTarget: ...
    def _update_actor(
        self, step: StepContext, x_pm: Array, q_pm: LLRQuery, dv_next: Array, dt: float = 0.0
    ) -> None: ...


def can_imagine(agent: Learner) -> bool:
    """Whether an imagined transition can be made: the actor (a policy to follow) and the plant
    model (a prediction) each hold k samples."""
    return len(agent.actor) >= agent.actor.k and len(agent.model) >= agent.model.k


def imagination_of(
    config: AgentConfig, task: TaskSpec, rng: np.random.Generator
) -> Imagination | None:
    """The agent's imagination, or None without ``[agent.imagination]`` or with per_step 0
    (then ``rng`` is not touched: no child stream is spawned)."""
    table = config.imagination
    if table is None or not table.active:
        return None
    for name in table.spread_by_state:
        if name not in task.state_names:
            expected = f"a table keyed by the environment's states ({', '.join(task.state_names)})"
            fail("spread_by_state", "[agent.imagination]", expected, name)
    # the compiled transitions need the LLR model, the quadratic reward's weights and the
    # gradient's terms from before the updates (after them, the terms would query the critic
    # between its update and the actor's, which the Python loop does through its methods)
    compiled = config.global_model is None and config.update_order == "code"
    weights = quadratic_weights(task.reward_function) if compiled else None
    return Imagination(table, config, rng.spawn(1)[0], _target(table, task), weights)


def _target(table: ImaginationConfig, task: TaskSpec) -> Array | None:
    """The full target state of ``at_target``'s draws (the reward's ``s_desired``), or None."""
    if not table.at_target:
        return None
    reward = task.reward_function
    target = reward.s_desired if isinstance(reward, TargetReward) else None
    if target is None or np.shape(target) != (len(task.state_names),):
        expected = (
            "0 or left out for a task whose reward has no s_desired over its states "
            f"({type(reward).__name__})"
        )
        fail("at_target", "[agent.imagination]", expected, table.at_target)
    return np.array(target, dtype=np.float64)


class Imagination:
    """The imagined transitions of one agent: its settings, its generator and the spreads.

    Parameters
    ----------
    table, config : ImaginationConfig, AgentConfig
        ``[agent.imagination]`` and the agent's configuration (its scales w).
    rng : numpy.random.Generator
        The imagined states' own stream.
    target : ndarray or None
        The full target state of ``at_target``'s draws.
    weights : tuple of arrays or None
        The quadratic reward's weights where the transitions run compiled
        (:mod:`flexhdp.mlac.imagination_kernel`); None: :func:`imagined_step` for each.

    Attributes
    ----------
    rng : numpy.random.Generator
        The imagined states' own stream (saved and restored with the agent).
    """

    def __init__(
        self,
        table: ImaginationConfig,
        config: AgentConfig,
        rng: np.random.Generator,
        target: Array | None = None,
        weights: RewardWeights | None = None,
    ) -> None:
        self.table = table
        self.rng = rng
        self._target = target
        self._weights = weights
        self._config = config
        self._learn_critic = table.learn != "actor"
        self._learn_actor = table.learn != "critic"
        self._sigma = np.empty(0)
        self._sigma_of: ActiveVariables | None = None

    def sigma(self, v: ActiveVariables, states: tuple[str, ...]) -> Array:
        """The standard deviation of s~ - s_t over the active ``states``: spread * w each."""
        if self._sigma_of is not v:  # rebuilt only when the variables change
            by_state = self.table.spread_by_state
            spread = np.array([by_state.get(n, self.table.spread) for n in states])
            self._sigma = spread * scales(self._config, states)
            self._sigma_of = v
        return self._sigma

    def run(self, agent: Learner, step: StepContext) -> None:
        """``per_step`` imagined transitions around the visited state of ``step``, then
        ``at_target`` around the target state."""
        if not can_imagine(agent):
            return
        v = step.variables
        sigma = self.sigma(v, agent.states)
        learn_actor = self._learn_actor and agent._learn_actor
        if self._weights is not None:
            learn = (self._learn_critic, learn_actor)
            imagine_compiled(agent, v, step.state, self._draws(step, sigma), learn, self._weights)
            return
        for _ in range(self.table.per_step):
            s = step.active_state + sigma * self.rng.standard_normal(sigma.shape[0])
            imagined_step(agent, v, step.state, s, self._learn_critic, learn_actor)
        if self._target is None:
            return
        centre = self._target[v.s_idx]
        for _ in range(self.table.at_target or 0):
            s = centre + sigma * self.rng.standard_normal(sigma.shape[0])
            imagined_step(agent, v, step.state, s, self._learn_critic, learn_actor)

    def _draws(self, step: StepContext, sigma: Array) -> Array:
        """Every imagined state of :meth:`run`, one row each, from the same draws in the same
        order as its loops make them (a Generator's normal draws do not depend on how many it
        is asked for at once): ``per_step`` around s_t, then ``at_target`` around the target."""
        per_step, target = self.table.per_step, self._target
        n_target = 0 if target is None else self.table.at_target or 0
        z = self.rng.standard_normal((per_step + n_target, sigma.shape[0]))
        states = step.active_state + sigma * z
        if target is not None and n_target:
            states[per_step:] = target[step.variables.s_idx] + sigma * z[per_step:]
        return states


def imagine_compiled(
    agent: Learner,
    v: ActiveVariables,
    s_t: Array,
    states: Array,
    learn: tuple[bool, bool],
    weights: RewardWeights,
) -> None:
    """The imagined transitions from the rows of ``states`` (active states; the others as in
    the full ``s_t``), in one compiled call (:func:`~flexhdp.mlac.imagination_kernel.
    imagined_transitions`) or, when a memory's arrays fill up, a few; ``learn``: whether the
    critic and whether the actor learn. The same numbers as :func:`imagined_step` for each row.
    """
    lookahead = agent._lookahead
    horizon = 1 if lookahead is None else lookahead.horizon
    indices = (
        (v.s_idx, v.a_idx, v.m_idx, _NO_PAIRS, _NO_PAIRS)
        if lookahead is None
        else lookahead.kernel_indices(v)
    )
    rates = (agent.gamma, agent.alpha_critic, agent.alpha_actor)
    model = agent.model
    assert isinstance(model, LLR)
    shared = (
        s_t,
        indices,
        v.next_state_arrays(),
        weights,
        rates,
        learn,
        horizon,
        agent.actor_step_bound,
    )
    start = 0
    while start < states.shape[0]:
        # a fresh view each call: it has a free slot, and settling may have rebuilt the index
        views = (agent.actor.kernel_view(), agent.critic.kernel_view(), model.kernel_view())
        start, status, actor_added, critic_added = imagined_transitions(
            views, states, start, shared
        )
        _settle(agent.actor, views[0], actor_added)
        _settle(agent.critic, views[1], critic_added)
        if status != STEP_DONE:
            _failed(status, states[start], horizon)


_NO_PAIRS = np.empty(0, np.int64)
#: What each failure of the compiled transitions says: the parameter, its owner and what it must
#: be.
_FAILURES = {
    BAD_ACTOR_QUERY: ("x", "LLR.query", "finite (the actor's query at an imagined state)"),
    BAD_MODEL_QUERY: ("x", "LLR.query", "finite (the plant model's query at an imagined state)"),
    BAD_NEXT_VALUE: ("x", "LLR.query", "finite (the critic's query at an imagined next state)"),
    BAD_CRITIC_QUERY: ("x", "LLR.query", "finite (the critic's query at an imagined state)"),
    BAD_SAMPLE: ("y", "LLR.add", "finite (an imagined transition's new sample)"),
    BAD_INCREMENT: ("delta", "LLR.update", "finite (an imagined transition's update)"),
}


def _settle(memory: LLR, view: MemoryView, added: int) -> None:
    # the samples a compiled call wrote at the memory's free slots
    if added:
        memory.settle(added, view[VIEW_N_LIVE])


def _failed(status: int, s: Array, horizon: int) -> None:
    if status == BAD_LOOKAHEAD:
        expected = f"finite at every step of the look-ahead of {horizon} (an imagined state's)"
        fail("x", "LLR.query", expected, describe(s))
    param, owner, expected = _FAILURES.get(
        status, ("step", "MLACAgent.learn", "the actor's query at the imagined state")
    )
    fail(param, owner, expected, describe(s))


def imagined_step(
    agent: Learner,
    v: ActiveVariables,
    s_t: Array,
    s: Array,
    learn_critic: bool,
    learn_actor: bool,
) -> None:
    """One imagined transition from the active state ``s`` (the other states as in the full
    ``s_t``; ``v`` the agent's variables): the module's steps 2-5."""
    s_full = s_t.copy()
    s_full[v.s_idx] = s
    q_ac = agent.actor.query_unchecked(s)  # no age reset
    a = q_ac.value
    a_full = v.full_action(a)
    ctx = StepContext(s_full, a_full, s, a, q_ac, v)
    x_pm, q_pm, s_hat, _, _, _ = predict(agent.model, v, ctx, a_full, True, reset_age=False)
    critic = agent.critic
    q_next = critic.query_unchecked(s_hat)
    if learn_critic:
        r = agent._rho(s_full, a_full)
        q_cr = critic.query_unchecked(s)
        # the TD target as configured; an imagined transition's "measured" next state is s~'
        v_next = value_at(critic, q_next, agent._v_next(s_hat, s_hat, True))
        delta = td_error(r, agent.gamma, v_next, q_cr.value[0])
        update_critic_without_traces(critic, s, q_cr, delta, agent.alpha_critic)
    if learn_actor:
        agent._update_actor(ctx, x_pm, q_pm, q_next.jacobian[0])
