"""Learning curves (paper Figures 6 and 7): the median return over trials with its band.

The median episode return over the trials of an agent is drawn with the band between the 32nd
and 68th percentiles (the original plots' "1 sigma conf.", spec mlac_llr.md §9), one figure per
agent and one with all agents, on the paper's y-range 0 to -12000 by default. The episode at
which the curriculum changes phase is marked. Where the study measured greedy returns
(:mod:`flexhdp.greedy`), their median is drawn beside the training return's, dotted. Beside
them: the curves on a symmetric-log axis against the task's reference returns, and the number of
samples in each memory. A figure of several agents whose budgets differ (a baseline run for 4
times the paper's episodes) has two panels, the episodes they share and every run whole, so that
the longest run does not squeeze the others into a corner.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.typing import ColorType
from numpy.typing import NDArray

from flexhdp._validation import fail
from flexhdp.paper import BAND_PERCENTILES, PAPER_YLIM, paper_final_median
from flexhdp.plotting.files import save_figure
from flexhdp.results import Curves

__all__ = [
    "band",
    "check_ylim",
    "greedy_median",
    "plot_against_references",
    "plot_greedy_against_references",
    "plot_learning_curves",
    "plot_memory_sizes",
]

# matplotlib's "tab20": its ten strong shades first (tab10, the default cycle), then their light
# twins, so that a study of up to twenty agents (the baselines study has fourteen) draws each
# agent in a colour of its own; line styles keep their meaning (dotted: greedy)
_COLORS = tuple(colormaps["tab20"](k) for k in (*range(0, 20, 2), *range(1, 20, 2)))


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
        fail("returns", "band", "a 2-D array of shape (n_trials >= 1, n_episodes)", r.shape)
    low, high = np.percentile(r, percentiles, axis=0)
    return np.median(r, axis=0), low, high


def _phase_changes(curves: Curves, agent: str) -> list[int]:
    """1-based first episodes of every phase after the first (from the median phase column)."""
    phase = curves.matrix(agent, "phase")[0]
    episodes = curves.episodes(agent)
    return [int(episodes[i]) for i in range(1, phase.size) if phase[i] != phase[i - 1]]


def greedy_median(curves: Curves, agent: str) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The episodes after which every trial of ``agent`` measured a greedy return, and the
    median greedy return over trials at each (both empty when none was measured)."""
    greedy = curves.matrix(agent, "greedy_return")
    measured = ~np.isnan(greedy).any(axis=0)
    return curves.episodes(agent)[measured], np.median(greedy[:, measured], axis=0)


def _draw_greedy(ax: object, curves: Curves, agent: str, color: ColorType, label: str) -> None:
    episodes, med = greedy_median(curves, agent)
    if episodes.size:
        ax.plot(episodes, med, color=color, linestyle=":", linewidth=1.4, label=label)  # type: ignore[attr-defined]


def _draw_curve(ax: object, curves: Curves, agent: str, color: ColorType, label: str) -> None:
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

    Where the agents' budgets differ, the figure of all agents has a first panel of the episodes
    they share and a second of every run whole.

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
    check_ylim(ylim, "plot_learning_curves")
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
        _draw_greedy(ax, curves, agent, "k", "Greedy median")
        for e in _phase_changes(curves, agent):
            ax.axvline(e - 0.5, color="0.4", linestyle="--", linewidth=0.8)
        n = curves.trials(agent).size
        ax.set_title(f"{agent}: {n} trials")
        _finish_curve_axes(ax, ylim)
        paths += save_figure(fig, out_dir, f"learning_curve_{agent}", formats)

    fig, axes = _budget_panels(curves, names, width=6.4)
    for ax in axes:
        for i, agent in enumerate(names):
            _draw_curve(ax, curves, agent, _COLORS[i % len(_COLORS)], agent)
        _finish_curve_axes(ax, ylim)
    _finish_budget_panels(curves, names, axes, None)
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

    Where the agents' budgets differ, a first panel shows the episodes they share and a second
    every run whole.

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
    fig, axes = _budget_panels(curves, curves.agents)
    for ax in axes:
        for i, agent in enumerate(curves.agents):
            color = _COLORS[i % len(_COLORS)]
            _draw_curve(ax, curves, agent, color, agent)
            _draw_greedy(ax, curves, agent, color, f"{agent} greedy median")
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
        ylim = _symlog_ylim(ax, references)
        _draw_references(ax, references)
        # A symmetric-log axis separates -90, -250 and -750 while still showing -12000.
        ax.set_yscale("symlog", linthresh=10.0)
        _finish_curve_axes(ax, ylim)
    _finish_budget_panels(
        curves, curves.agents, axes, "Against the task's reference returns (symmetric log scale)"
    )
    return save_figure(fig, out_dir, "learning_curves_references", formats)


