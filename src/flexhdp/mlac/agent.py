"""The Model-Learning Actor-Critic with three LLR memories (paper Section III, eq. 4-14).

One control step, in the order of the original code (spec mlac_llr.md section 4):

1.  a_t = actor(s_t), random while the actor holds fewer than k samples; reset the ages of K_ac.
2.  r_{t+1} = rho(s_t, a_t) and d rho / d a on the unperturbed policy action.
3.  The learning transition: s'_true = Plant(s_t, a_t) (counterfactual) or the executed one.
4.  V_t = critic(s_t); replacing traces z(p) = 1 on K_cr (set in 9); reset their ages.
5.  s_hat' = s_t + model(rates(s_t), a_t), G = d delta / d a (eq. 14); reset the ages of K_pm.
    The predicted increment is saturated to ``config.model_bounds`` (the original's state-bound
    quirk, off by default).
6.  V', dV/ds at s_hat'.
7.  delta = r_{t+1} + gamma V' - V_t (eq. 5), with V' at s_hat' (code) or at s'_true (paper text).
8.  Plant-model insertion iff ||s_hat' - s'_true||^2 > eps_pm or the model holds fewer than k.
9.  Critic: add [s_t | V_t]; if N_cr >= k_cr, v_p += alpha_cr delta z(p) (eq. 13).
10. Actor: g = d rho / d a + gamma G^T dV/ds' (eq. 4), from the memories as they stood before
    steps 8-9; a_p += alpha_ac g on K_ac (eq. 12); add [s_t | clip(a_t + alpha_ac g)].
11. (in :func:`flexhdp.training.train`) exploration every j-th step, then the plant transition.
12. Every sample ages by dt; traces decay by gamma lambda.

Which variables are active is data: index arrays into the environment's full state and action,
recomputed only when the curriculum changes the variable set (Section IV.A). Inactive actions are
sent to the environment as 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from flexhdp.config import AgentConfig
from flexhdp.envs.reward import QuadraticReward, quadratic_reward_kernel
from flexhdp.llr import LLR
from flexhdp.mlac import equations
from flexhdp.mlac.exploration import is_exploration_step, perturb, random_action
from flexhdp.mlac.task import TaskSpec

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
    model : LLR
        (model input states, active actions) -> increments of every active state. The model
        input states are the active rates (``config.model_inputs == "rates"``, Section III.C) or
        all active states (``"states"``).
    exploration_interval : int
        j: every j-th step is perturbed (Section V.D).
    """

    def __init__(
        self,
        task: TaskSpec,
        config: AgentConfig,
        states: Sequence[str],
        actions: Sequence[str],
        rng: np.random.Generator,
    ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(
                "The 'rng' parameter of MLACAgent must be a numpy.random.Generator. "
                f"Got {rng!r} instead."
            )
        self.task = task
        self.config = config
        self.rng = rng
        self.gamma = config.gamma
        self.lambda_ = config.lambda_
        self.alpha_actor = config.alpha_actor
        self.alpha_critic = config.alpha_critic
        self.eps_pm = config.model.tolerance
        self.exploration_interval = 2
        self._counterfactual = _use_counterfactual(config.transition, task)
        self._td_real = config.td_target == "real"
        self._paper_order = config.update_order == "paper"
        self._learn_actor = True
        self._learn_critic = True
        self._n_a_full = len(task.action_names)
        self._zero_action = np.zeros(self._n_a_full)
        if isinstance(task.reward_function, QuadraticReward):
            rw = task.reward_function
            self._rw: tuple[NDArray[np.float64], ...] | None = (rw.s_desired, rw.Ws, rw.Wa)
        else:
            self._rw = None
        states, actions = list(states), list(actions)
        for name in states:
            self._check_name(name, task.state_names, "states")
        for name in actions:
            self._check_name(name, task.action_names, "actions")
        for name in config.periodic:
            self._check_name(name, task.state_names, "agent.periodic")
        for name in config.model_bounds:
            self._check_name(name, task.state_names, "agent.model_bounds")
        self._states = states
        self._actions = actions
        self.actor = LLR(
            len(states),
            len(actions),
            k=config.actor.k,
            capacity=config.actor.capacity,
            scales=self._scales(states),
            tolerance=config.actor.tolerance,
            output_bounds=self._action_bounds(actions),
            ridge=config.ridge,
            input_names=tuple(states),
            output_names=tuple(actions),
        )
        self.critic = LLR(
            len(states),
            1,
            k=config.critic.k,
            capacity=config.critic.capacity,
            scales=self._scales(states),
            tolerance=config.critic.tolerance,
            output_bounds=np.array([config.critic_bounds], dtype=np.float64),
            ridge=config.ridge,
            input_names=tuple(states),
            output_names=("V",),
            traces=True,
        )
        model_in = [*self._model_states(states), *actions]
        self.model = LLR(
            len(model_in),
            len(states),
            k=config.model.k,
            capacity=config.model.capacity,
            scales=self._scales(model_in),
            tolerance=0.0,
            ridge=config.ridge,
            input_names=tuple(model_in),
            output_names=tuple(states),
        )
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
        return self._s_idx

    @property
    def action_indices(self) -> NDArray[np.int64]:
        """Indices of the active actions in the environment's action vector."""
        return self._a_idx

    @property
    def counterfactual(self) -> bool:
        """Whether the agent learns from the counterfactual transition Plant(s_t, a_t)."""
        return self._counterfactual

    def memories(self) -> dict[str, LLR]:
        """The three memories by name: ``{"actor": ..., "critic": ..., "model": ...}``."""
        return {"actor": self.actor, "critic": self.critic, "model": self.model}

    @staticmethod
    def _check_name(name: str, known: Sequence[str], what: str) -> None:
        if name not in known:
            raise ValueError(
                f"The '{what}' parameter of MLACAgent names {name!r}, which the environment "
                f"lacks (it has {', '.join(known)})."
            )

    def _check_inactive(
        self, name: str, known: Sequence[str], active: Sequence[str], kind: str
    ) -> None:
        self._check_name(name, known, "name")
        if name in active:
            raise ValueError(f"The {kind} {name!r} is already active.")

    @staticmethod
    def _check_active(name: str, active: Sequence[str], kind: str) -> None:
        if name not in active:
            raise ValueError(f"The {kind} {name!r} is not active (active: {active}).")

    def _scales(self, names: Sequence[str]) -> NDArray[np.float64]:
        missing = [n for n in names if n not in self.config.scales]
        if missing:
            raise ValueError(
                f"The 'agent.scales' parameter has no scale for {', '.join(missing)}; every active "
                "variable needs one."
            )
        return np.array([self.config.scales[n] for n in names], dtype=np.float64)

    def _action_bounds(self, actions: Sequence[str]) -> NDArray[np.float64]:
        idx = [self.task.action_names.index(n) for n in actions]
        return np.stack([self.task.action_low[idx], self.task.action_high[idx]], axis=1)

    def _model_states(self, states: Sequence[str]) -> list[str]:
        if self.config.model_inputs == "states":
            return list(states)
        return [n for n in states if n not in self.task.positions]

    def _reindex(self) -> None:
        """Recompute the index arrays and per-action constants after a variable-set change."""
        t = self.task
        self._s_idx = np.array([t.state_names.index(n) for n in self._states], dtype=np.int64)
        self._a_idx = np.array([t.action_names.index(n) for n in self._actions], dtype=np.int64)
        self._m_idx = np.array(
            [t.state_names.index(n) for n in self._model_states(self._states)], dtype=np.int64
        )
        self._n_m = self._m_idx.shape[0]
        low = t.action_low[self._a_idx]
        high = t.action_high[self._a_idx]
        half = 0.5 * (high - low)
        self._a_low, self._a_high = low, high
        self._a_center = 0.5 * (low + high)
        self._sigma_init = self.config.initial_action_fraction * half
        self._sigma_explore = self.config.exploration_fraction * half
        self._x_pm = np.empty(self._n_m + self._a_idx.shape[0])
        if self._rw is not None:
            self._wa_act = self._rw[2][self._a_idx]
        periodic = self.config.periodic
        self._p_idx = np.array(
            [i for i, n in enumerate(self._states) if n in periodic], dtype=np.int64
        )
        self._p_len = np.array([periodic[self._states[i]] for i in self._p_idx])
        self._p_low = np.array([-0.5 * periodic[self._states[i]] for i in self._p_idx])
        bounds = self.config.model_bounds
        inf = np.inf
        self._pm_bounded = any(n in bounds for n in self._states)
        self._pm_lo = np.array([bounds.get(n, (-inf, inf))[0] for n in self._states])
        self._pm_hi = np.array([bounds.get(n, (-inf, inf))[1] for n in self._states])

    def _increment(self, value: NDArray[np.float64]) -> NDArray[np.float64]:
        """The plant model's predicted increment, saturated to ``config.model_bounds``."""
        if self._pm_bounded:
            # np.minimum/np.maximum: np.clip costs several microseconds on tiny arrays
            return np.maximum(np.minimum(value, self._pm_hi), self._pm_lo)
        return value

    def _wrap_diff(self, d: NDArray[np.float64]) -> NDArray[np.float64]:
        """Differences of periodic states (angles) wrapped to [-period/2, period/2)."""
        if self._p_idx.shape[0]:
            i = self._p_idx
            d[i] = np.mod(d[i] - self._p_low, self._p_len) + self._p_low
        return d

    def _wrap(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Periodic states wrapped to [-period/2, period/2), the range the env reports."""
        return self._wrap_diff(s)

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
        rng: np.random.Generator,
    ) -> None:
        """Make state ``name`` active.

        The actor and critic gain the input by ``method`` (clone / gauss / zero with the new
        value ~ N(mean, std^2)); the plant model gains the increment of ``name`` as an output and,
        when ``name`` is a model input, the input itself. With ``empty_model`` the plant model is
        emptied first (Section IV.B); otherwise its samples get the new input and output at 0.
        """
        self._check_inactive(name, self.task.state_names, self._states, "state")
        scale = float(self._scales([name])[0])
        for mem in (self.actor, self.critic):
            mem.add_input(
                name, scale=scale, method=method, mean=mean, std=std, n_clones=n_clones, rng=rng
            )
        if empty_model:
            self.model.clear()
        if name in self._model_states([name]):
            self.model.add_input(name, scale=scale, method="zero", index=self._n_m)
        self.model.add_output(name, method="zero")
        self._states.append(name)
        self._reindex()

    def remove_state(self, name: str, *, empty_model: bool = True) -> None:
        """Make state ``name`` inactive: the memories lose its input (and output) dimension."""
        self._check_active(name, self._states, "state")
        for mem in (self.actor, self.critic):
            mem.remove_input(name)
        if empty_model:
            self.model.clear()
        if name in self.model.input_names:
            self.model.remove_input(name)
        self.model.remove_output(name)
        self._states.remove(name)
        self._reindex()

    def add_action(
        self,
        name: str,
        *,
        method: str = "gauss",
        mean: float = 0.0,
        std: float = 1.0,
        empty_model: bool = True,
        rng: np.random.Generator,
    ) -> None:
        """Make action ``name`` active: a new actor output (zero or ~ N(mean, std^2)) and a new
        plant-model input (the model is emptied first with ``empty_model``, Section IV.B)."""
        self._check_inactive(name, self.task.action_names, self._actions, "action")
        bounds = self._action_bounds([name])[0]
        self.actor.add_output(name, method=method, mean=mean, std=std, bounds=bounds, rng=rng)
        if empty_model:
            self.model.clear()
        scale = float(self._scales([name])[0])
        self.model.add_input(name, scale=scale, method="zero")
        self._actions.append(name)
        self._reindex()

    def remove_action(self, name: str, *, empty_model: bool = True) -> None:
        """Make action ``name`` inactive (sent to the environment as 0 from now on)."""
        self._check_active(name, self._actions, "action")
        self.actor.remove_output(name)
        if empty_model:
            self.model.clear()
        self.model.remove_input(name)
        self._actions.remove(name)
        self._reindex()

    def purge(self, rng: np.random.Generator) -> None:
        """Purge all three memories: max age, then age-weighted removal to capacity (eq. 15)."""
        for mem in (self.actor, self.critic, self.model):
            mem.purge(rng, max_age=self.config.max_age)

    def start_episode(self) -> None:
        """Clear the critic's eligibility traces (z_0 = 0, Algorithm 1 l.9)."""
        self.critic.clear_traces()

    def set_hold(self, hold: bool) -> None:
        """Hold the policy (after an expansion, Section IV.B) or release it.

        What a hold freezes is ``config.hold_freezes``: "actor_critic" (the original code: no
        actor or critic queries that change anything, no inserts, increments, ageing or trace
        changes; only the plant model learns) or "actor" (the critic keeps learning).
        """
        self._learn_actor = not hold
        self._learn_critic = not (hold and self.config.hold_freezes == "actor_critic")

    # ----------------------------------------------------------------------------------------
    # the step

    def act(self, s_t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Policy action a_t = pi(s_t) over the full action vector (inactive actions 0).

        Step 1 of the step: the actor's saturated prediction, or a random action
        clip(N(center, (fraction * limit)^2)) while it holds fewer than k samples. Remembers the
        neighbour set for :meth:`learn`, which must follow with the same ``s_t``.

        Parameters
        ----------
        s_t : ndarray, shape (n_s,)
            Full environment state.

        Returns
        -------
        ndarray, shape (n_a,)
            Full action vector.
        """
        s = s_t[self._s_idx]
        q_ac = self.actor.query_unchecked(s)
        if len(self.actor) < self.actor.k:
            a = random_action(self._a_center, self._sigma_init, self._a_low, self._a_high, self.rng)
        else:
            a = q_ac.value
        if self._learn_actor:
            self.actor.reset_age(q_ac.indices)
        self._s_act = s
        self._q_ac = q_ac
        self._a_act = a
        a_full = self._zero_action.copy()
        a_full[self._a_idx] = a
        return a_full

    def explore(self, a_t: NDArray[np.float64], t: int) -> NDArray[np.float64]:
        """The action sent to the plant at step ``t``: a_t perturbed iff t > 0 and t mod j == 0.

        Perturbs the active actions by N(0, (exploration_fraction * limit)^2) and clips them to
        the limits; returns ``a_t`` itself on the other steps.
        """
        if not is_exploration_step(t, self.exploration_interval):
            return a_t
        a_exec = a_t.copy()
        a_exec[self._a_idx] = perturb(
            a_t[self._a_idx], self._sigma_explore, self._a_low, self._a_high, self.rng
        )
        return a_exec

    def reward(self, s_t: NDArray[np.float64], a_t: NDArray[np.float64]) -> float:
        """rho(s_t, a_t) of the task over the full state and action."""
        if self._rw is not None:
            return float(quadratic_reward_kernel(s_t, a_t, *self._rw))
        return float(self.task.reward_function(s_t, a_t))

    def _reward_gradient(
        self, s_t: NDArray[np.float64], a_t: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        if self._rw is not None:
            return -self._wa_act * a_t[self._a_idx]
        grad = np.asarray(self.task.reward_function.action_gradient(s_t, a_t), dtype=np.float64)
        return grad[self._a_idx]

    def _model_input(self, s_t: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        x = self._x_pm.copy()
        x[: self._n_m] = s_t[self._m_idx]
        x[self._n_m :] = a
        return x

    def learn(
        self,
        s_t: NDArray[np.float64],
        a_t: NDArray[np.float64],
        a_exec: NDArray[np.float64],
        s_tp1: NDArray[np.float64],
    ) -> float:
        """Steps 2-10 and 12 of the step for the transition (s_t, a_t, a_exec, s_tp1).

        Parameters
        ----------
        s_t : ndarray, shape (n_s,)
            The state given to the preceding :meth:`act`.
        a_t : ndarray, shape (n_a,)
            The policy action :meth:`act` returned.
        a_exec : ndarray, shape (n_a,)
            The action sent to the environment (``a_t`` or its exploration perturbation).
        s_tp1 : ndarray, shape (n_s,)
            The next state the environment returned for ``a_exec``.

        Returns
        -------
        float
            r_{t+1} = rho(s_t, a_t) on the unperturbed policy action (the episode return is its
            sum over the visited steps).
        """
        s = self._s_act
        a = self._a_act
        q_ac = self._q_ac
        # 2. reward and its action gradient on the unperturbed, saturated policy action
        r_tp1 = self.reward(s_t, a_t)
        # explore() returns a_t itself on unperturbed steps; an equal copy is treated as
        # perturbed, which costs a recomputation but gives the same numbers
        perturbed = a_exec is not a_t
        # 3. the learning transition (s_t, a_l, s'_true)
        x_pm = self._model_input(s_t, a)
        if not perturbed:
            s_true_full, x_l, r_l = s_tp1, x_pm, r_tp1
        elif self._counterfactual:
            assert self.task.transition is not None
            s_true_full, x_l, r_l = self.task.transition(s_t, a_t), x_pm, r_tp1
        else:
            s_true_full, x_l = s_tp1, self._model_input(s_t, a_exec[self._a_idx])
            r_l = self.reward(s_t, a_exec)
        s_true = s_true_full[self._s_idx]
        learn_critic, learn_actor = self._learn_critic, self._learn_actor
        # 4. V(s_t); replacing traces and ages of K_cr
        if learn_critic:
            q_cr = self.critic.query_unchecked(s)
            v_t = q_cr.value[0]
            # the replacing traces z(p) = 1 of K_cr are set together with the new sample's in
            # step 9: no trace is read in between
            self.critic.reset_age(q_cr.indices)
        # 5. plant model at (s_t, a_t): s_hat' and d s_hat' / d a (eq. 14)
        q_pm = self.model.query_unchecked(x_pm)
        self.model.reset_age(q_pm.indices)
        s_hat = self._wrap(s + self._increment(q_pm.value))
        q_l = q_pm if x_l is x_pm else self.model.query_unchecked(x_l)
        s_hat_l = s_hat if x_l is x_pm else self._wrap(s + self._increment(q_l.value))
        # 6. critic at the predicted next state (no age reset)
        if learn_actor or learn_critic:
            q_next = self.critic.query_unchecked(s_hat)
        # 7. TD error (eq. 5)
        if learn_critic:
            if self._td_real:
                v_next = self.critic.query_unchecked(s_true).value[0]
            elif x_l is x_pm:
                v_next = q_next.value[0]
            else:
                v_next = self.critic.query_unchecked(s_hat_l).value[0]
            delta = equations.td_error(r_l, self.gamma, v_next, v_t)
        # 8. plant-model insertion by prediction error (spec 3.2)
        err = self._wrap_diff(s_hat_l - s_true)
        if len(self.model) < self.model.k or equations.squared_norm(err) > self.eps_pm:
            self.model.insert(x_l, self._wrap_diff(s_true - s), query=q_l)
        # 9. critic: add [s_t | V_t], then the trace-weighted TD update (eq. 13)
        if learn_critic:
            # q_cr.value is [v_t]: every query returns new arrays, so no later query changed it
            if self.critic.add(s, q_cr.value, query=q_cr):
                # the new sample is visited at s_t too: trace 1 (spec 4.9)
                n_nb = q_cr.indices.shape[0]
                visited = np.empty(n_nb + 1, dtype=np.int64)
                visited[:n_nb] = q_cr.indices
                visited[n_nb] = len(self.critic) - 1
            else:
                visited = q_cr.indices
            self.critic.set_traces(visited, 1.0)
            if len(self.critic) >= self.critic.k:
                self.critic.update_by_traces(self.alpha_critic * delta)
        # 10. actor: policy gradient through the learned model and reward (eq. 4, 12)
        if learn_actor:
            if self._paper_order:
                q_pm2 = self.model.query_unchecked(x_pm)
                g_model = q_pm2.jacobian[:, self._n_m :]
                s_hat2 = self._wrap(s + self._increment(q_pm2.value))
                g_value = self.critic.query_unchecked(s_hat2).jacobian[0]
            else:
                g_model = q_pm.jacobian[:, self._n_m :]
                g_value = q_next.jacobian[0]
            g = equations.policy_gradient(
                self._reward_gradient(s_t, a_t), self.gamma, g_value, g_model
            )
            step = self.alpha_actor * g
            self.actor.update(q_ac.indices, step)
            # the LLR clips stored outputs to the action limits: clip(a_t + alpha_ac g)
            self.actor.add(s, a + step, query=q_ac)
        # 12. ageing and trace decay
        dt = self.task.dt
        if learn_actor:
            self.actor.age(dt)
        if learn_critic:
            self.critic.age(dt)
            self.critic.decay_traces(self.gamma * self.lambda_)
        self.model.age(dt)
        return r_tp1

    def policy_gradient(
        self, s_t: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """g = d rho / d a + gamma (d V / d s')^T (d s_hat' / d a) at the active action ``a``.

        A read-only evaluation of the gradient of eq. 4 (no ages or traces change), for
        inspection and tests. ``s_t`` is the full state, ``a`` the active actions.
        """
        a_full = self._zero_action.copy()
        a_full[self._a_idx] = a
        q_pm = self.model.query(self._model_input(s_t, a))
        s_hat = self._wrap(s_t[self._s_idx] + self._increment(q_pm.value))
        g_value = self.critic.query(s_hat).jacobian[0]
        return equations.policy_gradient(
            self._reward_gradient(s_t, a_full), self.gamma, g_value, q_pm.jacobian[:, self._n_m :]
        )

    def predict_next(self, s_t: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        """Plant-model prediction s_hat' over the active states (full ``s_t``, active ``a``)."""
        delta = self._increment(self.model.query(self._model_input(s_t, a)).value)
        return self._wrap(s_t[self._s_idx] + delta)

    def value(self, s_t: NDArray[np.float64]) -> float:
        """The critic's V over the active states of the full state ``s_t``."""
        return float(self.critic.query(s_t[self._s_idx]).value[0])


def _use_counterfactual(mode: str, task: TaskSpec) -> bool:
    if mode == "executed":
        return False
    if task.transition is None:
        if mode == "counterfactual":
            raise ValueError(
                "The 'agent.transition' parameter is 'counterfactual', but the environment has no "
                "pure transition(s, a) function; use 'executed' or 'auto'."
            )
        return False
    return True
