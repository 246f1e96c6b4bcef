"""Reference returns of a task: doing nothing, a PD controller and open-loop optimal control.

The paper judges its agents by the episode return (Section VI, Figures 6-7: SFA about -800,
FFA about -240 after 150 episodes) but gives no reference for what is attainable. This module
computes three references on the same plant, reward, start state and horizon as the training
episodes (paper Section V, eq. 18):

* **do nothing**: a = 0 at every step; on the quadrotor it hovers at the start altitude
  (z = -9 m, 1 m below the goal) and earns 150 x (-5) = -750.
* **PD**: the best proportional-derivative altitude controller on a small gain grid,
  a1 = clip(k_p (z - z_goal) + k_d zdot), a2 = 0 (a simple, sensible closed-loop baseline).
* **optimal**: the best open-loop action sequence a_0 .. a_{T-1} (T = 150, 300 variables on the
  quadrotor), maximising sum_t rho(s_t, a_t) subject to s_{t+1} = f(s_t, a_t) and the action
  box, solved with L-BFGS-B (``scipy.optimize.minimize``).

The plant is deterministic and the start state fixed, so the best open-loop sequence is as good
as the best closed-loop policy: no controller can earn more from this start state. L-BFGS-B
finds a local optimum; it is started from both the do-nothing and the PD action sequences and
the better end point is kept, so the reported optimum is at least as good as either. It is
therefore an *achieved* return; the true supremum can only be higher.

Gradient
--------
Finite differences over 300 variables would need 300 rollouts per gradient. Instead the
gradient is computed by the adjoint (discrete costate) recursion ::

    lambda_T = 0
    dJ/da_t  = d rho/d a_t + B_t^T lambda_{t+1}
    lambda_t = d rho/d s_t + A_t^T lambda_{t+1}

with A_t = d f/d s and B_t = d f/d a along the trajectory. For the quadrotor these Jacobians
come from central differences of the compiled one-step map (16 one-step evaluations per time
step, all in one numba kernel), so one gradient costs about as much as 17 rollouts; d rho/d s and
d rho/d a are exact for the quadratic reward of eq. 18.

The return of each reference is finally computed by stepping the Gymnasium environment itself
(the same ``env.step`` the agents see), so the numbers are directly comparable with the
learning curves.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from flexhdp.envs.quadrotor2d import step_kernel

__all__ = [
    "FunctionPlant",
    "LinearPlant",
    "OpenLoopSolution",
    "Plant",
    "QuadrotorPlant",
    "TaskBounds",
    "adjoint_gradient",
    "episode_return",
    "exploration_reference",
    "pd_actions",
    "solve_open_loop",
    "task_bounds",
]


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """L-BFGS-B works on vectors of 300 numbers; a threaded BLAS only adds overhead (about 5x
    slower on 2 busy cores), so BLAS runs on one thread while it optimises."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield


# --------------------------------------------------------------------------------------------
# plants
# --------------------------------------------------------------------------------------------
class Plant(Protocol):
    """A deterministic discrete-time plant s_{t+1} = f(s_t, a_t) with its Jacobians."""

    @property
    def n_states(self) -> int:
        """Number of state variables n_s."""
        ...

    @property
    def n_actions(self) -> int:
        """Number of action variables n_a."""
        ...

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States s_0 .. s_T, shape (T+1, n_s), for actions (T, n_a) from s0 (n_s,)."""
        ...

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """A_t = df/ds (T, n_s, n_s) and B_t = df/da (T, n_s, n_a) at (s_t, a_t), t < T."""
        ...


@dataclass(frozen=True)
class LinearPlant:
    """s_{t+1} = A s_t + B a_t, exact Jacobians (for tests with known answers).

    Parameters
    ----------
    A : ndarray, shape (n_s, n_s)
    B : ndarray, shape (n_s, n_a)
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])

    @property
    def n_actions(self) -> int:
        """Number of actions."""
        return int(self.B.shape[1])

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (T+1, n_s)."""
        states = np.empty((actions.shape[0] + 1, self.n_states))
        states[0] = s0
        for t in range(actions.shape[0]):
            states[t + 1] = self.A @ states[t] + self.B @ actions[t]
        return states

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Constant Jacobians repeated over the T steps."""
        horizon = actions.shape[0]
        return (
            np.broadcast_to(self.A, (horizon, *self.A.shape)).copy(),
            np.broadcast_to(self.B, (horizon, *self.B.shape)).copy(),
        )


