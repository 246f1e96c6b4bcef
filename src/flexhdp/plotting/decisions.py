"""The active variables of an automatic curriculum over the episodes (docs/future-work.md).

For each agent of ``decisions.csv`` (:mod:`flexhdp.mlac.auto_curriculum`), the share of its
trials in which each variable that is not always active is active, episode by episode: a try
shows as a band as wide as the try, a kept addition as a row that stays lit, a forgotten
variable as one that goes dark.
One row per variable, the share as a colour.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from flexhdp.plotting.files import save_figure
from flexhdp.results import active_at, active_names

__all__ = ["active_shares", "plot_active_variables"]


def active_shares(
    rows: Sequence[dict[str, Any]], agent: str, episodes: int
) -> dict[str, np.ndarray]:
    """Per variable, the share of ``agent``'s trials with it active in each episode (1-based,
    shape (episodes,)); only the variables that are inactive somewhere."""
    by_trial: dict[int, list[dict[str, Any]]] = {}
    for r in rows:
        if r["agent"] == agent:
            by_trial.setdefault(int(r["trial"]), []).append(r)
    if not by_trial:
        return {}
    sets = [active_at(trial_rows, episodes) for trial_rows in by_trial.values()]
    names: list[str] = []
    for labels in sets:
        for label in labels:
            for name in active_names(label):
                if name not in names:
                    names.append(name)
    out = {}
    for name in names:
        active = np.array([[name in active_names(label) for label in labels] for labels in sets])
        share = active.mean(axis=0)
        if np.any(share < 1.0):
            out[name] = share
    return out


def plot_active_variables(
    rows: Sequence[dict[str, Any]],
    episodes: dict[str, int],
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """``active_variables.<fmt>``: one panel per agent of ``episodes`` (agent -> episodes) that
    has decisions; nothing when none has."""
    agents = [a for a in episodes if any(r["agent"] == a for r in rows)]
    if not agents:
        return []
    fig = Figure(figsize=(7.0, 0.6 + 1.6 * len(agents)), layout="constrained")
    axes = fig.subplots(len(agents), 1, squeeze=False)[:, 0]
    image = None
    for ax, agent in zip(axes, agents, strict=True):
        n = episodes[agent]
        shares = active_shares(rows, agent, n)
        ax.set_title(f"{agent}: share of trials with each variable active", fontsize=9)
        if not shares:
            ax.text(
                0.5, 0.5, "only the starting variables, in every trial", ha="center",
                transform=ax.transAxes,
            )  # fmt: skip
            ax.set_xlim(0.5, n + 0.5)
            ax.set_yticks([])
            continue
        # one row per variable: curves of set membership would hide each other
        image = ax.imshow(
            np.array(list(shares.values())),
            aspect="auto",
            interpolation="nearest",
            cmap="viridis",
            vmin=0.0,
            vmax=1.0,
            extent=(0.5, n + 0.5, len(shares) - 0.5, -0.5),
        )
        ax.set_yticks(range(len(shares)), list(shares))
    if image is not None:
        fig.colorbar(image, ax=list(axes), label="share of trials", shrink=0.9)
    axes[-1].set_xlabel("episode")
    return save_figure(fig, out_dir, "active_variables", formats)
