"""Open-loop optimal control: the best action sequence a_0 .. a_{T-1} of a plant from one start.

:func:`solve_open_loop` maximises sum_t rho(s_t, a_t) subject to s_{t+1} = f(s_t, a_t) and the
action box with L-BFGS-B (``scipy.optimize.minimize``), for the quadratic reward of paper eq. 18.
Finite differences over the T x n_a variables (300 on the quadrotor) would need that many
rollouts per gradient. Instead the gradient is computed by the adjoint (discrete costate)
recursion ::

    lambda_T = 0
    dJ/da_t  = d rho/d a_t + B_t^T lambda_{t+1}
    lambda_t = d rho/d s_t + A_t^T lambda_{t+1}

with A_t = d f/d s and B_t = d f/d a along the trajectory (from the plant, see
:mod:`flexhdp.reference.plants`); d rho/d s and d rho/d a are exact for the quadratic reward.
L-BFGS-B finds a local optimum; it is started from each initial guess and the best end point
is kept.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._validation import check_array, check_int, fail
from flexhdp.reference.plants import Plant

__all__ = ["OpenLoopSolution", "adjoint_gradient", "solve_open_loop"]


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """L-BFGS-B works on vectors of 300 numbers; a threaded BLAS only adds overhead (about 5x
    slower on 2 busy cores), so BLAS runs on one thread while it optimises."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield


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
    owner = "solve_open_loop"
    horizon = check_int(horizon, "horizon", owner, low=1)
    n_a = plant.n_actions
    # An unbounded action (an infinite limit) is a valid box for L-BFGS-B.
    low = check_array(action_low, "action_low", owner, (n_a,), allow_inf=True)
    high = check_array(action_high, "action_high", owner, (n_a,), allow_inf=True)
    if np.any(low > high):
        fail("action_low", owner, f"<= action_high ({high.tolist()}) in every entry", low.tolist())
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
        x0 = np.clip(
            check_array(guess, f"initial_guesses[{name}]", owner, (horizon, n_a)), low, high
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
        # the objective at the returned point: after an abnormal stop of the line search,
        # res.fun can belong to a rejected trial point instead
        value = -fun(np.clip(res.x, np.tile(low, horizon), np.tile(high, horizon)))[0]
        starts[name] = value
        if best is None or value > best[0]:
            best = (value, name, res)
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
