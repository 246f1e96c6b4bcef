"""The proportional-derivative references: a simple, sensible closed-loop baseline.

The altitude law a1 = clip(k_p (z - z_goal) + k_d zdot), a2 = 0 is tried on a small gain grid
and the best return kept (:func:`best_pd`); it is one of the two starts of the open-loop
optimisation. Under the training's exploration the same law gets a pitch-attitude term whose
gains are tuned on noisy episodes (:func:`best_pitch_gains`, :func:`noisy_pd_returns`); on the 3D
quadrotor a roll term with the same gains joins it on a3, as the airframe is symmetric (I_xx =
I_yy, the same mixing gain, roll weighted as pitch). Without it a perturbed roll goes
unstabilised: on the 3D task with every action perturbed at j = 2 the median noisy return was
-865 without and -116 with it (16 episodes, gains 0.2, 0.03). The yaw needs no term: a yaw-rate
damping a4 = -0.5 r changed that median by less than 0.01.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexhdp._types import Policy

__all__ = [
    "ALTITUDE_KD",
    "ALTITUDE_KP",
    "PITCH_KD",
    "PITCH_KP",
    "best_pd",
    "best_pitch_gains",
    "noisy_pd_returns",
    "pd_actions",
    "pd_policy",
]


#: The altitude gain grid (k_p, k_d) of :func:`best_pd`.
ALTITUDE_KP = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0)
ALTITUDE_KD = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0)
#: The pitch gain grid (k_theta, k_thetadot) of :func:`best_pitch_gains`.
PITCH_KP = (0.05, 0.1, 0.2, 0.4)
PITCH_KD = (0.0, 0.01, 0.03, 0.06)


def pd_policy(task: Any, gains: tuple[float, float, float, float]) -> Policy:
    """The PD law as a policy ``s -> a`` over the full state (clipped to the action Box).

    a1 = k_p (z - z_goal) + k_d zdot; a2 = -(k_theta theta + k_thetadot thetadot); on the 3D
    task a3 the same on the roll; the other actions zero.
    """
    names = list(task.state_names)
    iz, izd = names.index("z"), names.index("zdot")
    ith = names.index("theta") if "theta" in names else -1
    iq = names.index("thetadot") if "thetadot" in names else -1
    low, high = task.action_space.low, task.action_space.high
    # the 3D task's roll and its rate; a3 is its roll action
    iphi = names.index("phi") if "phi" in names and low.shape[0] > 2 else -1
    ip = names.index("phidot") if "phidot" in names else -1
    z_goal = float(task.reward_function.s_desired[iz])
    k_p, k_d, k_th, k_q = gains

    def act(s: NDArray[np.float64]) -> NDArray[np.float64]:
        a = np.zeros(low.shape[0])
        a[0] = k_p * (s[iz] - z_goal) + k_d * s[izd]
        if a.shape[0] > 1 and ith >= 0:
            # a2 > 0 pitches the nose up, so a positive pitch asks for a2 < 0.
            a[1] = -(k_th * s[ith] + (k_q * s[iq] if iq >= 0 else 0.0))
        if iphi >= 0:
            # a3 > 0 speeds up the left rotor and rolls right (phi up): as for the pitch
            a[2] = -(k_th * s[iphi] + (k_q * s[ip] if ip >= 0 else 0.0))
        return np.clip(a, low, high)

    return act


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


def best_pd(
    env: Any, z_goal: float, horizon: int
) -> tuple[float, tuple[float, float], NDArray[np.float64]]:
    """The best altitude PD law on the grid :data:`ALTITUDE_KP` x :data:`ALTITUDE_KD`.

    Returns
    -------
    return_ : float
        Its return.
    gains : (float, float)
        Its (k_p, k_d).
    actions : ndarray, shape (horizon, n_a)
        Its actions, as from :func:`pd_actions`.
    """
    best = (-np.inf, (0.0, 0.0), np.zeros((horizon, env.action_space.shape[0])))
    for k_p in ALTITUDE_KP:
        for k_d in ALTITUDE_KD:
            ret, acts = pd_actions(env, k_p, k_d, z_goal, horizon)
            if ret > best[0]:
                best = (ret, (k_p, k_d), acts)
    return best


def noisy_pd_returns(
    env: Any,
    gains: tuple[float, float, float, float],
    interval: int,
    sigma: NDArray[np.float64],
    noise: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Returns of the PD law when every ``interval``-th action is perturbed as in training.

    As in the training episodes (spec mlac_llr.md §4.11), the action sent to the plant at step
    t > 0 with t mod j == 0 is clip(a_t + sigma * noise); the return sums rho(s_t, a_t) with the
    controller's own action a_t. The pitch gains (k_theta, k_thetadot) act on a2 and, where the
    state has a roll phi (the 3D task), on a3 as well.
    """
    task = env.unwrapped
    low, high = env.action_space.low, env.action_space.high
    act = pd_policy(task, gains)
    out = np.empty(noise.shape[0])
    for e in range(noise.shape[0]):
        s, _ = env.reset(seed=0)
        total = 0.0
        for t in range(noise.shape[1]):
            a = act(s)
            total += float(task.reward_function(s, a))
            a_exec = a
            if t > 0 and t % interval == 0:
                a_exec = np.clip(a + sigma * noise[e, t], low, high)
            s, _, terminated, truncated, _ = env.step(a_exec)
            if terminated or truncated:
                break
        out[e] = total
    return out


def best_pitch_gains(
    env: Any,
    pd_gains: tuple[float, float],
    interval: int,
    sigma: NDArray[np.float64],
    noise: NDArray[np.float64],
) -> tuple[float, float, float, float]:
    """Altitude gains ``pd_gains`` with the pitch gains of the best median noisy return.

    The pitch gains come from the grid :data:`PITCH_KP` x :data:`PITCH_KD`, each judged on the
    same episodes ``noise`` (common random numbers); without a perturbed pitch (a2) or roll
    (a3) action there is nothing to stabilise and they are zero.

    Returns
    -------
    (k_p, k_d, k_theta, k_thetadot)
    """
    best: tuple[float, tuple[float, float, float, float]] | None = None
    pitch = [(0.0, 0.0)] if not np.any(sigma[1:3] != 0.0) else None
    grid = pitch or [(a, b) for a in PITCH_KP for b in PITCH_KD]
    for k_th, k_q in grid:
        gains = (pd_gains[0], pd_gains[1], k_th, k_q)
        med = float(np.median(noisy_pd_returns(env, gains, interval, sigma, noise)))
        if best is None or med > best[0]:
            best = (med, gains)
    assert best is not None
    return best[1]
