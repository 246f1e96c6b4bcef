"""The figure set of a study, drawn from its result files only (paper Section VI, Figures 6-9).

:func:`plot_study` reads ``curves.csv``, ``trajectories.npz`` and ``bounds.json`` of a results
directory and writes every figure the report shows into its ``figures/`` folder: the learning
curves (:mod:`flexhdp.plotting.curves`), an automatic curriculum's active variables
(:mod:`flexhdp.plotting.decisions`, from ``decisions.csv``), each stored flight
(:mod:`flexhdp.plotting.flights`) and its animation (:mod:`flexhdp.plotting.animation`), and
the held-out figures (:mod:`flexhdp.plotting.held_out`, from ``held_out.npz``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from flexhdp._validation import check_bool
from flexhdp.paper import PAPER_YLIM
from flexhdp.plotting.animation import plot_animation
from flexhdp.plotting.curves import (
    check_ylim,
    plot_against_references,
    plot_greedy_against_references,
    plot_learning_curves,
    plot_memory_sizes,
)
from flexhdp.plotting.decisions import plot_active_variables
from flexhdp.plotting.flights import plot_motion, plot_time_histories
from flexhdp.plotting.held_out import plot_held_out_flights, plot_held_out_returns
from flexhdp.results import (
    BOUNDS,
    CONFIG,
    CURVES,
    DECISIONS,
    FIGURES_DIR,
    HELD_OUT,
    START_REFERENCES,
    TRAJECTORIES,
    curves_file,
    read_bounds,
    read_curves,
    read_decisions,
    read_held_out,
    read_start_references,
    read_study_config,
    read_trajectories,
)

__all__ = ["plot_study"]


def plot_study(
    results_dir: str | os.PathLike[str],
    *,
    ylim: tuple[float, float] | None = PAPER_YLIM,
    formats: Sequence[str] = ("png", "pdf"),
    animations: bool = True,
) -> list[Path]:
    """All figures of a results directory, into ``results_dir/figures``.

    Each flight of ``trajectories.npz`` (per agent, the final episode of the trial closest to
    the median) gets its motion and time-history figures and, with ``animations``, its GIF
    ``flight_<agent>.gif``. An agent with no stored flight (no trial recorded its final
    episode, or the study has no ``trajectories.npz``) gets none of the three.

    Parameters
    ----------
    results_dir : path-like
        Holds ``curves.csv`` and (optionally) ``trajectories.npz``.
    ylim : (float, float) or None
        y-range of the learning curves.
    formats : sequence of str
    animations : bool
        Also write each flight's GIF (a second or two per agent).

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
    check_ylim(ylim, "plot_study")
    check_bool(animations, "animations", "plot_study")
    root = Path(results_dir)
    curves_path = curves_file(root / CURVES)
    if not curves_path.is_file():
        raise FileNotFoundError(f"No {CURVES} in '{root}': is it a results directory?")
    curves = read_curves(curves_path)
    out = root / FIGURES_DIR
    paths: list[Path] = []
    if curves.agents:
        paths += plot_learning_curves(curves, out, ylim=ylim, formats=formats)
        paths += plot_memory_sizes(curves, out, formats=formats)
        refs = _references(root)
        if refs:
            paths += plot_against_references(curves, out, refs, formats=formats)
        noiseless = _references(root, noiseless=True)
        if noiseless:
            paths += plot_greedy_against_references(curves, out, noiseless, formats=formats)
        if (root / DECISIONS).is_file():  # an automatic curriculum's variables over episodes
            episodes = {a: int(curves.episodes(a).max()) for a in curves.agents}
            rows = read_decisions(root / DECISIONS)
            paths += plot_active_variables(rows, episodes, out, formats=formats)
    traj_path = root / TRAJECTORIES
    if traj_path.is_file():
        for flight in read_trajectories(traj_path):
            if {"x", "z", "theta"} <= set(flight.state_names):
                paths += plot_motion(flight, out, formats=formats)
            paths += plot_time_histories(flight, out, formats=formats)
            if animations:
                paths += plot_animation(flight, out)
    return paths + _held_out_figures(root, out, formats)


def _held_out_figures(root: Path, out: Path, formats: Sequence[str]) -> list[Path]:
    """The held-out figures (:mod:`flexhdp.plotting.held_out`); none without ``held_out.npz``."""
    if not (root / HELD_OUT).is_file():
        return []
    from flexhdp.config import config_from_dict
    from flexhdp.envs import make_from_config
    from flexhdp.held_out import start_distribution

    held = read_held_out(root / HELD_OUT)
    study = read_study_config(root / CONFIG)
    cached = read_start_references(root / START_REFERENCES)
    distributions, references, dts = {}, {}, {}
    for agent in held:
        cfg = config_from_dict(study["agents"][agent])
        env = make_from_config(cfg.env)
        try:
            assert cfg.evaluation is not None  # the agent flew held-out starts
            dist = start_distribution(env, cfg.evaluation)
            dts[agent] = float(getattr(env.unwrapped, "dt", float("nan")))
        finally:
            env.close()
        distributions[agent] = (dist.center, dist.spread)
        for refs in cached.values():
            if np.array_equal(np.asarray(refs["starts"]), held[agent].starts):
                names = {"pd": "PD law (same starts)", "optimal": "optimum per start"}
                references[agent] = {v: refs[k] for k, v in names.items() if refs.get(k)}
    paths = plot_held_out_returns(held, distributions, references, out, formats=formats)
    for agent, h in held.items():
        paths += plot_held_out_flights(h, dts[agent], out, formats=formats)
    return paths


def _references(root: Path, *, noiseless: bool = False) -> dict[str, float]:
    """Reference returns from ``bounds.json`` when the study has one task: do nothing, PD
    (``noiseless``: the PD controller itself; else the worst agent's PD under its training
    exploration) and optimal control."""
    path = root / BOUNDS
    if not path.is_file():
        return {}
    bounds = read_bounds(path)
    tasks = [t for t in bounds.get("tasks", {}).values() if "optimal" in t]
    if len(tasks) != 1:
        return {}
    refs = {"do nothing": float(tasks[0]["do_nothing"])}
    noisy = [e["median"] for e in bounds.get("exploration", {}).values() if "median" in e]
    if noiseless and tasks[0].get("pd") is not None:
        refs["PD controller"] = float(tasks[0]["pd"])
    elif noisy and not noiseless:
        refs["PD under training exploration (worst agent)"] = float(min(noisy))
    refs["optimal control"] = float(tasks[0]["optimal"])
    return refs
