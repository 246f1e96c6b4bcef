"""Figures of a study, from its result files only (paper Section VI, Figures 6-9).

* Learning curves (Figures 6 and 7): the median episode return over the trials of an agent with
  the band between the 32nd and 68th percentiles (the original plots' "1 sigma conf.", spec
  mlac_llr.md §9), one figure per agent and one with all agents; y-range 0 to -12000 like the
  paper's by default. The episode at which the curriculum changes phase is marked.
* Motion of one flight (Figure 8): the quadrotor frozen every 3rd time step in the x-z plane,
  older frames more transparent; z points down (NED) so the z axis is inverted: up is up.
* Time histories of that flight (Figure 9): x, z, xdot, zdot, theta, thetadot, a1, a2 vs time.

The flight is the one stored in ``trajectories.npz``: the final episode of the trial whose
final-episode return is closest to the median (:func:`flexhdp.experiment.choose_flight`).

Figures are drawn with matplotlib's object API on the Agg canvas (no pyplot, no global backend
change) and written atomically as PNG and PDF.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from flexhdp import results as _results
from flexhdp.results import Curves, Flight

__all__ = [
    "BAND_PERCENTILES",
    "PAPER_FINAL_MEDIAN",
    "PAPER_YLIM",
    "band",
    "motion_figure",
    "paper_final_median",
    "plot_against_references",
    "plot_learning_curves",
    "plot_memory_sizes",
    "plot_motion",
    "plot_study",
    "plot_time_histories",
    "save_figure",
    "time_histories_figure",
]

#: Percentiles of the band around the median (the paper's "1 sigma conf.").
BAND_PERCENTILES = (32.0, 68.0)
#: The paper's final median episode returns (Section VI, read from Figures 6-7 and the text).
PAPER_FINAL_MEDIAN: dict[str, float] = {"paper-sfa": -800.0, "paper-ffa": -240.0}


def paper_final_median(agent: str) -> float | None:
    """The paper's final median for a paper preset or a variant named after it.

    ``paper-ffa`` and, for example, ``paper-ffa-tuned`` (the preset ``flexhdp tune`` exports)
    both compare with the paper's FFA value; any other agent has no paper value.
    """
    for preset, value in PAPER_FINAL_MEDIAN.items():
        if agent == preset or agent.startswith(preset + "-"):
            return value
    return None


#: y-range of the paper's Figures 6 and 7 (cumulative reward per episode).
PAPER_YLIM = (-12000.0, 0.0)

_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")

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


def band(
    returns: NDArray[np.float64], percentiles: tuple[float, float] = BAND_PERCENTILES
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Median and percentile band over trials.

    Parameters
    ----------
    returns : ndarray, shape (n_trials, n_episodes)
    percentiles : (float, float)
        Lower and upper percentile, in [0, 100] (numpy's default linear interpolation).

    Returns
    -------
    median, low, high : ndarray, shape (n_episodes,)
    """
    r = np.asarray(returns, dtype=np.float64)
    if r.ndim != 2 or r.shape[0] == 0:
        raise ValueError(
            "The 'returns' parameter of band must be a 2-D array (n_trials >= 1, n_episodes). "
            f"Got shape {r.shape} instead."
        )
    low, high = np.percentile(r, percentiles, axis=0)
    return np.median(r, axis=0), low, high


def save_figure(
    fig: Figure, out_dir: str | os.PathLike[str], stem: str, formats: Sequence[str]
) -> list[Path]:
    """Save ``fig`` as ``out_dir/stem.<fmt>`` for each format, atomically.

    Returns
    -------
    list of Path
        The files written.
    """
    paths = []
    for fmt in formats:
        if fmt not in ("png", "pdf", "svg"):
            raise ValueError(
                f"The 'formats' parameter must hold 'png', 'pdf' or 'svg'. Got {fmt!r} instead."
            )
        buffer = io.BytesIO()
        # No timestamps in the files, so that rerunning gives identical figures.
        metadata = {"CreationDate": None} if fmt == "pdf" else {"Software": None}
        if fmt == "svg":
            metadata = {"Date": None}
        fig.savefig(buffer, format=fmt, dpi=150, bbox_inches="tight", metadata=metadata)
        path = Path(out_dir) / f"{stem}.{fmt}"
        with _results.atomic_write(path, "wb") as fh:
            fh.write(buffer.getvalue())
        paths.append(path)
    return paths


def _phase_changes(curves: Curves, agent: str) -> list[int]:
    """1-based first episodes of every phase after the first (from the median phase column)."""
    phase = curves.matrix(agent, "phase")[0]
    episodes = curves.episodes(agent)
    return [int(episodes[i]) for i in range(1, phase.size) if phase[i] != phase[i - 1]]