def plot_greedy_against_references(
    curves: Curves,
    out_dir: str | os.PathLike[str],
    references: Mapping[str, float],
    *,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """All agents' greedy medians and bands on a symmetric-log axis, with the task's references.

    The greedy return is the policy's own, without exploration, so its references are the
    noiseless ones: doing nothing, the PD controller and optimal control. Where the agents'
    budgets differ, a first panel shows the episodes they share and a second every run whole.

    Parameters
    ----------
    curves : Curves
    out_dir : path-like
    references : mapping of str to float
        Label -> return, drawn as horizontal lines.
    formats : sequence of str

    Returns
    -------
    list of Path
        ``greedy_curves_references.<fmt>``; none when no agent measured greedy returns.
    """
    # Each agent's median and band once, drawn on every panel.
    lines = []
    for i, agent in enumerate(curves.agents):
        greedy = curves.matrix(agent, "greedy_return")
        measured = ~np.isnan(greedy).any(axis=0)
        if measured.any():
            color = _COLORS[i % len(_COLORS)]
            episodes = curves.episodes(agent)[measured]
            lines.append((agent, color, episodes, *band(greedy[:, measured])))
    if not lines:
        return []
    names = [line[0] for line in lines]
    fig, axes = _budget_panels(curves, names)
    for ax in axes:
        for agent, color, episodes, med, low, high in lines:
            ax.fill_between(episodes, low, high, color=color, alpha=0.18, linewidth=0)
            ax.plot(episodes, med, color=color, linewidth=1.4, label=f"{agent} greedy median")
        ylim = _symlog_ylim(ax, references)
        _draw_references(ax, references)
        ax.set_yscale("symlog", linthresh=10.0)
        _finish_curve_axes(ax, ylim)
        ax.set_ylabel("Greedy return (policy from s0, learning off) [-]")
    _finish_budget_panels(
        curves,
        names,
        axes,
        "Greedy medians and 32-68 percentile bands (symmetric log scale)",
    )
    return save_figure(fig, out_dir, "greedy_curves_references", formats)


def _budgets(curves: Curves, agents: Sequence[str]) -> tuple[int, int]:
    """The shortest and the longest of the agents' numbers of episodes."""
    last = [int(curves.episodes(agent)[-1]) for agent in agents]
    return min(last), max(last)


def _budget_panels(
    curves: Curves, agents: Sequence[str], width: float = 8.6
) -> tuple[Figure, list[Any]]:
    """One panel, or two where the agents' budgets differ: the episodes they share, then all."""
    shared, longest = _budgets(curves, agents)
    panels = 1 if shared == longest else 2
    fig = Figure(figsize=(width + 4.6 * (panels - 1), 4.0))
    return fig, list(fig.subplots(1, panels, squeeze=False)[0])


def _finish_budget_panels(
    curves: Curves, agents: Sequence[str], axes: Sequence[Any], title: str | None
) -> None:
    """Title the panels of :func:`_budget_panels` and keep one legend.

    A titled figure has its legend beside the last panel; an untitled one (the paper's Figures
    6-7) keeps it inside, where the paper has it, unless a second panel needs the room.
    """
    shared, longest = _budgets(curves, agents)
    if len(axes) == 2:
        # A little room past the last shared episode, so the paper's final-median star there
        # is drawn whole.
        axes[0].set_xlim(0, 1.02 * shared)
        lead = f"{title}: the" if title else "The"
        axes[0].set_title(f"{lead} shared {shared} episodes", fontsize="small")
        axes[1].set_title(f"every run, to {longest} episodes", fontsize="small")
        axes[1].set_ylabel("")
    elif title:
        axes[0].set_title(title, fontsize="small")
    if len(axes) == 1 and not title:
        return
    for ax in axes[:-1]:
        ax.get_legend().remove()
    axes[-1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="x-small")


def _symlog_ylim(ax: object, references: Mapping[str, float]) -> tuple[float, float]:
    """The y-range of a symmetric-log figure: from the paper's -12000, or lower where a median
    drawn on ``ax`` is (a baseline that fails sits below it, and a log axis has room), to half
    the best reference."""
    medians = [np.asarray(line.get_ydata(), dtype=float) for line in ax.lines]  # type: ignore[attr-defined]
    lowest = min((float(np.nanmin(m)) for m in medians if np.isfinite(m).any()), default=0.0)
    best = max(references.values(), default=0.0)
    return min(PAPER_YLIM[0], 1.2 * lowest), 0.5 * best if best < 0.0 else 0.0


def _draw_references(ax: object, references: Mapping[str, float]) -> None:
    styles = ("--", ":", "-.", (0, (5, 1)))
    for j, (label, value) in enumerate(references.items()):
        ax.axhline(  # type: ignore[attr-defined]
            value,
            color="0.2",
            linestyle=styles[j % len(styles)],
            linewidth=1.0,
            label=f"{label} ({value:.0f})",
        )


def check_ylim(ylim: object, owner: str) -> None:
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
        fail("ylim", owner, "None or a pair (low, high) of finite floats with low < high", ylim)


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
