"""The references from the held-out starts: do nothing, the PD law and the optimum, per start.

A held-out return means little alone: a start 1 m further from the goal costs every controller
more. So every held-out number is set beside what three references earn from the *same* starts
(:func:`start_references`):

* **do nothing**: a = 0 throughout;
* **PD**: the altitude law of :func:`flexhdp.reference.pd.best_pd` (its gains from s0) with the
  pitch term of :mod:`flexhdp.reference.pd` (and the roll term on the 3D task), whose gains are
  the best on the grid :data:`~flexhdp.reference.pd.PITCH_KP` x
  :data:`~flexhdp.reference.pd.PITCH_KD` by the mean return over these starts; none on the
  pendulum (no altitude);
* **optimal**: the best open-loop sequence from each start, found as
  :func:`flexhdp.reference.bounds.task_bounds` finds it from s0 (L-BFGS-B with the adjoint
  gradient from the do-nothing and PD sequences; on the pendulum box-limited iLQR from the DP
  policy and the swing-up guesses, with one DP value function for all starts).

Each reference's flight is summed as the greedy flights are
(:func:`flexhdp.held_out.fly_from_starts`: rho on the controller's own action, and the step at
the out-of-bounds state where the task leaves its bounds), so the ratios compare like with like.
The optimum takes seconds per start (minutes for 32 starts on the 3D task); a study caches it
(:func:`flexhdp.report.start_references_cached`, ``start_references.json``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexhdp._types import Policy
from flexhdp._validation import check_array, fail
from flexhdp.envs import MotorPendulumEnv, Quadrotor2DEnv, Quadrotor3DEnv, make
from flexhdp.reference.adjoint import solve_open_loop
from flexhdp.reference.pd import PITCH_KD, PITCH_KP, best_pd, pd_policy
from flexhdp.reference.plants import FunctionPlant, Plant, Quadrotor3DPlant, QuadrotorPlant
from flexhdp.reference.swing_up import swing_up_optimum
from flexhdp.reference.value_iteration import pendulum_value_iteration

__all__ = ["StartReferences", "pd_policy", "start_references"]

_OWNER = "start_references"


@dataclass(frozen=True, eq=False)
class StartReferences:
    """The references' returns from each of M starts.

    Attributes
    ----------
    starts : ndarray, shape (M, n_s)
    do_nothing : ndarray, shape (M,)
    pd : ndarray, shape (M,), or None
        None where the task has no PD law (the pendulum).
    pd_gains : tuple of float or None
        (k_p, k_d, k_theta, k_thetadot).
    optimal : ndarray, shape (M,), or None
        None when not asked for (``optimal=False``).
    do_nothing_out_of_bounds, pd_out_of_bounds, optimal_out_of_bounds : ndarray of bool or None
        Which flights left the bounds.
    optimal_wall_time : float
        Seconds the optima took.
    """

    starts: NDArray[np.float64]
    do_nothing: NDArray[np.float64]
    do_nothing_out_of_bounds: NDArray[np.bool_]
    pd: NDArray[np.float64] | None = None
    pd_out_of_bounds: NDArray[np.bool_] | None = None
    pd_gains: tuple[float, float, float, float] | None = None
    optimal: NDArray[np.float64] | None = None
    optimal_out_of_bounds: NDArray[np.bool_] | None = None
    optimal_wall_time: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (for ``start_references.json``); :meth:`from_dict` reads it."""

        def listed(a: Any) -> Any:
            return None if a is None else np.asarray(a).tolist()

        return {
            "starts": listed(self.starts),
            "do_nothing": listed(self.do_nothing),
            "do_nothing_out_of_bounds": listed(self.do_nothing_out_of_bounds),
            "pd": listed(self.pd),
            "pd_out_of_bounds": listed(self.pd_out_of_bounds),
            "pd_gains": None if self.pd_gains is None else list(self.pd_gains),
            "optimal": listed(self.optimal),
            "optimal_out_of_bounds": listed(self.optimal_out_of_bounds),
            "optimal_wall_time_s": self.optimal_wall_time,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> StartReferences:
        """The record :meth:`to_dict` wrote (exact: JSON keeps the floats' repr)."""

        def arr(key: str, dtype: Any = np.float64) -> Any:
            return None if d.get(key) is None else np.asarray(d[key], dtype=dtype)

        gains = d.get("pd_gains")
        return cls(
            starts=arr("starts"),
            do_nothing=arr("do_nothing"),
            do_nothing_out_of_bounds=arr("do_nothing_out_of_bounds", bool),
            pd=arr("pd"),
            pd_out_of_bounds=arr("pd_out_of_bounds", bool),
            pd_gains=None if gains is None else tuple(float(g) for g in gains),  # type: ignore[arg-type]
            optimal=arr("optimal"),
            optimal_out_of_bounds=arr("optimal_out_of_bounds", bool),
            optimal_wall_time=float(d.get("optimal_wall_time_s", 0.0)),
        )


def _fly(
    env: Any, start: NDArray[np.float64], act: Callable[[int, Any], Any]
) -> tuple[float, bool]:
    """(return, out of bounds) of ``act(t, s)`` from ``start``, summed as the greedy flights."""
    task = env.unwrapped
    reward = task.reward_function
    terminal = getattr(task, "transition", None) is not None
    s, _ = env.reset(options={"state": start})
    total, t = 0.0, 0
    while True:
        a = act(t, s)
        s_next, _, terminated, truncated, _ = env.step(a)
        total += float(reward(s, np.clip(a, env.action_space.low, env.action_space.high)))
        t += 1
        if terminated:
            if terminal:
                total += float(reward(s_next, act(t, s_next)))
            return total, True
        if truncated:
            return total, False
        s = s_next


def _flights(env: Any, starts: NDArray[np.float64], act_of: Callable[[int], Any]) -> Any:
    out = [_fly(env, starts[i], act_of(i)) for i in range(starts.shape[0])]
    return np.array([r for r, _ in out]), np.array([c for _, c in out], dtype=bool)


def _closed_loop(policy: Policy) -> Callable[[int], Callable[[int, Any], Any]]:
    """The same closed-loop law from every start."""
    return lambda i: lambda t, s: policy(s)


def _open_loop(actions: NDArray[np.float64]) -> Callable[[int, Any], Any]:
    last = actions.shape[0] - 1
    return lambda t, s: actions[min(t, last)]


def _pd_gains(env: Any, starts: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """The altitude gains of s0's grid, the pitch gains best on ``starts`` by the mean return."""
    task = env.unwrapped
    z_goal = float(task.reward_function.s_desired[list(task.state_names).index("z")])
    _, (k_p, k_d), _ = best_pd(env, z_goal, int(task.max_episode_steps))
    best: tuple[float, tuple[float, float, float, float]] | None = None
    for k_th in (0.0, *PITCH_KP):
        for k_q in PITCH_KD if k_th else (0.0,):
            gains = (k_p, k_d, k_th, k_q)
            policy = pd_policy(task, gains)
            mean = float(np.mean(_flights(env, starts, _closed_loop(policy))[0]))
            if best is None or mean > best[0]:
                best = (mean, gains)
    assert best is not None
    return best[1]


def _plant(task: Any) -> Plant:
    if isinstance(task, Quadrotor2DEnv):
        return QuadrotorPlant(task.params.as_array())
    if isinstance(task, Quadrotor3DEnv) and task.attitude == "euler":
        return Quadrotor3DPlant(task.params.as_array())
    return FunctionPlant(task.transition, len(task.state_names), task.action_space.shape[0])


def _optima(env: Any, starts: NDArray[np.float64], pd: Policy | None) -> list[NDArray[np.float64]]:
    """The best open-loop action sequence from each start."""
    task = env.unwrapped
    horizon = int(task.max_episode_steps)
    reward = task.reward_function
    if isinstance(task, MotorPendulumEnv):
        vf = pendulum_value_iteration(task.params, reward, horizon)
        out = []
        for s in starts:
            at = MotorPendulumEnv(task.params, initial_state=s, max_episode_steps=horizon)
            out.append(swing_up_optimum(at, value_function=vf).solution.actions)
        return out
    plant = _plant(task)
    zero = np.zeros((horizon, task.action_space.shape[0]))
    out = []
    for s in starts:
        guesses = {"do-nothing": zero}
        if pd is not None:
            guesses["pd"] = _pd_sequence(plant, s, pd, horizon)
        solution = solve_open_loop(
            plant,
            s,
            reward.s_desired,
            reward.Ws,
            reward.Wa,
            horizon=horizon,
            action_low=task.action_space.low,
            action_high=task.action_space.high,
            initial_guesses=guesses,
        )
        out.append(solution.actions)
    return out


def _pd_sequence(plant: Plant, s0: NDArray[np.float64], pd: Policy, horizon: int) -> Any:
    """The PD law's closed-loop actions from ``s0`` on the plant, as an open-loop guess."""
    actions = np.zeros((horizon, plant.n_actions))
    s = np.asarray(s0, dtype=np.float64)
    for t in range(horizon):
        actions[t] = pd(s)
        s = plant.rollout(s, actions[t : t + 1])[1]
    return actions


def start_references(
    env_id: str,
    env_kwargs: Mapping[str, Any] | None,
    starts: ArrayLike,
    *,
    optimal: bool = True,
    pd_gains: tuple[float, float, float, float] | None = None,
) -> StartReferences:
    """Do-nothing, PD and optimal returns from each of ``starts`` (module docstring).

    Parameters
    ----------
    env_id, env_kwargs
        As in :func:`flexhdp.reference.task_bounds`.
    starts : array_like, shape (M, n_s)
        E.g. :func:`flexhdp.held_out.held_out_starts`.
    optimal : bool
        Compute the optimum per start (seconds per start); False leaves it None.
    pd_gains : (k_p, k_d, k_theta, k_thetadot), optional
        The PD law's gains; None: chosen as the module docstring says.

    Returns
    -------
    StartReferences
    """
    env = make(env_id, **dict(env_kwargs or {}))
    try:
        task: Any = env.unwrapped
        n_s = len(task.state_names)
        arr = np.array(check_array(starts, "starts", _OWNER, (-1, n_s)), dtype=np.float64)
        if arr.shape[0] == 0:
            fail("starts", _OWNER, "at least one start", arr.tolist())
        zero = np.zeros(task.action_space.shape[0])
        do_nothing, dn_oob = _flights(env, arr, lambda i: lambda t, s: zero)
        pd = pd_oob = None
        policy: Policy | None = None
        gains = None
        if not isinstance(task, MotorPendulumEnv):
            gains = pd_gains or _pd_gains(env, arr)
            policy = pd_policy(task, gains)
            pd, pd_oob = _flights(env, arr, _closed_loop(policy))
        opt = opt_oob = None
        started = time.perf_counter()
        if optimal:
            sequences = _optima(env, arr, policy)
            opt, opt_oob = _flights(env, arr, lambda i: _open_loop(sequences[i]))
        return StartReferences(
            starts=arr,
            do_nothing=do_nothing,
            do_nothing_out_of_bounds=dn_oob,
            pd=pd,
            pd_out_of_bounds=pd_oob,
            pd_gains=gains,
            optimal=opt,
            optimal_out_of_bounds=opt_oob,
            optimal_wall_time=time.perf_counter() - started,
        )
    finally:
        env.close()