def _draw_curve(ax: object, curves: Curves, agent: str, color: str, label: str) -> None:
    episodes = curves.episodes(agent)
    med, low, high = band(curves.matrix(agent, "return"))
    ax.fill_between(episodes, low, high, color=color, alpha=0.25, linewidth=0)  # type: ignore[attr-defined]
    n = curves.trials(agent).size
    ax.plot(episodes, med, color=color, linewidth=1.5, label=f"{label} median ({n} trials)")  # type: ignore[attr-defined]


def plot_learning_curves(
    curves: Curves,
    out_dir: str | os.PathLike[str],
    *,
    agents: Sequence[str] | None = None,
    ylim: tuple[float, float] | None = PAPER_YLIM,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Figures 6 and 7: median return and 32-68 % band per agent, and all agents together.

    Parameters
    ----------
    curves : Curves
        From :func:`flexhdp.results.read_curves`.
    out_dir : path-like
        Figure directory.
    agents : sequence of str, optional
        Default: all agents in ``curves``.
    ylim : (float, float) or None
        y-range; default the paper's (-12000, 0); None fits the data.
    formats : sequence of str

    Returns
    -------
    list of Path
        ``learning_curve_<agent>.<fmt>`` for each agent, then ``learning_curves.<fmt>``.
    """
    _check_ylim(ylim, "plot_learning_curves")
    names = list(agents) if agents is not None else curves.agents
    paths: list[Path] = []
    for i, agent in enumerate(names):
        fig = Figure(figsize=(6.4, 4.0))
        ax = fig.add_subplot()
        color = _COLORS[i % len(_COLORS)]
        episodes = curves.episodes(agent)
        med, low, high = band(curves.matrix(agent, "return"))
        ax.fill_between(
            episodes, low, high, color=color, alpha=0.3, linewidth=0, label="32-68 percentile"
        )
        ax.plot(episodes, med, color=color, linewidth=1.5, label="Median")
        for e in _phase_changes(curves, agent):
            ax.axvline(e - 0.5, color="0.4", linestyle="--", linewidth=0.8)
        n = curves.trials(agent).size
        ax.set_title(f"{agent}: {n} trials")
        _finish_curve_axes(ax, ylim)
        paths += save_figure(fig, out_dir, f"learning_curve_{agent}", formats)

    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    for i, agent in enumerate(names):
        _draw_curve(ax, curves, agent, _COLORS[i % len(_COLORS)], agent)
    _finish_curve_axes(ax, ylim)
    paths += save_figure(fig, out_dir, "learning_curves", formats)
    return paths


def plot_against_references(
    curves: Curves,
    out_dir: str | os.PathLike[str],
    references: Mapping[str, float],
    *,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """All agents' median and band on a symmetric-log axis, with the task's reference returns.

    Parameters
    ----------
    curves : Curves
    out_dir : path-like
    references : mapping of str to float
        Label -> return, drawn as horizontal lines (e.g. do nothing, optimal control).
    formats : sequence of str

    Returns
    -------
    list of Path
        ``learning_curves_references.<fmt>``.
    """
    fig = Figure(figsize=(8.6, 4.0))
    ax = fig.add_subplot()
    for i, agent in enumerate(curves.agents):
        color = _COLORS[i % len(_COLORS)]
        _draw_curve(ax, curves, agent, color, agent)
        paper = paper_final_median(agent)
        if paper is not None:
            ax.plot(
                [curves.episodes(agent)[-1]],
                [paper],
                marker="*",
                markersize=11,
                color=color,
                markeredgecolor="k",
                linestyle="none",
                label=f"{agent}: paper's final median ({paper:.0f})",
            )
    styles = ("--", ":", "-.", (0, (5, 1)))
    for j, (label, value) in enumerate(references.items()):
        ax.axhline(
            value,
            color="0.2",
            linestyle=styles[j % len(styles)],
            linewidth=1.0,
            label=f"{label} ({value:.0f})",
        )
    # A symmetric-log axis separates -90, -250 and -750 while still showing -12000.
    ax.set_yscale("symlog", linthresh=10.0)
    best = max(references.values(), default=0.0)
    _finish_curve_axes(ax, (PAPER_YLIM[0], 0.5 * best if best < 0.0 else 0.0))
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="x-small")
    ax.set_title("Against the task's reference returns (symmetric log scale)", fontsize="small")
    return save_figure(fig, out_dir, "learning_curves_references", formats)


def _check_ylim(ylim: object, owner: str) -> None:
    """Raise ``ValueError`` unless ``ylim`` is None or finite (low, high) with low < high."""
    ok = ylim is None
    if isinstance(ylim, tuple | list) and len(ylim) == 2:
        try:
            low, high = float(ylim[0]), float(ylim[1])
        except (TypeError, ValueError):
            pass
        else:
            ok = math.isfinite(low) and math.isfinite(high) and low < high
    if not ok:
        raise ValueError(
            f"The 'ylim' parameter of {owner} must be None or a pair (low, high) of finite "
            f"floats with low < high. Got {ylim!r} instead."
        )


def _finish_curve_axes(ax: object, ylim: tuple[float, float] | None) -> None:
    ax.set_xlabel("Training episode number [-]")  # type: ignore[attr-defined]
    ax.set_ylabel("Cumulative reward per episode [-]")  # type: ignore[attr-defined]
    if ylim is not None:
        ax.set_ylim(*ylim)  # type: ignore[attr-defined]
    ax.grid(True, linewidth=0.3)  # type: ignore[attr-defined]
    ax.legend(loc="lower right")  # type: ignore[attr-defined]


def plot_memory_sizes(
    curves: Curves,
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Median number of samples in each memory after every episode, per agent.

    Returns
    -------
    list of Path
        ``memory_sizes.<fmt>``.
    """
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    styles = {"actor_size": "-", "critic_size": "--", "model_size": ":"}
    for i, agent in enumerate(curves.agents):
        episodes = curves.episodes(agent)
        for column, style in styles.items():
            sizes = curves.matrix(agent, column)
            ax.plot(
                episodes,
                np.median(sizes, axis=0),
                style,
                color=_COLORS[i % len(_COLORS)],
                label=f"{agent} {column.removesuffix('_size')}",
            )
    ax.set_xlabel("Training episode number [-]")
    ax.set_ylabel("Samples in memory (median) [-]")
    ax.grid(True, linewidth=0.3)
    ax.legend(fontsize="small", ncol=2)
    return save_figure(fig, out_dir, "memory_sizes", formats)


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
    every: int = 3,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Save :func:`motion_figure` as ``out_dir/motion_<agent>.<fmt>``; returns the paths."""
    fig = motion_figure(flight, every=every)
    return save_figure(fig, out_dir, f"motion_{flight.agent}", formats)


def motion_figure(
    flight: Flight,
    *,
    every: int = 3,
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
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(
            f"The 'every' parameter of plot_motion must be an int >= 1. Got {every!r}."
        )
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


def plot_study(
    results_dir: str | os.PathLike[str],
    *,
    ylim: tuple[float, float] | None = PAPER_YLIM,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """All figures of a results directory, into ``results_dir/figures``.

    Parameters
    ----------
    results_dir : path-like
        Holds ``curves.csv`` and (optionally) ``trajectories.npz``.
    ylim : (float, float) or None
        y-range of the learning curves.
    formats : sequence of str

    Returns
    -------
    list of Path

    Raises
    ------
    FileNotFoundError
        If ``curves.csv`` is missing.
    ValueError
        If ``ylim`` is not None or (low, high) with low < high.
    flexhdp.results.ResultsFileError
        If a results file is truncated or damaged.
    """
    _check_ylim(ylim, "plot_study")
    root = Path(results_dir)
    curves_path = root / _results.CURVES
    if not curves_path.is_file():
        raise FileNotFoundError(f"No {_results.CURVES} in '{root}': is it a results directory?")
    curves = _results.read_curves(curves_path)
    out = root / _results.FIGURES_DIR
    paths: list[Path] = []
    if curves.agents:
        paths += plot_learning_curves(curves, out, ylim=ylim, formats=formats)
        paths += plot_memory_sizes(curves, out, formats=formats)
        refs = _references(root)
        if refs:
            paths += plot_against_references(curves, out, refs, formats=formats)
    traj_path = root / _results.TRAJECTORIES
    if traj_path.is_file():
        for flight in _results.read_trajectories(traj_path):
            if {"x", "z", "theta"} <= set(flight.state_names):
                paths += plot_motion(flight, out, formats=formats)
            paths += plot_time_histories(flight, out, formats=formats)
    return paths


def _references(root: Path) -> dict[str, float]:
    """Reference returns from ``bounds.json`` when the study has one task."""
    path = root / _results.BOUNDS
    if not path.is_file():
        return {}
    bounds = _results.read_bounds(path)
    tasks = [t for t in bounds.get("tasks", {}).values() if "optimal" in t]
    if len(tasks) != 1:
        return {}
    refs = {"do nothing": float(tasks[0]["do_nothing"])}
    noisy = [e["median"] for e in bounds.get("exploration", {}).values() if "median" in e]
    if noisy:
        refs["PD under training exploration (worst agent)"] = float(min(noisy))
    refs["optimal control"] = float(tasks[0]["optimal"])
    return refs
