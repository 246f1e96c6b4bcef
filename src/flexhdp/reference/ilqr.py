"""Box-limited iterative LQR: the best action sequence of a plant whose open loop is unstable.

:func:`flexhdp.reference.adjoint.solve_open_loop` moves the whole action sequence along the
open-loop gradient. That fails where the optimal trajectory rests on an unstable equilibrium,
as the pendulum's does upright: a change of an early voltage grows like e^{10.9 t} over the
hold (about 1e10 over the 2.25 s a swing-up leaves), so the objective is too ill-conditioned
for a line search along the gradient: started from the pendulum's DP policy, L-BFGS-B gives up
in its first line search (scipy's "ABNORMAL" termination, no iteration taken).

Iterative LQR (Li and Todorov 2004) also improves an action sequence from a start, on the same
plant and quadratic reward, but each iteration solves the time-varying LQR problem of the
linearised plant backwards in time and rolls the new sequence out *with* its feedback gains,
u_t = clip(u_t + alpha k_t + K_t (s_t - s_t^old)), so the hold is stabilised during the line
search. Controls at a limit of the box get no feedback (the clamping of Tassa et al. 2014, for
a diagonal action cost). The result is still a fixed action sequence, to be stepped open loop
through the environment like any other reference; only the search for it is closed loop.

The state difference s_t - s_t^old takes angles modulo 2 pi where the plant wraps them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexhdp._validation import check_array, check_int, fail
from flexhdp.reference.adjoint import OpenLoopSolution
from flexhdp.reference.plants import Plant

__all__ = ["solve_ilqr"]


def _objective(
    states: NDArray[np.float64],
    actions: NDArray[np.float64],
    sd: NDArray[np.float64],
    ws: NDArray[np.float64],
    wa: NDArray[np.float64],
) -> float:
    """sum_{t<T} rho(s_t, a_t), rho = -1/2 (e^T Ws e + a^T Wa a)."""
    e = sd - states[:-1]
    return float(-0.5 * (np.sum(ws * e * e) + np.sum(wa * actions * actions)))


def _backward(
    states: NDArray[np.float64],
    actions: NDArray[np.float64],
    jac_s: NDArray[np.float64],
    jac_a: NDArray[np.float64],
    sd: NDArray[np.float64],
    ws: NDArray[np.float64],
    wa: NDArray[np.float64],
    low: NDArray[np.float64],
    high: NDArray[np.float64],
    mu: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Feedforward steps k (T, n_a) and gains K (T, n_a, n_s) minimising the cost -rho."""
    horizon, n_a = actions.shape
    n_s = states.shape[1]
    v_x = np.zeros(n_s)
    v_xx = np.zeros((n_s, n_s))
    ks = np.zeros((horizon, n_a))
    gains = np.zeros((horizon, n_a, n_s))
    l_xx = np.diag(ws)
    for t in range(horizon - 1, -1, -1):
        a_t, b_t = jac_s[t], jac_a[t]
        q_x = ws * (states[t] - sd) + a_t.T @ v_x
        q_u = wa * actions[t] + b_t.T @ v_x
        q_xx = l_xx + a_t.T @ v_xx @ a_t
        q_ux = b_t.T @ v_xx @ a_t
        # mu regularises the value Hessian (as in Tassa et al. 2012), keeping steps small
        q_uu = np.diag(wa) + b_t.T @ v_xx @ b_t
        v_reg = v_xx + mu * np.eye(n_s)
        q_uu_reg = np.diag(wa) + b_t.T @ v_reg @ b_t
        k = -np.linalg.solve(q_uu_reg, q_u)
        gain = -np.linalg.solve(q_uu_reg, b_t.T @ v_reg @ a_t)
        # a control pushed against its limit takes the limited step and no feedback
        target = actions[t] + k
        clamped = (target < low) | (target > high)
        k = np.clip(target, low, high) - actions[t]
        gain[clamped, :] = 0.0
        ks[t], gains[t] = k, gain
        v_x = q_x + gain.T @ q_uu @ k + gain.T @ q_u + q_ux.T @ k
        v_xx = q_xx + gain.T @ q_uu @ gain + gain.T @ q_ux + q_ux.T @ gain
        v_xx = 0.5 * (v_xx + v_xx.T)
    return ks, gains


