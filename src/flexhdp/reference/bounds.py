"""The task's reference returns: doing nothing, the best PD controller and optimal control.

The paper judges its agents by the episode return (Section VI, Figures 6-7: SFA about -800,
FFA about -240 after 150 episodes) but gives no reference for what is attainable.
:func:`task_bounds` computes three on the same plant, reward, start state and horizon as the
training episodes (paper Section V, eq. 18):

* **do nothing**: a = 0 at every step; on the quadrotor (2D and 3D) it hovers at the start
  altitude (z = -9 m, 1 m below the goal) and earns 150 x (-5) = -750; the pendulum hangs at
  rest and earns 100 x (-5 pi^2) = -4935.
* **PD**: the best proportional-derivative altitude controller on a small gain grid
  (:mod:`flexhdp.reference.pd`). An altitude law means nothing for the pendulum's swing-up,
  which has none (``pd`` is None there). On the 3D quadrotor the same law needs no attitude
  term: from the level start at rest, equal rotor speeds give no moment and no lateral force,
  so roll, pitch, yaw and the lateral motion stay exactly zero.
* **optimal**: the best open-loop action sequence a_0 .. a_{T-1} (T = 150, 300 variables on the
  quadrotor, 600 on the 3D one), by L-BFGS-B with the adjoint gradient
  (:mod:`flexhdp.reference.adjoint`) on the compiled plant (:mod:`flexhdp.reference.plants`). The
  pendulum's comes from :mod:`flexhdp.reference.swing_up`: dynamic programming on a grid, and
  box-limited iLQR from the DP policy and from grid-free swing-up guesses, the DP value at the
  start kept as a cross-check.

The plant is deterministic and the start state fixed, so the best open-loop sequence is as good
as the best closed-loop policy: no controller can earn more from this start state. The
optimiser is started from both the do-nothing and the PD action sequences (on the pendulum: the
DP policy's) and the better end point is kept, so the reported optimum is at least as good as
either. It is therefore an
*achieved* return; the true supremum can only be higher.

The return of each reference is finally computed by stepping the Gymnasium environment itself
(the same ``env.step`` the agents see), so the numbers are directly comparable with the
learning curves. :func:`exploration_reference` adds what the PD controller earns under the
training's exploration noise, which no controller can avoid.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexhdp._validation import check_int, check_real, fail
from flexhdp.envs import MotorPendulumEnv, Quadrotor2DEnv, Quadrotor3DEnv, make
from flexhdp.reference.adjoint import OpenLoopSolution, solve_open_loop
from flexhdp.reference.pd import best_pd, best_pitch_gains, noisy_pd_returns
from flexhdp.reference.plants import FunctionPlant, Plant, Quadrotor3DPlant, QuadrotorPlant
from flexhdp.reference.swing_up import DP_TOLERANCE, swing_up_optimum

__all__ = ["TaskBounds", "episode_return", "exploration_reference", "task_bounds"]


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


@dataclass(frozen=True)
class TaskBounds:
    """The task's reference returns (see the module docstring).

    Attributes
    ----------
    do_nothing : float
        Return with a = 0 throughout.
    pd : float or None
        Return of the best PD altitude controller on the gain grid; None for a task without
        an altitude (the pendulum).
    pd_gains : tuple of float, or None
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
    optimizer_method : str
        How ``solution`` was found.
    dynamic_programming : dict or None
        The pendulum's cross-check: the DP value V_0(s_0), the DP policy's return, the grid,
        the tolerance and run times; None where no DP was run.
    """

    do_nothing: float
    pd: float | None
    pd_gains: tuple[float, float] | None
    optimal: float
    optimal_actions: NDArray[np.float64]
    optimal_states: NDArray[np.float64]
    optimal_in_bounds: bool
    solution: OpenLoopSolution
    env_id: str
    env_kwargs: dict[str, Any]
    horizon: int
    reward: dict[str, Any] = field(default_factory=dict)
    optimizer_method: str = "L-BFGS-B, adjoint gradient"
    dynamic_programming: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (for ``bounds.json``).

        ``pd`` and ``pd_gains`` are null where the task has no PD reference, and the check
        against it is then left out; ``dynamic_programming`` is present only where a DP was run.
        """
        # The optimiser starts from these sequences, so anything else would be a defect.
        checks = {"optimal_at_least_do_nothing": self.optimal >= self.do_nothing}
        if self.pd is not None:
            checks["optimal_at_least_pd"] = self.optimal >= self.pd
        if self.dynamic_programming is not None:
            dp = self.dynamic_programming
            checks["optimal_at_least_dp_policy"] = self.optimal >= dp["policy_return"]
            gap = abs(dp["value"] - self.optimal)
            checks["dp_value_within_tolerance"] = gap <= dp["tolerance"] * abs(self.optimal)
        out = {
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "horizon": self.horizon,
            "reward": self.reward,
            "do_nothing": self.do_nothing,
            "pd": self.pd,
            "pd_gains": None if self.pd_gains is None else list(self.pd_gains),
            "optimal": self.optimal,
            "optimal_in_bounds": self.optimal_in_bounds,
            "checks": checks,
            "optimal_start": self.solution.start,
            "optimal_starts": self.solution.starts,
            "optimizer": {
                "method": self.optimizer_method,
                "success": self.solution.success,
                "message": self.solution.message,
                "iterations": self.solution.n_iterations,
                "evaluations": self.solution.n_evaluations,
                "wall_time_s": self.solution.wall_time,
            },
            "optimal_actions": self.optimal_actions.tolist(),
            "optimal_states": self.optimal_states.tolist(),
        }
        if self.dynamic_programming is not None:
            out["dynamic_programming"] = self.dynamic_programming
        return out