@dataclass(frozen=True)
class FunctionPlant:
    """Any pure transition function, with Jacobians by central differences (slow, generic).

    Parameters
    ----------
    transition : callable
        ``transition(s (n_s,), a (n_a,)) -> s' (n_s,)``, e.g. ``env.unwrapped.transition``.
    n_states, n_actions : int
    step : float
        Relative finite-difference step.
    """

    transition: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]
    n_states: int
    n_actions: int
    step: float = 1e-6

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (T+1, n_s)."""
        states = np.empty((actions.shape[0] + 1, self.n_states))
        states[0] = s0
        for t in range(actions.shape[0]):
            states[t + 1] = self.transition(states[t], actions[t])
        return states

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Central-difference Jacobians."""
        horizon = actions.shape[0]
        jac_s = np.empty((horizon, self.n_states, self.n_states))
        jac_a = np.empty((horizon, self.n_states, self.n_actions))
        for t in range(horizon):
            s, a = states[t], actions[t]
            for i in range(self.n_states):
                h = self.step * max(1.0, abs(s[i]))
                sp, sm = s.copy(), s.copy()
                sp[i] += h
                sm[i] -= h
                jac_s[t, :, i] = (self.transition(sp, a) - self.transition(sm, a)) / (2 * h)
            for j in range(self.n_actions):
                h = self.step * max(1.0, abs(a[j]))
                ap, am = a.copy(), a.copy()
                ap[j] += h
                am[j] -= h
                jac_a[t, :, j] = (self.transition(s, ap) - self.transition(s, am)) / (2 * h)
        return jac_s, jac_a


