"""One flight (paper Figures 8 and 9): its motion in the x-z plane and its time histories.

* Motion (Figure 8): the quadrotor frozen every 3rd time step in the x-z plane, older frames
  more transparent; z points down (NED) so the z axis is inverted: up is up.
* Time histories (Figure 9): x, z, xdot, zdot, theta, thetadot, a1, a2 against time.

The flight is one stored in ``trajectories.npz``: the final episode of the trial whose
final-episode return is closest to the median (:func:`flexhdp.experiment.choose_flight`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from flexhdp._validation import check_int
from flexhdp.paper import MOTION_EVERY
from flexhdp.plotting.files import save_figure
from flexhdp.results import Flight

__all__ = ["motion_figure", "plot_motion", "plot_time_histories", "time_histories_figure"]

_LABELS = {
    "x": "x [m]",
    "z": "z [m]",
    "xdot": r"$\dot{x}$ [m/s]",
    "zdot": r"$\dot{z}$ [m/s]",
    "theta": r"$\theta$ [rad]",
    "thetadot": r"$\dot{\theta}$ [rad/s]",
    "a1": "a1 [-]",
    "a2": "a2 [-]",
}


def _index(names: Sequence[str], name: str) -> int:
    try:
        return list(names).index(name)
    except ValueError:
        raise ValueError(f"The flight has no variable {name!r}; it has {list(names)}.") from None


def _body_to_ned(x0: float, z0: float, theta: float, bx: float, bz: float) -> tuple[float, float]:
    """Inertial (x, z) of body point (bx, bz): pure pitch rotation (spec quadrotor_plant.md §2)."""
    c, sn = np.cos(theta), np.sin(theta)
    return x0 + c * bx + sn * bz, z0 - sn * bx + c * bz


def plot_motion(
    flight: Flight,
    out_dir: str | os.PathLike[str],
    *,
    every: int = MOTION_EVERY,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Save :func:`motion_figure` as ``out_dir/motion_<agent>.<fmt>``; returns the paths."""
    fig = motion_figure(flight, every=every)
    return save_figure(fig, out_dir, f"motion_{flight.agent}", formats)


def motion_figure(
    flight: Flight,
    *,
    every: int = MOTION_EVERY,
    arm_length: float = 0.15,
    rotor_radius: float = 0.10,
    z_goal: float | None = -10.0,
) -> Figure:
    """Figure 8: the quadrotor frozen every ``every``-th step in the x-z plane.

    Parameters
    ----------
    flight : Flight
        Needs states "x", "z" and "theta" (pitch, nose-up positive).
    every : int
        Draw every ``every``-th state (3 in the paper).
    arm_length : float
        Distance from the centre to the front and rear rotors [m] (0.15 for the AR.Drone model).
    rotor_radius : float
        Rotor radius [m], drawn as the rotor disk seen edge-on.
    z_goal : float or None
        Goal altitude drawn as a dashed line [m, NED].

    Returns
    -------
    matplotlib.figure.Figure
    """
    check_int(every, "every", "motion_figure", low=1)
    ix = _index(flight.state_names, "x")
    iz = _index(flight.state_names, "z")
    ith = _index(flight.state_names, "theta")
    frames = flight.states[::every]
    n = frames.shape[0]
    fig = Figure(figsize=(7.0, 3.6))
    ax = fig.add_subplot()
    mast = 0.35 * rotor_radius
    for k, s in enumerate(frames):
        # Older frames fainter: opacity grows linearly from 0.15 to 1 over the flight.
        alpha = 0.15 + 0.85 * (k + 1) / n
        x0, z0, th = float(s[ix]), float(s[iz]), float(s[ith])

        def to_inertial(bx: float, bz: float) -> tuple[float, float]:
            return _body_to_ned(x0, z0, th, bx, bz)  # noqa: B023 - used inside the iteration

        front = to_inertial(arm_length, 0.0)
        rear = to_inertial(-arm_length, 0.0)
        ax.plot([rear[0], front[0]], [rear[1], front[1]], color="k", alpha=alpha, linewidth=1.2)
        for hub in (arm_length, -arm_length):
            # Rotor disks sit on short masts above the arm (-z_b is up in the body frame).
            p0 = to_inertial(hub - rotor_radius, -mast)
            p1 = to_inertial(hub + rotor_radius, -mast)
            base = to_inertial(hub, 0.0)
            top = to_inertial(hub, -mast)
            ax.plot([base[0], top[0]], [base[1], top[1]], color="k", alpha=alpha, linewidth=0.8)
            color = "tab:red" if hub > 0 else "tab:blue"
            ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=color, alpha=alpha, linewidth=1.5)
    ax.plot(flight.states[:, ix], flight.states[:, iz], color="0.5", linewidth=0.6, zorder=0)
    if z_goal is not None:
        ax.axhline(z_goal, color="tab:green", linestyle="--", linewidth=0.8, label="goal altitude")
        ax.legend(loc="best", fontsize="small")
    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()  # NED: z is down, so larger altitude (more negative z) is drawn higher
    ax.set_xlabel("Lateral position x [m]")
    ax.set_ylabel("Vertical position z [m] (down)")
    ax.set_title(
        f"{flight.agent}, trial {flight.trial}, episode {flight.episode}: return "
        f"{flight.episode_return:.1f} (a frame every {every} steps; front rotor red)",
        fontsize="small",
    )
    ax.grid(True, linewidth=0.3)
    return fig


def plot_time_histories(
    flight: Flight,
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Save :func:`time_histories_figure` as ``out_dir/time_histories_<agent>.<fmt>``."""
    return save_figure(
        time_histories_figure(flight), out_dir, f"time_histories_{flight.agent}", formats
    )


def time_histories_figure(flight: Flight) -> Figure:
    """Figure 9: every state and action of the flight against time.

    States are drawn at t = 0 .. T dt; actions are held over each step (step plot). The executed
    action (with exploration) is solid, the actor's unperturbed action dashed.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(flight.state_names) + list(flight.action_names)
    n_s = len(flight.state_names)
    fig = Figure(figsize=(6.4, 1.15 * len(names) + 0.6))
    axes = fig.subplots(len(names), 1, sharex=True)
    axes = np.atleast_1d(axes)
    t_s = flight.time
    t_a = t_s[:-1]
    for i, (ax, name) in enumerate(zip(axes, names, strict=True)):
        if i < n_s:
            ax.plot(t_s, flight.states[:, i], color="k", linewidth=1.0)
            if name == "z":
                ax.invert_yaxis()  # up is up, as in Figure 8
        else:
            j = i - n_s
            ax.step(t_a, flight.actions[:, j], where="post", color="k", linewidth=0.8)
            ax.step(
                t_a,
                flight.policy_actions[:, j],
                where="post",
                color="tab:blue",
                linewidth=0.8,
                linestyle="--",
            )
        ax.set_ylabel(_LABELS.get(name, name), fontsize="small")
        ax.grid(True, linewidth=0.3)
        ax.tick_params(labelsize="small")
    axes[-1].set_xlabel("Time [s]")
    axes[0].set_title(
        f"{flight.agent}, trial {flight.trial}, episode {flight.episode} "
        "(actions: executed solid, policy dashed)",
        fontsize="small",
    )
    fig.align_ylabels(axes)
    return fig
