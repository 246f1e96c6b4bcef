"""Final flights that pitch past 80 degrees: how many, and what it cost them.

A hovering policy needs a few degrees of pitch at most; a final training flight that goes (near)
vertical or flips loses altitude control and pays W_theta theta^2 on a large angle, which is
what separates the good and the failed trials of a bimodal return distribution. The section
reads ``flight_stats.csv``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.envs import find_spec
from flexhdp.report.summary import AgentSummary, format_return
from flexhdp.results import FLIGHT_STATS, read_flight_stats

__all__ = ["STEEP_PITCH", "attitude_section"]


#: A final flight that pitched beyond this [rad] went (near) vertical or flipped.
STEEP_PITCH = float(np.radians(80.0))


def _episode_length(cfg: Mapping[str, Any]) -> int | None:
    """Steps of an episode that stays in bounds: the env's ``max_episode_steps``.

    An episode that leaves the bounds learns from the step at the out-of-bounds state as well
    (:func:`flexhdp.training.train`), so it has at most one step more than this, when it leaves
    at the last transition; any other count means it ended early.
    """
    steps = cfg["env"].get("kwargs", {}).get("max_episode_steps")
    if steps is None:
        try:
            steps = find_spec(cfg["env"]["id"]).max_episode_steps
        except (TypeError, ValueError):
            return None
    return None if steps is None else int(steps)


def _is_quadrotor(cfg: Mapping[str, Any]) -> bool:
    return "Quadrotor" in str(cfg["env"]["id"])


def attitude_section(
    root: Path, study: Mapping[str, Any], summaries: Sequence[AgentSummary]
) -> list[str]:
    """How many final flights pitched the vehicle beyond 80 degrees, and what it cost.

    A hovering policy needs a few degrees of pitch at most; a flight that goes (near) vertical
    loses altitude control and pays W_theta theta^2 on a large angle. With the env's default
    unwrapped pitch such a vehicle can keep rotating; with the original implementation's folded
    pitch (``pitch = "folded"``, the paper presets) theta is folded back at 90 degrees.
    """
    path = root / FLIGHT_STATS
    if not path.is_file():
        return []
    stats = read_flight_stats(path)
    # a pitch angle only on the quadrotor (the pendulum's theta is its swing angle)
    vehicles = [a for a in summaries if _is_quadrotor(study["agents"][a.agent])]
    if "max_abs_theta" not in stats or not vehicles:
        return []
    lines = [
        "## Flights that pitch past 80 degrees",
        "",
        "Final training episode of every trial (from `flight_stats.csv`): how many pitched the "
        "vehicle beyond |theta| = 80 degrees at some step (near vertical or flipped; a hover "
        "needs a few degrees), and the median return of those and of the others.",
        "",
        "| Agent | Trials | Beyond 80 degrees | Median return, those | Median return, others "
        "| Ended early (out of bounds) |",
        "|---|---|---|---|---|---|",
    ]
    for a in vehicles:
        mask = (stats["agent"] == a.agent) & (stats["episode"] == a.episodes)
        if not np.any(mask):
            continue
        flipped = stats["max_abs_theta"][mask] > STEEP_PITCH
        ret = stats["return"][mask]
        length = _episode_length(study["agents"][a.agent])
        steps = stats["steps"][mask]
        # without a known episode length, the longest flight of the agent stands in for it
        early = int(np.sum(steps != (length if length is not None else np.max(steps))))
        med_f = float(np.median(ret[flipped])) if flipped.any() else None
        med_n = float(np.median(ret[~flipped])) if (~flipped).any() else None
        lines.append(
            f"| {a.agent} | {int(mask.sum())} | {int(flipped.sum())} | {format_return(med_f)} "
            f"| {format_return(med_n)} | {early} |"
        )
    lines.append("")
    return lines
