"""The reference returns of every task in a study, computed once and cached in ``bounds.json``.

The references themselves (doing nothing, the best PD controller, optimal control, and the PD
controller under each agent's final exploration) come from :mod:`flexhdp.reference`; a task
without a PD controller (the motor pendulum) has null ``pd`` and ``pd_gains`` and no
exploration reference. This module decides which tasks and exploration settings a study needs
and keeps the cache. A task is keyed by the JSON of its env id and kwargs (:func:`task_key`), so
agents on one task share its references.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from flexhdp.reference import exploration_reference, task_bounds
from flexhdp.results import BOUNDS, CONFIG, read_bounds, read_study_config, write_bounds

__all__ = ["compute_bounds", "task_key"]


def task_key(env_id: str, env_kwargs: Mapping[str, Any]) -> str:
    """The key of a task in ``bounds.json``: the JSON of its env id and kwargs."""
    return json.dumps({"id": env_id, "kwargs": dict(env_kwargs)}, sort_keys=True)


def compute_bounds(results_dir: str | os.PathLike[str], *, force: bool = False) -> dict[str, Any]:
    """Reference returns of every task in a study, cached in ``bounds.json``.

    Parameters
    ----------
    results_dir : path-like
        A results directory with ``config.toml``.
    force : bool
        Recompute even if ``bounds.json`` holds the task.

    Returns
    -------
    dict
        ``{"tasks": {task key: TaskBounds.to_dict() or {"error": message}}}``; the key is the
        JSON of the env id and kwargs.
    """
    root = Path(results_dir)
    study = read_study_config(root / CONFIG)
    path = root / BOUNDS
    cached: dict[str, Any] = {"tasks": {}}
    if path.is_file() and not force:
        cached = read_bounds(path)
        cached.setdefault("tasks", {})
    changed = False
    for cfg in study["agents"].values():
        env_id = cfg["env"]["id"]
        kwargs = cfg["env"].get("kwargs", {})
        key = task_key(env_id, kwargs)
        if key in cached["tasks"]:
            continue
        try:
            cached["tasks"][key] = task_bounds(env_id, kwargs).to_dict()
        except ValueError as exc:  # e.g. a non-quadratic reward: no reference, but a report
            cached["tasks"][key] = {"error": str(exc)}
        changed = True
    explore = cached.setdefault("exploration", {})
    for agent, cfg in study["agents"].items():
        if "baseline" in cfg:
            # the PD-under-exploration reference imitates MLAC's exploration (every j-th step
            # perturbed), which a baseline's algorithm does not have
            continue
        b = cached["tasks"].get(task_key(cfg["env"]["id"], cfg["env"].get("kwargs", {})), {})
        settings = _final_exploration(cfg)
        # no PD controller (the pendulum, or a task whose references failed): no exploration
        # reference either, as it is that controller under noise
        if b.get("pd_gains") is None or explore.get(agent, {}).get("settings") == settings:
            continue
        try:
            ref = exploration_reference(
                cfg["env"]["id"],
                cfg["env"].get("kwargs", {}),
                pd_gains=tuple(b["pd_gains"]),
                interval=settings["interval"],
                exploration_fraction=settings["exploration_fraction"],
                active_actions=settings["actions"],
            )
        except ValueError as exc:
            ref = {"error": str(exc)}
        explore[agent] = {"settings": settings, **ref}
        changed = True
    if changed:
        write_bounds(path, cached)
    return cached


def _final_exploration(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Exploration interval j, fraction and active actions of a config's last phase."""
    cur = cfg["curriculum"]
    interval = int(cur.get("exploration_interval", 2))
    actions = list(cur["actions"])
    for phase in cur.get("phases", []):
        if phase.get("exploration_interval") is not None:
            interval = int(phase["exploration_interval"])
        for change in phase.get("changes", []):
            if change["op"] == "add_action" and change["variable"] not in actions:
                actions.append(change["variable"])
            elif change["op"] == "remove_action" and change["variable"] in actions:
                actions.remove(change["variable"])
    return {
        "interval": interval,
        "exploration_fraction": float(cfg["agent"].get("exploration_fraction", 1.0 / 3.0)),
        "actions": actions,
    }
