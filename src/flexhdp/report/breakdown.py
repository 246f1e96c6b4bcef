"""Where the reward is lost: a flight's return split into the terms of paper eq. 18.

Each weighted state contributes -1/2 W_i e_i^2 and each weighted action -1/2 W_j a_j^2 per
step; the terms of the stored flights (and of the optimal open-loop flight from
``bounds.json``) add up to their returns and show which variable costs an agent its reward.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.report.bounds import task_key
from flexhdp.report.summary import format_return
from flexhdp.results import TRAJECTORIES, Flight, read_trajectories

__all__ = ["breakdown_section", "cost_breakdown"]


def cost_breakdown(
    flight: Flight, reward: Mapping[str, Any], *, executed: bool = False
) -> dict[str, float]:
    """Split a flight's return into the terms of eq. 18, one per weighted variable.

    Parameters
    ----------
    flight : Flight
    reward : mapping
        ``s_desired``, ``Ws``, ``Wa``, ``state_names``, ``action_names`` (as in ``bounds.json``).
    executed : bool
        Charge the executed actions (a baseline's training return counts the rewards of what
        it executed) rather than the policy's unperturbed ones (MLAC's training return).

    Returns
    -------
    dict of str to float
        Variable name -> sum over the steps of -1/2 W_i e_i^2 (states) or -1/2 W_j a_j^2
        (actions, those the training return counts); variables with zero weight are left out.
        The values add up to the flight's return.
    """
    s_names = list(reward["state_names"])
    a_names = list(reward["action_names"])
    states = flight.states[: flight.policy_actions.shape[0]]
    idx_s = [list(flight.state_names).index(n) for n in s_names]
    idx_a = [list(flight.action_names).index(n) for n in a_names]
    err = np.asarray(reward["s_desired"])[None, :] - states[:, idx_s]
    out: dict[str, float] = {}
    for i, name in enumerate(s_names):
        if reward["Ws"][i] != 0.0:
            out[name] = float(-0.5 * reward["Ws"][i] * np.sum(err[:, i] ** 2))
    acts = (flight.actions if executed else flight.policy_actions)[: states.shape[0], idx_a]
    for j, name in enumerate(a_names):
        if reward["Wa"][j] != 0.0:
            out[name] = float(-0.5 * reward["Wa"][j] * np.sum(acts[:, j] ** 2))
    return out


def breakdown_section(
    root: Path, study: Mapping[str, Any], refs: Mapping[str, Any] | None
) -> list[str]:
    """Where the stored flights (and the optimal one) lose their reward."""
    path = root / TRAJECTORIES
    if not refs or not path.is_file():
        return []
    rows: list[tuple[str, float, dict[str, float]]] = []
    optimal_rows: list[tuple[str, float, dict[str, float]]] = []
    seen: set[str] = set()
    names: list[str] = []
    for flight in read_trajectories(path):
        cfg = study["agents"].get(flight.agent)
        if cfg is None:
            continue
        b = refs.get("tasks", {}).get(task_key(cfg["env"]["id"], cfg["env"].get("kwargs", {})))
        if not b or "reward" not in b:
            continue
        terms = cost_breakdown(flight, b["reward"], executed="baseline" in cfg)
        names = list(terms)
        label = f"{flight.agent}, trial {flight.trial}, episode {flight.episode}"
        rows.append((label, flight.episode_return, terms))
        key = task_key(cfg["env"]["id"], cfg["env"].get("kwargs", {}))
        if "optimal_states" in b and key not in seen:
            seen.add(key)
            acts = np.asarray(b["optimal_actions"], dtype=np.float64)
            best = Flight(
                "optimal",
                0,
                0,
                np.asarray(b["optimal_states"], dtype=np.float64),
                acts,
                acts,
                tuple(b["reward"]["state_names"]),
                tuple(b["reward"]["action_names"]),
                flight.dt,
                float(b["optimal"]),
            )
            optimal_rows.append(
                (
                    f"optimal control ({cfg['env']['id']})",
                    best.episode_return,
                    cost_breakdown(best, b["reward"]),
                )
            )
    rows += optimal_rows
    if not rows:
        return []
    lines = [
        "## Where the reward is lost",
        "",
        "The return of each stored flight split into the terms of eq. 18 (sum over the steps "
        "of -1/2 W e^2 per state, -1/2 W a^2 per action with the actions the training return "
        "counts: MLAC's unperturbed policy actions, a baseline's executed ones); the terms add "
        "up to the return.",
        "",
        "| Flight | Return | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for label, ret, terms in rows:
        cells = " | ".join(format_return(terms.get(n)) for n in names)
        lines.append(f"| {label} | {format_return(ret)} | {cells} |")
    lines.append("")
    return lines