def task_bounds(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> TaskBounds:
    """Do-nothing, PD and optimal-control returns of an environment's episode.

    Parameters
    ----------
    env_id : str
        A registered id whose ``unwrapped`` is a :class:`flexhdp.envs.ModelBasedTask`
        with a quadratic ``reward_function`` (``s_desired``, ``Ws``, ``Wa``) and a deterministic
        reset, e.g. ``"flexhdp/Quadrotor2D-v0"``; the motor pendulum
        (``"flexhdp/MotorPendulum-v0"``) gets do-nothing and optimal only, the optimal by
        :func:`flexhdp.reference.swing_up.swing_up_optimum` with its DP cross-check.
    env_kwargs : mapping, optional
        Keyword arguments of :func:`flexhdp.envs.make` (``gymnasium.make``).

    Returns
    -------
    TaskBounds

    Raises
    ------
    ValueError
        If the environment's reward is not quadratic, or, except for the motor pendulum, its
        state has no "z"/"zdot" (PD law).
    """
    kwargs = dict(env_kwargs or {})
    env = make(env_id, **kwargs)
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
        pendulum = isinstance(task, MotorPendulumEnv)
        if not pendulum and ("z" not in names or "zdot" not in names):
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

        zero = np.zeros((horizon, n_a))
        do_nothing, _, _ = episode_return(env, zero)
        pd: float | None = None
        pd_gains: tuple[float, float] | None = None
        method = "L-BFGS-B, adjoint gradient"
        dynamic_programming: dict[str, Any] | None = None
        if pendulum:
            assert isinstance(task, MotorPendulumEnv)
            best = swing_up_optimum(task)
            solution = best.solution
            vf = best.value_function
            policy_return, _, _ = episode_return(env, best.dp_policy_actions)
            method = "box-limited iLQR on the compiled plant"
            dynamic_programming = {
                "value": best.dp_value,
                "policy_return": float(policy_return),
                "tolerance": DP_TOLERANCE,
                "grid": {
                    "n_theta": int(vf.thetas.shape[0]),
                    "n_rate": int(vf.rates.shape[0]),
                    "rate_limit": float(vf.rates[-1]),
                    "n_actions": int(vf.voltages.shape[0]),
                },
                "largest_successor_rate": best.largest_successor_rate,
                "wall_time_s": vf.wall_time,
            }
        else:
            z_goal = float(reward.s_desired[names.index("z")])
            pd_return, gains, pd_sequence = best_pd(env, z_goal, horizon)
            pd, pd_gains = float(pd_return), (float(gains[0]), float(gains[1]))
            plant: Plant
            if isinstance(task, Quadrotor2DEnv):
                plant = QuadrotorPlant(task.params.as_array())
            elif isinstance(task, Quadrotor3DEnv) and task.attitude == "euler":
                # (the quaternion observation has a non-quadratic reward and was refused above)
                plant = Quadrotor3DPlant(task.params.as_array())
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
                initial_guesses={"do-nothing": zero, "pd": pd_sequence},
            )
        optimal, steps, states = episode_return(env, solution.actions)
        return TaskBounds(
            do_nothing=float(do_nothing),
            pd=pd,
            pd_gains=pd_gains,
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
            optimizer_method=method,
            dynamic_programming=dynamic_programming,
        )
    finally:
        env.close()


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
    ``pd_gains``, from :func:`task_bounds`) with a pitch-attitude PD term (on the 3D task the
    same term on roll, :mod:`flexhdp.reference.pd`), whose gains are chosen on a small grid (16
    noisy episodes each, common random numbers), then reports the distribution of its return
    over ``episodes`` fresh noisy episodes.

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
    owner = "exploration_reference"
    check_int(interval, "interval", owner, low=1)
    check_real(exploration_fraction, "exploration_fraction", owner, low=0.0)
    check_int(episodes, "episodes", owner, low=1)
    env = make(env_id, **dict(env_kwargs or {}))
    try:
        space = env.action_space
        names = list(env.unwrapped.action_names)  # type: ignore[attr-defined]
        if any(a not in names for a in active_actions):
            fail(
                "active_actions",
                owner,
                f"names of actions of {env_id!r} ({names})",
                list(active_actions),
            )
        limit = 0.5 * (space.high - space.low)  # type: ignore[attr-defined]
        mask = np.array([n in active_actions for n in names], dtype=np.float64)
        sig = exploration_fraction * limit * mask
        horizon = int(getattr(env.unwrapped, "max_episode_steps", 150))
        rng = np.random.default_rng(seed)
        tune_noise = rng.standard_normal((16, horizon, sig.shape[0]))
        gains = best_pitch_gains(env, pd_gains, interval, sig, tune_noise)
        returns = noisy_pd_returns(
            env, gains, interval, sig, rng.standard_normal((episodes, horizon, sig.shape[0]))
        )
        low, high = np.percentile(returns, [32.0, 68.0])
        return {
            "median": float(np.median(returns)),
            "low": float(low),
            "high": float(high),
            "gains": list(gains),
            "interval": int(interval),
            "sigma": sig.tolist(),
            "episodes": int(episodes),
        }
    finally:
        env.close()
