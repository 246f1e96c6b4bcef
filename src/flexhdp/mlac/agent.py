"""The Model-Learning Actor-Critic with three LLR memories (paper Section III, eq. 4-14).

One control step, in the order of the original code (spec mlac_llr.md section 4):

1.  a_t = actor(s_t), random while the actor holds fewer than k samples; reset the ages of K_ac
    (:meth:`MLACAgent.act`, which returns the step's :class:`~flexhdp.mlac.step.StepContext`).
2.  (:meth:`MLACAgent.learn`, from the context) r_{t+1} = rho(s_t, a_t) and d rho / d a on the
    unperturbed policy action.
3.  The learning transition: s'_true = Plant(s_t, a_t) (counterfactual) or the executed one.
4.  V_t = critic(s_t); replacing traces z(p) = 1 on K_cr (set in 9); reset their ages.
5.  s_hat' = s_t + model(rates(s_t), a_t), G = d delta / d a (eq. 14); reset the ages of K_pm.
6.  V', dV/ds at s_hat'.
7.  delta = r_{t+1} + gamma V' - V_t (eq. 5), with V' at s_hat' (code) or at s'_true (paper text).
8.  Plant-model insertion iff ||s_hat' - s'_true||^2 > eps_pm or the model holds fewer than k.
9.  Critic: add [s_t | V_t]; if N_cr >= k_cr, v_p += alpha_cr delta z(p) (eq. 13).
10. Actor: g = d rho / d a + gamma G^T dV/ds' (eq. 4), from the memories before steps 8-9;
    a_p += alpha_ac g on K_ac (eq. 12); add [s_t | clip(a_t + alpha_ac g)].
11. (in :func:`flexhdp.training.train`) exploration every j-th step, then the plant transition.
12. Every sample ages by dt; traces decay by gamma lambda.

The configuration's switches (transition, td_target, update_order) are strategies chosen when
the agent is built (:mod:`flexhdp.mlac.transition`, :mod:`flexhdp.mlac.targets`); which
variables are active is data (:mod:`flexhdp.mlac.variables`), rebuilt only when the curriculum
changes the variable set (Section IV.A). What holds for an episode (hold, exploration) is one
:class:`~flexhdp.mlac.settings.EpisodeSettings` given to :meth:`MLACAgent.begin_episode`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from flexhdp._types import Array
from flexhdp._validation import check_generator, check_instance, describe, fail
from flexhdp.config import AgentConfig
from flexhdp.llr import LLR, LLRQuery
from flexhdp.mlac.equations import policy_gradient
from flexhdp.mlac.exploration import is_exploration_step, perturb, random_action
from flexhdp.mlac.global_model import PlantModel, plant_model
from flexhdp.mlac.imagination import imagination_of
from flexhdp.mlac.learning import (
    Prediction,
    insert_model_sample,
    learn_values,
    predict,
    update_actor,
)
from flexhdp.mlac.lookahead import lookahead_of
from flexhdp.mlac.memories import actor_memory, critic_memory
from flexhdp.mlac.mirror import mirror_of
from flexhdp.mlac.model_expansion import (
    expansion_way,
    gain_state,
    gain_variable,
    lose_state,
    lose_variable,
)
from flexhdp.mlac.settings import EpisodeSettings, MemorySettings
from flexhdp.mlac.step import StepContext, TerminalStep
from flexhdp.mlac.targets import gradient_terms, td_target
from flexhdp.mlac.task import TaskSpec, reward_functions
from flexhdp.mlac.transition import learning_transition, uses_counterfactual
from flexhdp.mlac.variables import (
    ActiveVariables,
    action_bounds,
    check_active,
    check_inactive,
    check_variables,
    model_states_of,
    scales,
)

__all__ = ["MLACAgent"]


class MLACAgent:
    """LLR-MLAC over a chosen subset of a task's state and action variables.

    Parameters
    ----------
    task : TaskSpec
        Names, rate roles, limits, reward and dynamics of the environment.
    config : AgentConfig
        Learning parameters and the memories' k, capacity and tolerance.
    states, actions : sequence of str
        The initially active state and action names, in the order the memories use.
    rng : numpy.random.Generator
        Source of the random initial actions and of the exploration perturbations.

    Attributes
    ----------
    actor : LLR
        Active states -> active actions, outputs saturated to the action limits.
    critic : LLR
        Active states -> V, with replacing eligibility traces over samples.
    model : LLR or GlobalPlantModel
        (model input states, active actions) -> increments of every active state. The model
        input states are the active rates (``config.model_inputs == "rates"``, Section III.C) or
        all active states (``"states"``). An LLR memory (the paper), or recursive least squares
        on features with ``[agent.global_model]`` (:mod:`flexhdp.mlac.global_model`).
    exploration_interval, exploration_fraction : int, float
        j: every j-th step is perturbed, by N(0, (fraction * limit)^2) (Section V.D); read-only,
        given for each episode by :meth:`begin_episode`.
    """

    def __init__(
        self,
        task: TaskSpec,
        config: AgentConfig,
        states: Sequence[str],
        actions: Sequence[str],
        rng: np.random.Generator,
    ) -> None:
        self.rng = check_generator(rng, "rng", "MLACAgent")
        self.task = task
        self.config = config
        self.gamma = config.gamma
        self.lambda_ = config.lambda_
        self.alpha_actor = config.alpha_actor
        self.alpha_critic = config.alpha_critic
        self.eps_pm = config.model.tolerance
        self.td_error = float("nan")  # delta of the last step (NaN while the critic is held)
        # The switches of the step, chosen once: the reward's fastest evaluation through its
        # protocol, the learning transition (step 3), the TD target (step 7), where the policy
        # gradient's terms come from (step 10) and what a hold freezes.
        self._rho, self._drho_da = reward_functions(task.reward_function)
        self._counterfactual = uses_counterfactual(config.transition, task)
        self._learning_transition = learning_transition(self._counterfactual, task, self._rho)
        self._v_next = td_target(config.td_target)
        self._gradient_terms = gradient_terms(config.update_order)
        self._lookahead = lookahead_of(config, task)
        self._hold_freezes_critic = config.hold_freezes == "actor_critic"
        self._settings = EpisodeSettings.of(config)
        self._learn_actor = True
        self._learn_critic = True
        states, actions = list(states), list(actions)
        check_variables(task, config, states, actions)
        self._states = states
        self._actions = actions
        self.actor = actor_memory(task, config, states, actions)
        self.critic = critic_memory(config, states)
        model_in = [*model_states_of(states, task, config), *actions]
        # the LLR memory of the paper, or the global model of [agent.global_model]
        self.model = plant_model(config, model_in, states)
        # [agent.imagination]: its own stream, spawned from rng only when the table is given
        self._imagination = self._imagining = imagination_of(config, task, self.rng)
        # agent.mirror_states: the mirrored state learned from after each real step
        self._mirror = mirror_of(config, task)
        self._reindex()

    # ----------------------------------------------------------------------------------------
    # variable sets

    @property
    def states(self) -> tuple[str, ...]:
        """Active state names, in the order of the actor and critic inputs."""
        return tuple(self._states)

    @property
    def actions(self) -> tuple[str, ...]:
        """Active action names, in the order of the actor outputs."""
        return tuple(self._actions)

    @property
    def state_indices(self) -> NDArray[np.int64]:
        """Indices of the active states in the environment's state vector."""
        return self._vars.s_idx

    @property
    def action_indices(self) -> NDArray[np.int64]:
        """Indices of the active actions in the environment's action vector."""
        return self._vars.a_idx

    @property
    def counterfactual(self) -> bool:
        """Whether the agent learns from the counterfactual transition Plant(s_t, a_t)."""
        return self._counterfactual

    def memories(self) -> dict[str, LLR | PlantModel]:
        """The three memories by name: ``{"actor": ..., "critic": ..., "model": ...}``."""
        return {"actor": self.actor, "critic": self.critic, "model": self.model}

    def _reindex(self) -> None:
        """Rebuild the index masks after a variable-set change."""
        self._vars = ActiveVariables.of(self.task, self.config, self._states, self._actions)

    # ----------------------------------------------------------------------------------------
    # structural changes (paper Section IV.A); the curriculum calls these between episodes

    def add_state(
        self,
        name: str,
        *,
        method: str = "clone",
        mean: float = 0.0,
        std: float = 1.0,
        n_clones: int = 3,
        empty_model: bool = True,
        model_expansion: str | None = None,
        rng: np.random.Generator,
    ) -> None:
        """Make state ``name`` active.

        The actor and critic gain the input by ``method`` (clone / gauss / zero with the new
        value ~ N(mean, std^2)); the plant model gains the increment of ``name`` as an output and,
        when ``name`` is a model input, the input itself. ``model_expansion`` ("empty",
        "neutral", "clone"; :mod:`flexhdp.mlac.model_expansion`) says what its samples do; None:
        emptied first with ``empty_model`` (Section IV.B), else the new input and output at 0.
        """
        check_inactive(name, self.task.state_names, self._states, "add_state")
        how = expansion_way(empty_model, model_expansion, "MLACAgent.add_state")
        scale = float(scales(self.config, [name])[0])
        for mem in (self.actor, self.critic):
            mem.add_input(
                name, scale=scale, method=method, mean=mean, std=std, n_clones=n_clones, rng=rng
            )
        spread = (mean, std, n_clones, rng)
        gain_state(self.model, self.config, self.task, self._states, name, how, scale, spread)
        self._states.append(name)
        self._reindex()

    def remove_state(self, name: str, *, empty_model: bool = True) -> None:
        """Make state ``name`` inactive: the memories lose its input (and output) dimension."""
        check_active(name, self._states, "remove_state")
        for mem in (self.actor, self.critic):
            mem.remove_input(name)
        lose_state(self.model, self.config, self.task, self._states, name, empty_model)
        self._states.remove(name)
        self._reindex()

    def add_action(
        self,
        name: str,
        *,
        method: str = "gauss",
        mean: float = 0.0,
        std: float = 1.0,
        n_clones: int = 3,
        empty_model: bool = True,
        model_expansion: str | None = None,
        rng: np.random.Generator,
    ) -> None:
        """Make action ``name`` active: a new actor output (zero or ~ N(mean, std^2)) and a new
        plant-model input, its samples kept or not by ``model_expansion`` as in
        :meth:`add_state` ("clone": ``n_clones`` copies with the input ~ N(mean, std^2))."""
        check_inactive(name, self.task.action_names, self._actions, "add_action")
        how = expansion_way(empty_model, model_expansion, "MLACAgent.add_action")
        bounds = action_bounds(self.task, [name])[0]
        self.actor.add_output(name, method=method, mean=mean, std=std, bounds=bounds, rng=rng)
        scale = float(scales(self.config, [name])[0])
        at = self.model.n_inputs  # last, after the actions already there
        gain_variable(self.model, name, how, scale, at, False, (mean, std, n_clones, rng))
        self._actions.append(name)
        self._reindex()

    def remove_action(self, name: str, *, empty_model: bool = True) -> None:
        """Make action ``name`` inactive (sent to the environment as 0 from now on)."""
        check_active(name, self._actions, "remove_action")
        self.actor.remove_output(name)
        lose_variable(self.model, name, empty_model, output=False)
        self._actions.remove(name)
        self._reindex()

    def purge(self, rng: np.random.Generator) -> None:
        """Purge all three memories: max age, then age-weighted removal to capacity (eq. 15)."""
        for mem in (self.actor, self.critic, self.model):
            mem.purge(rng, max_age=self.config.max_age)

    def begin_episode(self, settings: EpisodeSettings) -> None:
        """Start an episode with ``settings``, and clear the critic's eligibility traces (z_0 = 0,
        Algorithm 1 l.9).

        ``settings.hold`` holds the policy (after an expansion, Section IV.B) or releases it;
        what a hold freezes is ``config.hold_freezes``: "actor_critic" (the original code: no
        actor or critic queries that change anything, no inserts, increments, ageing or trace
        changes; only the plant model learns) or "actor" (the critic keeps learning). The
        exploration interval and fraction hold for :meth:`explore` until the next call, and
        ``settings.learning_scale`` scales the configuration's learning rates and the actor's
        step limit (``agent.learning_final_scale``'s annealing).
        """
        check_instance(settings, "settings", "MLACAgent.begin_episode", EpisodeSettings)
        self._settings = settings
        # x 1.0 is exact: without an annealing the rates are the configuration's to the bit
        self.alpha_actor = self.config.alpha_actor * settings.learning_scale
        self.alpha_critic = self.config.alpha_critic * settings.learning_scale
        self._learn_actor = not settings.hold
        self._learn_critic = not (settings.hold and self._hold_freezes_critic)
        imagine = settings.imagine and self._learn_critic
        self._imagining = self._imagination if imagine else None
        self.critic.clear_traces()

    @property
    def exploration_interval(self) -> int:
        """j of the episode in progress (before the first one: the configuration's)."""
        return self._settings.exploration_interval

    @property
    def exploration_fraction(self) -> float:
        """The exploration's fraction of the action limits in the episode in progress."""
        return self._settings.exploration_fraction

    def set_memories(self, settings: MemorySettings) -> None:
        """Set the k, capacities and tolerances ``settings`` names, in that order (a phase's
        step a); the plant model's tolerance is eps_pm of its insertion rule (step 8)."""
        check_instance(settings, "settings", "MLACAgent.set_memories", MemorySettings)
        memories = self.memories()
        for name, k in settings.k.items():
            memories[name].k = k
        for name, cap in settings.capacity.items():
            memories[name].capacity = cap
        for name, tol in settings.tolerance.items():
            if name == "model":
                self.eps_pm = tol
            else:
                memories[name].tolerance = tol

    # ----------------------------------------------------------------------------------------
    # the step

    def act(self, s_t: NDArray[np.float64]) -> StepContext:
        """Step 1: the policy action a_t = pi(s_t), with what :meth:`learn` needs of the step.

        The actor's saturated prediction, or a random action clip(N(center, (fraction *
        limit)^2)) while it holds fewer than k samples; the ages of the actor's neighbours
        reset unless the policy is held.

        Parameters
        ----------
        s_t : ndarray, shape (n_s,)
            Full environment state.

        Returns
        -------
        StepContext
            ``.action`` is the full action vector (inactive actions 0) to execute or perturb;
            the context goes to :meth:`learn` with the executed action and the next state.
        """
        v = self._vars
        s = s_t[v.s_idx]
        # the ages of the neighbours reset (when the actor learns) in the query's kernel call
        q_ac = self.actor.query_unchecked(s, self._learn_actor)
        if len(self.actor) < self.actor.k:
            a = random_action(v.a_center, v.sigma_init, v.a_low, v.a_high, self.rng)
        else:
            a = q_ac.value
        return StepContext(s_t, v.full_action(a), s, a, q_ac, v)

    def explore(
        self, a_t: NDArray[np.float64], t: int, rng: np.random.Generator | None = None
    ) -> NDArray[np.float64]:
        """The action sent to the plant at step ``t``: a_t perturbed iff t > 0 and t mod j == 0.

        Perturbs the active actions by N(0, (exploration_fraction * limit)^2), drawn from ``rng``
        (default: the agent's own), and clips them to the limits; returns ``a_t`` itself on the
        other steps.
        """
        settings = self._settings
        if not is_exploration_step(t, settings.exploration_interval):
            return a_t
        v = self._vars
        a_exec = a_t.copy()
        sigma = settings.exploration_fraction * v.a_half
        draw = self.rng if rng is None else rng
        a_exec[v.a_idx] = perturb(a_t[v.a_idx], sigma, v.a_low, v.a_high, draw)
        return a_exec

    def reward(self, s_t: NDArray[np.float64], a_t: NDArray[np.float64]) -> float:
        """rho(s_t, a_t) of the task over the full state and action."""
        return self._rho(s_t, a_t)

    def learn(
        self, step: StepContext, a_exec: NDArray[np.float64], s_tp1: NDArray[np.float64]
    ) -> float:
        """Steps 2-10 and 12 of the step that :meth:`act` began.

        Parameters
        ----------
        step : StepContext
            What :meth:`act` returned, since the variables last changed.
        a_exec : ndarray, shape (n_a,)
            The action sent to the environment (``step.action`` or its exploration
            perturbation; an ``a_exec`` equal to it is an unperturbed step).
        s_tp1 : ndarray, shape (n_s,)
            The next state the environment returned for ``a_exec``.

        Returns
        -------
        float
            r_{t+1} = rho(s_t, a_t) on the unperturbed policy action (the episode return is its
            sum over the visited steps).
        """
        v = self._vars
        if step.variables is not v:
            expected = "the context of this agent's act since its variables last changed"
            fail("step", "MLACAgent.learn", expected, describe(step.active_state))
        s_t, a_t = step.state, step.action
        # 2. the reward on the unperturbed, saturated policy action
        r_tp1 = self._rho(s_t, a_t)
        # 3. the learning transition (s_t, a_l, s'_true) and the reward r_l of a_l
        policy_action, s_next, r_l = self._learning_transition(s_t, a_t, a_exec, s_tp1, r_tp1)
        s_true = s_next[v.s_idx]
        # 5. the plant model's prediction (step 4 is the critic's, in _learn_values: each step
        #    reads and changes one memory, so the order across memories changes no number)
        pm = predict(self.model, v, step, a_exec, policy_action)
        if self._learn_critic:
            self._learn_values(step, pm, s_true, r_l, policy_action)
        else:
            # a hold that freezes the actor and the critic: only the plant model learns
            self.td_error = float("nan")
            insert_model_sample(self.model, v, pm, step.active_state, s_true, self.eps_pm)
        # 12. the plant model's ageing (the actor's and critic's in _learn_values)
        self.model.age(self.task.dt)
        if self._imagining is not None:  # Dyna: transitions imagined around s_t
            self._imagining.run(self, step)
        if self._mirror is not None:  # the plant's reflection of s_t
            self._mirror.run(self, step, self._learn_critic)
        return r_tp1

    def terminal_step(self, s_t: NDArray[np.float64]) -> TerminalStep:
        """The step from the out-of-bounds state ``s_t`` that ends an episode.

        The original code learns from the out-of-bounds state too and counts its reward before
        it ends the episode (spec mlac_llr.md 4.13). That step has no executed transition: its
        next state is the pure dynamics' ``task.transition(s_t, a_t)`` for the unperturbed
        policy action, learned from as an ordinary step (:meth:`act`, then :meth:`learn`).
        """
        transition = self.task.transition
        if transition is None:
            expected = "an environment with a pure transition(s, a) function (the task has none)"
            fail("s_t", "MLACAgent.terminal_step", expected, describe(s_t))
        step = self.act(s_t)
        s_end = transition(s_t, step.action)
        return TerminalStep(self.learn(step, step.action, s_end), step.action, s_end)

    def _learn_values(
        self, step: StepContext, pm: Prediction, s_true: Array, r_l: float, policy_action: bool
    ) -> None:
        """Steps 4 and 6-10, and the actor's and critic's part of 12, when the critic learns."""
        x_pm, q_pm, s_hat, _, _, s_hat_l = pm
        # 8. the plant model's sample (it reads and changes the model only, so before the critic)
        insert_model_sample(self.model, self._vars, pm, step.active_state, s_true, self.eps_pm)
        # 4, 6, 7, 9 and the critic's 12: one compiled call; V' where config.td_target says
        delta, dv_next = learn_values(
            self.critic,
            step.active_state,
            s_hat,
            self._v_next(s_hat_l, s_true, policy_action),
            r_l,
            self.gamma,
            self.alpha_critic,
            self.gamma * self.lambda_,
            self.task.dt,
        )
        self.td_error = delta
        # 10. the actor (eq. 4, 12), from the terms of config.update_order, and its ageing
        if self._learn_actor:
            self._update_actor(step, x_pm, q_pm, dv_next, self.task.dt)

    def _update_actor(
        self, step: StepContext, x_pm: Array, q_pm: LLRQuery, dv_next: Array, dt: float = 0.0
    ) -> None:
        """Step 10: the policy gradient through the learned model and reward (eq. 4), the
        neighbours' update (eq. 12) and the new sample [s_t | clip(a_t + alpha_ac g)], then the
        actor's ageing by ``dt`` (0: none, an imagined step); ``dv_next`` is dV/ds' at s_hat'."""
        v, s = self._vars, step.active_state
        g_model, g_value = self._gradient_terms(self.model, self.critic, v, s, x_pm, q_pm, dv_next)
        g_reward = self._drho_da(step.state, step.action)[v.a_idx]
        if self._lookahead is not None:
            first = (g_reward, g_model, v.next_state(s, q_pm.value))
            g_reward, g_value, g_model = self._lookahead.terms(
                self.model, self.critic, v, step.state, step.active_action, self._drho_da, first
            )
        update_actor(
            self.actor,
            step,
            g_reward,
            self.gamma,
            g_value,
            g_model,
            self.alpha_actor,
            self.actor_step_bound,
            dt,
        )

    @property
    def actor_step_bound(self) -> Array:
        """The bound of the actor's step per action in this episode (eq. 12's trust region):
        ``agent.actor_step_limit`` times the half range, scaled by the episode's learning scale
        (inf: unbounded)."""
        step_bound, scale = self._vars.step_bound, self._settings.learning_scale
        return step_bound if scale == 1.0 else step_bound * scale

    # ----------------------------------------------------------------------------------------
    # read-only evaluations (no ages or traces change), for inspection, tests and the greedy
    # evaluation

    def greedy_action(self, s_t: NDArray[np.float64]) -> NDArray[np.float64]:
        """The unperturbed policy pi(s_t) (full action vector) as :meth:`act`, changing nothing:
        no age reset, no random number (while the actor
        holds fewer than k samples, the centre of the action range: the mean of act's draw)."""
        v = self._vars
        if len(self.actor) < self.actor.k:
            return v.full_action(v.a_center)
        return v.full_action(self.actor.query_unchecked(s_t[v.s_idx]).value)

    @property
    def greedy_action_template(self) -> NDArray[np.float64]:
        """The full action vector :meth:`greedy_action` fills in: the actor's outputs at the
        active actions, every other action at its value here (a copy)."""
        return self._vars.zero_action.copy()

    def policy_gradient(
        self, s_t: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """g = d rho / d a + gamma (d V / d s')^T (d s_hat' / d a) at the active action ``a``.

        The gradient of eq. 4 at the full state ``s_t`` and the active actions ``a``; with
        ``agent.lookahead`` = H > 1, the H-step gradient the actor learns by
        (:mod:`flexhdp.mlac.lookahead`).
        """
        v = self._vars
        q_pm = self.model.query(v.model_input(s_t, a))
        s_hat = v.next_state(s_t[v.s_idx], q_pm.value)
        g_value = self.critic.query(s_hat).jacobian[0]
        g_reward = self._drho_da(s_t, v.full_action(a))[v.a_idx]
        g_model = q_pm.jacobian[:, v.n_model_states :]
        if self._lookahead is not None:
            first = (g_reward, g_model, s_hat)
            g_reward, g_value, g_model = self._lookahead.terms(
                self.model, self.critic, v, s_t, a, self._drho_da, first
            )
        return policy_gradient(g_reward, self.gamma, g_value, g_model)

    def predict_next(self, s_t: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        """Plant-model prediction s_hat' over the active states (full ``s_t``, active ``a``)."""
        v = self._vars
        return v.next_state(s_t[v.s_idx], self.model.query(v.model_input(s_t, a)).value)

    def value(self, s_t: NDArray[np.float64]) -> float:
        """The critic's V over the active states of the full state ``s_t``."""
        return float(self.critic.query(s_t[self._vars.s_idx]).value[0])