def _forward(
    plant: Plant,
    s0: NDArray[np.float64],
    states: NDArray[np.float64],
    actions: NDArray[np.float64],
    ks: NDArray[np.float64],
    gains: NDArray[np.float64],
    alpha: float,
    low: NDArray[np.float64],
    high: NDArray[np.float64],
    periodic: NDArray[np.bool_],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Closed-loop rollout of the updated sequence; returns its states and actions."""
    horizon = actions.shape[0]
    new_s = np.empty_like(states)
    new_a = np.empty_like(actions)
    new_s[0] = s0
    for t in range(horizon):
        ds = new_s[t] - states[t]
        ds[periodic] = (ds[periodic] + math.pi) % (2.0 * math.pi) - math.pi
        new_a[t] = np.clip(actions[t] + alpha * ks[t] + gains[t] @ ds, low, high)
        new_s[t + 1] = plant.rollout(new_s[t], new_a[t : t + 1])[1]
    return new_s, new_a


def solve_ilqr(
    plant: Plant,
    s0: ArrayLike,
    s_desired: ArrayLike,
    Ws: ArrayLike,
    Wa: ArrayLike,
    *,
    horizon: int,
    action_low: ArrayLike,
    action_high: ArrayLike,
    initial_guesses: Mapping[str, ArrayLike],
    periodic: Sequence[bool] | None = None,
    maxiter: int = 300,
    rtol: float = 1e-12,
) -> OpenLoopSolution:
    """Maximise sum_{t<T} rho(s_t, a_t) over a_0 .. a_{T-1} in a box, by box-limited iLQR.

    Parameters
    ----------
    plant : Plant
    s0 : array_like, shape (n_s,)
    s_desired, Ws, Wa : array_like
        The quadratic reward of eq. 18 (shapes (n_s,), (n_s,), (n_a,)); Wa > 0.
    horizon : int
        T >= 1.
    action_low, action_high : array_like, shape (n_a,)
        The (finite) action box.
    initial_guesses : mapping of str to array_like (T, n_a)
        Starting sequences, each clipped to the box; the best end point is returned.
    periodic : sequence of bool, optional
        Per state, whether the plant wraps it to [-pi, pi) (default: none).
    maxiter : int
        Iterations per start.
    rtol : float
        Stop when an iteration improves the objective by less than ``rtol`` times its size.

    Returns
    -------
    OpenLoopSolution
        ``n_evaluations`` counts the rollouts of the line searches.
    """
    owner = "solve_ilqr"
    horizon = check_int(horizon, "horizon", owner, low=1)
    maxiter = check_int(maxiter, "maxiter", owner, low=1)
    problem = _checked_problem(plant, s0, s_desired, Ws, Wa, action_low, action_high, periodic)
    if not initial_guesses:
        fail("initial_guesses", owner, "a non-empty mapping of name to (T, n_a) array", {})
    t0 = time.perf_counter()
    best: tuple[str, _Descent] | None = None
    starts: dict[str, float] = {}
    n_it = n_ev = 0
    for name, guess in initial_guesses.items():
        shape = (horizon, plant.n_actions)
        guess_array = check_array(guess, f"initial_guesses[{name}]", owner, shape)
        descent = _descend(problem, np.clip(guess_array, problem.low, problem.high), maxiter, rtol)
        n_it += descent.n_iterations
        n_ev += descent.n_evaluations
        starts[name] = descent.value
        if best is None or descent.value > best[1].value:
            best = (name, descent)
    assert best is not None
    name, found = best
    return OpenLoopSolution(
        actions=found.actions,
        states=found.states,
        objective=found.value,
        start=name,
        starts=starts,
        success=found.converged,
        message=found.message,
        n_iterations=n_it,
        n_evaluations=n_ev,
        wall_time=time.perf_counter() - t0,
    )


@dataclass(frozen=True)
class _Problem:
    """The checked problem: plant, start, reward weights (eq. 18), action box, wrapped states."""

    plant: Plant
    x0: NDArray[np.float64]
    sd: NDArray[np.float64]
    ws: NDArray[np.float64]
    wa: NDArray[np.float64]
    low: NDArray[np.float64]
    high: NDArray[np.float64]
    wrap: NDArray[np.bool_]


@dataclass(frozen=True)
class _Descent:
    """Where one start's iterations ended, and what they cost."""

    value: float
    actions: NDArray[np.float64]
    states: NDArray[np.float64]
    converged: bool
    message: str
    n_iterations: int
    n_evaluations: int


def _checked_problem(
    plant: Plant,
    s0: ArrayLike,
    s_desired: ArrayLike,
    Ws: ArrayLike,
    Wa: ArrayLike,
    action_low: ArrayLike,
    action_high: ArrayLike,
    periodic: Sequence[bool] | None,
) -> _Problem:
    """:func:`solve_ilqr`'s arrays, each checked against the plant's sizes."""
    owner = "solve_ilqr"
    n_s, n_a = plant.n_states, plant.n_actions
    x0 = check_array(s0, "s0", owner, (n_s,))
    low = check_array(action_low, "action_low", owner, (n_a,))
    high = check_array(action_high, "action_high", owner, (n_a,))
    if np.any(low > high):
        fail("action_low", owner, f"<= action_high ({high.tolist()}) in every entry", low.tolist())
    sd = check_array(s_desired, "s_desired", owner, (n_s,))
    ws = check_array(Ws, "Ws", owner, (n_s,), nonnegative=True)
    wa = check_array(Wa, "Wa", owner, (n_a,))
    if np.any(wa <= 0.0):
        fail("Wa", owner, "an array with entries > 0 (the LQR steps need them)", wa.tolist())
    wrap = np.zeros(n_s, dtype=bool) if periodic is None else np.asarray(periodic, dtype=bool)
    if wrap.shape != (n_s,):
        fail("periodic", owner, f"a sequence of {n_s} bools", periodic)
    return _Problem(plant, x0, sd, ws, wa, low, high, wrap)


def _descend(
    problem: _Problem, actions: NDArray[np.float64], maxiter: int, rtol: float
) -> _Descent:
    """iLQR from one start: backward pass, line search on the step, Levenberg-Marquardt
    damping ``mu`` raised until a step improves (converged when none does at 1e6)."""
    p = problem
    states = p.plant.rollout(p.x0, actions)
    value = _objective(states, actions, p.sd, p.ws, p.wa)
    mu, converged, message = 1e-6, False, "iteration limit reached"
    n_it = n_ev = 0
    for _ in range(maxiter):
        n_it += 1
        jac_s, jac_a = p.plant.linearize(states, actions)
        ks, gains = _backward(states, actions, jac_s, jac_a, p.sd, p.ws, p.wa, p.low, p.high, mu)
        step, tried = _line_search(p, states, actions, ks, gains, value)
        n_ev += tried
        if step is None:
            if mu >= 1e6:
                converged, message = True, "no improving step (local optimum)"
                break
            mu *= 10.0
            continue
        new_s, new_a, new_value = step
        gain_rel = (new_value - value) / max(1.0, abs(value))
        states, actions, value = new_s, new_a, new_value
        mu = max(mu / 10.0, 1e-9)
        if gain_rel < rtol:
            converged, message = True, "relative improvement below rtol"
            break
    return _Descent(value, actions, states, converged, message, n_it, n_ev)


def _line_search(
    p: _Problem,
    states: NDArray[np.float64],
    actions: NDArray[np.float64],
    ks: NDArray[np.float64],
    gains: NDArray[np.float64],
    value: float,
) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64], float] | None, int]:
    """The first of the steps alpha = 1, 1/2, ..., 1/2**11 that improves the objective (None if
    none does), and the rollouts tried."""
    tried = 0
    for alpha in 0.5 ** np.arange(12):
        tried += 1
        new_s, new_a = _forward(
            p.plant, p.x0, states, actions, ks, gains, alpha, p.low, p.high, p.wrap
        )
        new_value = _objective(new_s, new_a, p.sd, p.ws, p.wa)
        if new_value > value:
            return (new_s, new_a, new_value), tried
    return None, tried