@numba.njit(cache=True)
def _quad_rollout(
    s0: NDArray[np.float64], actions: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    horizon = actions.shape[0]
    states = np.empty((horizon + 1, s0.shape[0]))
    states[0] = s0
    for t in range(horizon):
        states[t + 1] = step_kernel(states[t], actions[t], p)
    return states


@numba.njit(cache=True)
def _quad_linearize(
    states: NDArray[np.float64], actions: NDArray[np.float64], p: NDArray[np.float64], rel: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    horizon = actions.shape[0]
    n_s = states.shape[1]
    n_a = actions.shape[1]
    jac_s = np.empty((horizon, n_s, n_s))
    jac_a = np.empty((horizon, n_s, n_a))
    x = np.empty(n_s + n_a)
    for t in range(horizon):
        # central differences over the stacked (state, action) vector, one column at a time
        x[:n_s] = states[t]
        x[n_s:] = actions[t]
        for i in range(n_s + n_a):
            h = rel * max(1.0, abs(x[i]))
            keep = x[i]
            x[i] = keep + h
            fp = step_kernel(x[:n_s].copy(), x[n_s:].copy(), p)
            x[i] = keep - h
            fm = step_kernel(x[:n_s].copy(), x[n_s:].copy(), p)
            x[i] = keep
            jac = jac_s[t] if i < n_s else jac_a[t]
            col = i if i < n_s else i - n_s
            for r in range(n_s):
                jac[r, col] = (fp[r] - fm[r]) / (2.0 * h)
    return jac_s, jac_a


@dataclass(frozen=True)
class QuadrotorPlant:
    """The 2D quadrotor's one-step map (:func:`flexhdp.envs.quadrotor2d.step_kernel`), compiled.

    Parameters
    ----------
    params : ndarray, shape (17,)
        ``QuadrotorParams.as_array()`` (integrator and dt included).
    step : float
        Relative central-difference step for the Jacobians.
    """

    params: NDArray[np.float64]
    step: float = 1e-6
    n_states: int = 6
    n_actions: int = 2

    def rollout(self, s0: NDArray[np.float64], actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (T+1, 6)."""
        return _quad_rollout(
            np.ascontiguousarray(s0, dtype=np.float64),
            np.ascontiguousarray(actions, dtype=np.float64),
            self.params,
        )

    def linearize(
        self, states: NDArray[np.float64], actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Central-difference Jacobians (T, 6, 6) and (T, 6, 2)."""
        return _quad_linearize(
            np.ascontiguousarray(states, dtype=np.float64),
            np.ascontiguousarray(actions, dtype=np.float64),
            self.params,
            self.step,
        )


# --------------------------------------------------------------------------------------------
# objective and adjoint gradient
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _adjoint(
    states: NDArray[np.float64],
    actions: NDArray[np.float64],
    jac_s: NDArray[np.float64],
    jac_a: NDArray[np.float64],
    s_desired: NDArray[np.float64],
    ws: NDArray[np.float64],
    wa: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64]]:
    horizon, n_a = actions.shape
    n_s = states.shape[1]
    total = 0.0
    for t in range(horizon):
        acc = 0.0
        for i in range(n_s):
            e = s_desired[i] - states[t, i]
            acc += ws[i] * e * e
        for j in range(n_a):
            acc += wa[j] * actions[t, j] * actions[t, j]
        total -= 0.5 * acc
    grad = np.empty((horizon, n_a))
    lam = np.zeros(n_s)  # dJ/ds_{t+1}; s_T earns no reward
    new = np.empty(n_s)
    for t in range(horizon - 1, -1, -1):
        for j in range(n_a):
            g = -wa[j] * actions[t, j]
            for r in range(n_s):
                g += jac_a[t, r, j] * lam[r]
            grad[t, j] = g
        for i in range(n_s):
            v = ws[i] * (s_desired[i] - states[t, i])
            for r in range(n_s):
                v += jac_s[t, r, i] * lam[r]
            new[i] = v
        lam[:] = new
    return total, grad


def adjoint_gradient(
    plant: Plant,
    s0: ArrayLike,
    actions: ArrayLike,
    s_desired: ArrayLike,
    Ws: ArrayLike,
    Wa: ArrayLike,
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Return J = sum_t rho(s_t, a_t) over t < T and its gradient dJ/da by the adjoint recursion.

    Parameters
    ----------
    plant : Plant
    s0 : array_like, shape (n_s,)
    actions : array_like, shape (T, n_a)
    s_desired, Ws : array_like, shape (n_s,)
        Reference state and diagonal state weights of eq. 18.
    Wa : array_like, shape (n_a,)
        Diagonal action weights of eq. 18.

    Returns
    -------
    J : float
        The return without termination.
    grad : ndarray, shape (T, n_a)
        dJ/da_t.
    states : ndarray, shape (T+1, n_s)
        The trajectory.
    """
    a = np.ascontiguousarray(actions, dtype=np.float64)
    states = plant.rollout(np.asarray(s0, dtype=np.float64), a)
    jac_s, jac_a = plant.linearize(states, a)
    total, grad = _adjoint(
        states,
        a,
        np.ascontiguousarray(jac_s),
        np.ascontiguousarray(jac_a),
        np.asarray(s_desired, dtype=np.float64),
        np.asarray(Ws, dtype=np.float64),
        np.asarray(Wa, dtype=np.float64),
    )
    return float(total), grad, states


@dataclass(frozen=True)
class OpenLoopSolution:
    """Result of :func:`solve_open_loop`.

    Attributes
    ----------
    actions : ndarray, shape (T, n_a)
        The optimal action sequence found.
    states : ndarray, shape (T+1, n_s)
        Its trajectory.
    objective : float
        J = sum_t rho(s_t, a_t) of ``actions`` (no termination).
    start : str
        Name of the initial guess the kept solution came from.
    starts : dict of str to float
        Objective reached from each initial guess.
    success : bool
        L-BFGS-B's convergence flag for the kept solution.
    message : str
        L-BFGS-B's message for the kept solution.
    n_iterations, n_evaluations : int
        Over all starts.
    wall_time : float
        Seconds.
    """

    actions: NDArray[np.float64]
    states: NDArray[np.float64]
    objective: float
    start: str
    starts: dict[str, float] = field(default_factory=dict)
    success: bool = True
    message: str = ""
    n_iterations: int = 0
    n_evaluations: int = 0
    wall_time: float = 0.0


def solve_open_loop(
    plant: Plant,
    s0: ArrayLike,
    s_desired: ArrayLike,
    Ws: ArrayLike,
    Wa: ArrayLike,
    *,
    horizon: int,
    action_low: ArrayLike,
    action_high: ArrayLike,
    initial_guesses: Mapping[str, ArrayLike] | None = None,
    maxiter: int = 5000,
) -> OpenLoopSolution:
    """Maximise sum_{t<T} rho(s_t, a_t) over a_0 .. a_{T-1} in a box, with L-BFGS-B.

    Parameters
    ----------
    plant : Plant
    s0 : array_like, shape (n_s,)
        Start state.
    s_desired, Ws, Wa : array_like
        The quadratic reward of eq. 18 (shapes (n_s,), (n_s,), (n_a,)).
    horizon : int
        T, number of actions (>= 1).
    action_low, action_high : array_like, shape (n_a,)
        The action box.
    initial_guesses : mapping of str to array_like (T, n_a), optional
        Starting sequences; default a single all-zero sequence ("zero"). Each is clipped to
        the box; the best end point is returned.
    maxiter : int
        L-BFGS-B iteration limit per start.

    Returns
    -------
    OpenLoopSolution
    """
    if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
        raise ValueError(
            f"The 'horizon' parameter of solve_open_loop must be an int >= 1. Got {horizon!r}."
        )
    low = np.asarray(action_low, dtype=np.float64)
    high = np.asarray(action_high, dtype=np.float64)
    n_a = plant.n_actions
    if low.shape != (n_a,) or high.shape != (n_a,) or np.any(low > high):
        raise ValueError(
            "The 'action_low' and 'action_high' parameters of solve_open_loop must have shape "
            f"({n_a},) with low <= high. Got {low.tolist()} and {high.tolist()} instead."
        )
    guesses = dict(initial_guesses) if initial_guesses else {"zero": np.zeros((horizon, n_a))}
    bounds = list(zip(np.tile(low, horizon), np.tile(high, horizon), strict=True))

    def fun(flat: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        total, grad, _ = adjoint_gradient(plant, s0, flat.reshape(horizon, n_a), s_desired, Ws, Wa)
        return -total, -grad.ravel()

    t0 = time.perf_counter()
    best: tuple[float, str, Any] | None = None
    starts: dict[str, float] = {}
    n_it = n_ev = 0
    for name, guess in guesses.items():
        x0 = np.clip(np.asarray(guess, dtype=np.float64), low, high)
        if x0.shape != (horizon, n_a):
            raise ValueError(
                f"The initial guess {name!r} of solve_open_loop must have shape "
                f"({horizon}, {n_a}). Got {x0.shape} instead."
            )
        with _single_threaded_blas():
            res = minimize(
                fun,
                x0.ravel(),
                jac=True,
                method="L-BFGS-B",
                bounds=bounds,
                options={"maxiter": maxiter, "maxfun": 4 * maxiter, "ftol": 1e-13, "gtol": 1e-9},
            )
        n_it += int(res.nit)
        n_ev += int(res.nfev)
        starts[name] = -float(res.fun)
        if best is None or -float(res.fun) > best[0]:
            best = (-float(res.fun), name, res)
    assert best is not None
    objective, name, res = best
    actions = np.clip(res.x.reshape(horizon, n_a), low, high)
    states = plant.rollout(np.asarray(s0, dtype=np.float64), actions)
    return OpenLoopSolution(
        actions=actions,
        states=states,
        objective=objective,
        start=name,
        starts=starts,
        success=bool(res.success),
        message=str(res.message),
        n_iterations=n_it,
        n_evaluations=n_ev,
        wall_time=time.perf_counter() - t0,
    )


# --------------------------------------------------------------------------------------------
# the task's references
# --------------------------------------------------------------------------------------------
def episode_return(env: Any, actions: ArrayLike) -> tuple[float, int, NDArray[np.float64]]:
    """Step a Gymnasium env through a fixed action sequence from its (deterministic) reset.

    Parameters
    ----------
    env : gymnasium.Env
    actions : array_like, shape (T, n_a)

    Returns
    -------
    return_ : float
        Sum of the rewards until termination, truncation or the end of ``actions``.
    steps : int
        Steps taken.
    states : ndarray, shape (steps+1, n_s)
    """
    s, _ = env.reset(seed=0)
    total = 0.0
    states = [np.asarray(s, dtype=np.float64)]
    steps = 0
    for a in np.asarray(actions, dtype=np.float64):
        s, r, terminated, truncated, _ = env.step(a)
        total += float(r)
        steps += 1
        states.append(np.asarray(s, dtype=np.float64))
        if terminated or truncated:
            break
    return total, steps, np.array(states)


def pd_actions(
    env: Any, k_p: float, k_d: float, z_goal: float, horizon: int
) -> tuple[float, NDArray[np.float64]]:
    """Run the altitude PD law a1 = clip(k_p (z - z_goal) + k_d zdot), a2 = 0 in ``env``.

    z points down, so z - z_goal > 0 (below the goal) asks for more thrust and a climbing
    (negative) zdot for less.

    Returns
    -------
    return_ : float
    actions : ndarray, shape (horizon, 2)
        The (clipped) actions applied; zero after an early termination.
    """
    task = env.unwrapped
    s, _ = env.reset(seed=0)
    low, high = env.action_space.low, env.action_space.high
    names = list(task.state_names)
    iz, izd = names.index("z"), names.index("zdot")
    actions = np.zeros((horizon, env.action_space.shape[0]))
    total = 0.0
    for t in range(horizon):
        a = np.zeros(env.action_space.shape[0])
        a[0] = k_p * (s[iz] - z_goal) + k_d * s[izd]
        a = np.clip(a, low, high)
        actions[t] = a
        s, r, terminated, truncated, _ = env.step(a)
        total += float(r)
        if terminated or truncated:
            break
    return total, actions


@dataclass(frozen=True)
class TaskBounds:
    """The task's reference returns (see the module docstring).

    Attributes
    ----------
    do_nothing : float
        Return with a = 0 throughout.
    pd : float
        Return of the best PD altitude controller on the gain grid.
    pd_gains : tuple of float
        Its (k_p, k_d).
    optimal : float
        Return of the optimal open-loop action sequence, stepped through the env.
    optimal_actions : ndarray, shape (T, n_a)
    optimal_states : ndarray, shape (T+1, n_s)
    optimal_in_bounds : bool
        The optimal trajectory never triggers the env's termination.
    solution : OpenLoopSolution
    env_id : str
    env_kwargs : dict
    horizon : int
    reward : dict
        The task's reward: ``s_desired``, ``Ws``, ``Wa`` (lists) and the variable names.
    """

    do_nothing: float
    pd: float
    pd_gains: tuple[float, float]
    optimal: float
    optimal_actions: NDArray[np.float64]
    optimal_states: NDArray[np.float64]
    optimal_in_bounds: bool
    solution: OpenLoopSolution
    env_id: str
    env_kwargs: dict[str, Any]
    horizon: int
    reward: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (for ``bounds.json``)."""
        return {
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "horizon": self.horizon,
            "reward": self.reward,
            "do_nothing": self.do_nothing,
            "pd": self.pd,
            "pd_gains": list(self.pd_gains),
            "optimal": self.optimal,
            "optimal_in_bounds": self.optimal_in_bounds,
            # The optimiser starts from both sequences, so anything else would be a defect.
            "checks": {
                "optimal_at_least_do_nothing": self.optimal >= self.do_nothing,
                "optimal_at_least_pd": self.optimal >= self.pd,
            },
            "optimal_start": self.solution.start,
            "optimal_starts": self.solution.starts,
            "optimizer": {
                "method": "L-BFGS-B, adjoint gradient",
                "success": self.solution.success,
                "message": self.solution.message,
                "iterations": self.solution.n_iterations,
                "evaluations": self.solution.n_evaluations,
                "wall_time_s": self.solution.wall_time,
            },
            "optimal_actions": self.optimal_actions.tolist(),
            "optimal_states": self.optimal_states.tolist(),
        }


_PD_KP = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0)
_PD_KD = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0)


def task_bounds(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> TaskBounds:
    """Do-nothing, PD and optimal-control returns of an environment's episode.

    Parameters
    ----------
    env_id : str
        A registered id whose ``unwrapped`` is a :class:`flexhdp.envs.task.ModelBasedTask`
        with a quadratic ``reward_function`` (``s_desired``, ``Ws``, ``Wa``) and a deterministic
        reset, e.g. ``"flexhdp/Quadrotor2D-v0"``.
    env_kwargs : mapping, optional
        Keyword arguments of :func:`flexhdp.envs.make` (``gymnasium.make``).

    Returns
    -------
    TaskBounds

    Raises
    ------
    ValueError
        If the environment's reward is not quadratic or its state has no "z"/"zdot" (PD law).
    """
    import flexhdp.envs
    from flexhdp.envs.quadrotor2d import Quadrotor2DEnv

    kwargs = dict(env_kwargs or {})
    env = flexhdp.envs.make(env_id, **kwargs)
    try:
        task = env.unwrapped
        reward = task.reward_function  # type: ignore[attr-defined]
        for attr in ("s_desired", "Ws", "Wa"):
            if not hasattr(reward, attr):
                raise ValueError(
                    f"task_bounds needs a quadratic reward (s_desired, Ws, Wa); the reward of "
                    f"{env_id!r} is {type(reward).__name__}."
                )
        names = list(task.state_names)  # type: ignore[attr-defined]
        if "z" not in names or "zdot" not in names:
            raise ValueError(
                f"task_bounds' PD baseline needs states 'z' and 'zdot'; {env_id!r} has {names}."
            )
        horizon = int(getattr(task, "max_episode_steps", 0) or 0)
        if horizon <= 0 and env.spec is not None and env.spec.max_episode_steps:
            horizon = int(env.spec.max_episode_steps)
        if horizon <= 0:
            raise ValueError(f"task_bounds needs an episode length; {env_id!r} has none.")
        n_a = int(env.action_space.shape[0])  # type: ignore[index]
        s0, _ = env.reset(seed=0)
        s0 = np.asarray(s0, dtype=np.float64)
        z_goal = float(reward.s_desired[names.index("z")])

        zero = np.zeros((horizon, n_a))
        do_nothing, _, _ = episode_return(env, zero)
        best_pd = (-np.inf, (0.0, 0.0), zero)
        for k_p in _PD_KP:
            for k_d in _PD_KD:
                ret, acts = pd_actions(env, k_p, k_d, z_goal, horizon)
                if ret > best_pd[0]:
                    best_pd = (ret, (k_p, k_d), acts)

        plant: Plant
        if isinstance(task, Quadrotor2DEnv):
            plant = QuadrotorPlant(task.params.as_array())
        else:
            plant = FunctionPlant(task.transition, len(names), n_a)  # type: ignore[attr-defined]
        solution = solve_open_loop(
            plant,
            s0,
            reward.s_desired,
            reward.Ws,
            reward.Wa,
            horizon=horizon,
            action_low=env.action_space.low,  # type: ignore[attr-defined]
            action_high=env.action_space.high,  # type: ignore[attr-defined]
            initial_guesses={"do-nothing": zero, "pd": best_pd[2]},
        )
        optimal, steps, states = episode_return(env, solution.actions)
        return TaskBounds(
            do_nothing=float(do_nothing),
            pd=float(best_pd[0]),
            pd_gains=(float(best_pd[1][0]), float(best_pd[1][1])),
            optimal=float(optimal),
            optimal_actions=solution.actions,
            optimal_states=states,
            optimal_in_bounds=steps == horizon,
            solution=solution,
            env_id=env_id,
            env_kwargs=kwargs,
            horizon=horizon,
            reward={
                "s_desired": np.asarray(reward.s_desired, dtype=float).tolist(),
                "Ws": np.asarray(reward.Ws, dtype=float).tolist(),
                "Wa": np.asarray(reward.Wa, dtype=float).tolist(),
                "state_names": names,
                "action_names": list(task.action_names),  # type: ignore[attr-defined]
            },
        )
    finally:
        env.close()


# --------------------------------------------------------------------------------------------
# a good controller under the training's exploration noise
# --------------------------------------------------------------------------------------------
_PITCH_KP = (0.05, 0.1, 0.2, 0.4)
_PITCH_KD = (0.0, 0.01, 0.03, 0.06)


def _noisy_pd_returns(
    env: Any,
    gains: tuple[float, float, float, float],
    interval: int,
    sigma: NDArray[np.float64],
    noise: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Returns of the PD law when every ``interval``-th action is perturbed as in training.

    As in the training episodes (spec mlac_llr.md §4.11), the action sent to the plant at step
    t > 0 with t mod j == 0 is clip(a_t + sigma * noise); the return sums rho(s_t, a_t) with the
    controller's own action a_t.
    """
    task = env.unwrapped
    names = list(task.state_names)
    iz, izd = names.index("z"), names.index("zdot")
    ith = names.index("theta") if "theta" in names else -1
    iq = names.index("thetadot") if "thetadot" in names else -1
    low, high = env.action_space.low, env.action_space.high
    z_goal = float(task.reward_function.s_desired[iz])
    k_p, k_d, k_th, k_q = gains
    out = np.empty(noise.shape[0])
    for e in range(noise.shape[0]):
        s, _ = env.reset(seed=0)
        total = 0.0
        for t in range(noise.shape[1]):
            a = np.zeros(low.shape[0])
            a[0] = k_p * (s[iz] - z_goal) + k_d * s[izd]
            if a.shape[0] > 1 and ith >= 0:
                # a2 > 0 pitches the nose up, so a positive pitch asks for a2 < 0.
                a[1] = -(k_th * s[ith] + (k_q * s[iq] if iq >= 0 else 0.0))
            a = np.clip(a, low, high)
            total += float(task.reward_function(s, a))
            a_exec = a
            if t > 0 and t % interval == 0:
                a_exec = np.clip(a + sigma * noise[e, t], low, high)
            s, _, terminated, truncated, _ = env.step(a_exec)
            if terminated or truncated:
                break
        out[e] = total
    return out


def exploration_reference(
    env_id: str,
    env_kwargs: Mapping[str, Any] | None,
    *,
    pd_gains: tuple[float, float],
    interval: int,
    exploration_fraction: float,
    active_actions: Sequence[str],
    episodes: int = 64,
    seed: int = 0,
) -> dict[str, Any]:
    """What a good fixed controller earns under the same exploration as a training episode.

    The training returns of the paper's figures are earned with every j-th action perturbed
    (Section V.D), which no controller can avoid. This runs the altitude PD law (gains
    ``pd_gains``, from :func:`task_bounds`) with a pitch-attitude PD term, whose gains are
    chosen on a small grid (16 noisy episodes each, common random numbers), then reports the
    distribution of its return over ``episodes`` fresh noisy episodes.

    Parameters
    ----------
    env_id, env_kwargs
        As in :func:`task_bounds`.
    pd_gains : (float, float)
        Altitude gains (k_p, k_d).
    interval : int
        j: every j-th step (t > 0) is perturbed.
    exploration_fraction : float
        Standard deviation of the perturbation as a fraction of each action's limit
        (half the width of its Box), as in the agent (1/3 in the paper, Section V.D).
    active_actions : sequence of str
        Actions that are perturbed (the agent's active actions); the others stay unperturbed.
    episodes : int
        Evaluation episodes.
    seed : int
        Seed of the perturbations.

    Returns
    -------
    dict
        ``median``, ``low``, ``high`` (32nd/68th percentiles), ``gains`` (k_p, k_d, k_theta,
        k_thetadot), ``interval``, ``sigma``, ``episodes``.
    """
    import flexhdp.envs

    env = flexhdp.envs.make(env_id, **dict(env_kwargs or {}))
    try:
        space = env.action_space
        names = list(env.unwrapped.action_names)  # type: ignore[attr-defined]
        unknown = [a for a in active_actions if a not in names]
        if unknown:
            raise ValueError(
                f"The 'active_actions' parameter of exploration_reference must name actions of "
                f"{env_id!r} ({names}). Got {list(active_actions)} instead."
            )
        limit = 0.5 * (space.high - space.low)  # type: ignore[attr-defined]
        mask = np.array([n in active_actions for n in names], dtype=np.float64)
        sig = exploration_fraction * limit * mask
        horizon = int(getattr(env.unwrapped, "max_episode_steps", 150))
        rng = np.random.default_rng(seed)
        tune_noise = rng.standard_normal((16, horizon, sig.shape[0]))
        best: tuple[float, tuple[float, float, float, float]] | None = None
        pitch = [(0.0, 0.0)] if sig.shape[0] < 2 or sig[1] == 0.0 else None
        grid = pitch or [(a, b) for a in _PITCH_KP for b in _PITCH_KD]
        for k_th, k_q in grid:
            gains = (pd_gains[0], pd_gains[1], k_th, k_q)
            med = float(np.median(_noisy_pd_returns(env, gains, interval, sig, tune_noise)))
            if best is None or med > best[0]:
                best = (med, gains)
        assert best is not None
        returns = _noisy_pd_returns(
            env, best[1], interval, sig, rng.standard_normal((episodes, horizon, sig.shape[0]))
        )
        low, high = np.percentile(returns, [32.0, 68.0])
        return {
            "median": float(np.median(returns)),
            "low": float(low),
            "high": float(high),
            "gains": list(best[1]),
            "interval": int(interval),
            "sigma": sig.tolist(),
            "episodes": int(episodes),
        }
    finally:
        env.close()
