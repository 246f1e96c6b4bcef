"""Performance profiles: the share of each agent's trials that score above each return.

The figure of Agarwal et al. (NeurIPS 2021): for every threshold tau on the x-axis, the share
of an agent's trials whose return is above tau, with a pointwise 95 % stratified-bootstrap band.
A curve that lies above another everywhere is better at every level of performance, not only in
one summary number. One panel per metric (the greedy return after the final episode, the mean of
the last 10 training returns, the held-out mean where measured). The profiles themselves are
computed by :func:`flexhdp.comparison.reliable.performance_profile` (by the report, which may
import both parts); this module only draws what it is given.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from numpy.typing import NDArray

from flexhdp.plotting.files import save_figure

__all__ = ["PROFILE_FIGURE", "Profile", "plot_performance_profiles"]

#: The figure's file stem under ``figures/``.
PROFILE_FIGURE = "performance_profiles"

_COLORS = tuple(colormaps["tab10"](k) for k in range(10))


class Profile(Protocol):
    """What a panel draws of one agent (:class:`flexhdp.comparison.reliable.PerformanceProfile`)."""

    @property
    def taus(self) -> NDArray[np.float64]: ...
    @property
    def share(self) -> NDArray[np.float64]: ...
    @property
    def low(self) -> NDArray[np.float64]: ...
    @property
    def high(self) -> NDArray[np.float64]: ...


def plot_performance_profiles(
    panels: Mapping[str, Mapping[str, Profile]],
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """``figures/performance_profiles.<fmt>``: one panel per metric, one curve per agent.

    Parameters
    ----------
    panels : mapping of str to mapping of str to Profile
        Metric title -> agent -> its profile (the same thresholds for every agent of a panel).
    out_dir : path-like
    formats : sequence of str

    Returns
    -------
    list of Path
        The files written; none when ``panels`` is empty.
    """
    if not panels:
        return []
    fig = Figure(figsize=(5.2 * len(panels), 4.2))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    agents = list(dict.fromkeys(a for profiles in panels.values() for a in profiles))
    for ax, (title, profiles) in zip(axes, panels.items(), strict=True):
        for agent, p in profiles.items():
            color: Any = _COLORS[agents.index(agent) % len(_COLORS)]
            ax.fill_between(p.taus, p.low, p.high, color=color, alpha=0.18, linewidth=0)
            ax.plot(p.taus, p.share, color=color, linewidth=1.4, label=agent)
        ax.set_xscale("symlog", linthresh=10.0)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("Return tau (symmetric log scale) [-]")
        ax.set_ylabel("Share of trials with return > tau")
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Performance profiles with 95 % stratified-bootstrap bands", fontsize=11)
    return save_figure(fig, out_dir, PROFILE_FIGURE, formats)
