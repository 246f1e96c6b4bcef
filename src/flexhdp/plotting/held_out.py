"""The held-out figures: return against start offset, and the flights from the held-out starts.

* ``held_out_returns``: each held-out start's return after the final episode (median over
  trials, with the [32nd, 68th] band as a bar) against the start's offset from s0, measured in
  spreads: ||(s - center) / spread|| over the states with a spread; the PD law and the optimum
  per start beside them where ``start_references.json`` holds them. A controller's cost grows
  smoothly with the offset; a memorised trajectory's jumps once the start leaves its tube.
* ``held_out_flights_<agent>``: one trial's greedy flights from every held-out start (the trial
  whose held-out mean is closest to the median), crashed flights in red.

Both read only the results files (``held_out.npz``, ``start_references.json``) and the study's
config (for the start distribution's center and spread).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from flexhdp.plotting.files import save_figure
from flexhdp.results import HeldOutResults

__all__ = ["plot_held_out_flights", "plot_held_out_returns", "start_offsets"]

#: The states drawn in the flights figure, in order of preference (at most three).
_FLIGHT_STATES = ("z", "x", "theta", "y", "phi", "thetadot")


def start_offsets(
    starts: NDArray[np.float64], center: NDArray[np.float64], spread: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Each start's offset from ``center`` in spreads (the states with a spread > 0)."""
    used = spread > 0.0
    if not np.any(used):
        return np.zeros(starts.shape[0])
    return np.asarray(np.linalg.norm((starts[:, used] - center[used]) / spread[used], axis=1))


def plot_held_out_returns(
    held: Mapping[str, HeldOutResults],
    distributions: Mapping[str, tuple[NDArray[np.float64], NDArray[np.float64]]],
    references: Mapping[str, Mapping[str, NDArray[np.float64]]],
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """``held_out_returns``: return per start against its offset, every agent and reference.

    ``distributions`` maps an agent to its (center, spread); ``references`` an agent to
    ``{"PD law": returns, "optimum": returns}`` from the same starts (either may be empty).
    """
    agents = [a for a in held if a in distributions]
    if not agents:
        return []
    fig = Figure(figsize=(7.0, 4.5))
    ax = fig.add_subplot()
    drawn_refs: set[str] = set()
    for agent in agents:
        h = held[agent]
        offsets = start_offsets(h.starts, *distributions[agent])
        low, med, high = np.percentile(h.returns, [32.0, 50.0, 68.0], axis=0)
        order = np.argsort(offsets)
        ax.errorbar(
            offsets[order],
            med[order],
            yerr=[med[order] - low[order], high[order] - med[order]],
            fmt="o",
            ms=4,
            capsize=2,
            label=f"{agent} (median over {h.returns.shape[0]} trials)",
        )
        for name, returns in references.get(agent, {}).items():
            if name in drawn_refs:
                continue
            drawn_refs.add(name)
            marker = "+" if name.startswith("PD") else "x"
            ax.plot(offsets, np.asarray(returns), marker, ls="none", ms=7, label=name)
    ax.set_yscale("symlog", linthresh=100.0)
    ax.set_xlabel("start offset from s0 [spreads]")
    ax.set_ylabel("greedy return after the final episode")
    ax.set_title("Held-out starts: return against start offset")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, out_dir, "held_out_returns", formats)


def _flight_states(names: Sequence[str]) -> list[int]:
    picked = [list(names).index(n) for n in _FLIGHT_STATES if n in names][:3]
    return picked or list(range(min(2, len(names))))


def plot_held_out_flights(
    h: HeldOutResults,
    dt: float,
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """``held_out_flights_<agent>``: one trial's flights from every held-out start."""
    if h.flights.size == 0:
        return []
    states = _flight_states(h.state_names)
    fig = Figure(figsize=(7.0, 2.2 * len(states)))
    axes = fig.subplots(len(states), 1, sharex=True, squeeze=False)[:, 0]
    step = dt if np.isfinite(dt) and dt > 0 else 1.0
    t = np.arange(h.flights.shape[1]) * step
    row = int(np.flatnonzero(h.trials == h.flight_trial)[0]) if h.flight_trial in h.trials else 0
    for i in range(h.flights.shape[0]):
        crashed = bool(h.crashes[row, i])
        for ax, j in zip(axes, states, strict=True):
            ax.plot(
                t,
                h.flights[i, :, j],
                color="tab:red" if crashed else "tab:blue",
                lw=1.0 if crashed else 0.6,
                alpha=0.9 if crashed else 0.5,
            )
    for ax, j in zip(axes, states, strict=True):
        ax.set_ylabel(h.state_names[j])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]" if step != 1.0 else "step")
    n_crash = int(np.sum(h.crashes[row]))
    axes[0].set_title(
        f"{h.agent}, trial {h.flight_trial}: greedy flights from {h.flights.shape[0]} "
        f"held-out starts ({n_crash} out of bounds, red)"
    )
    return save_figure(fig, out_dir, f"held_out_flights_{h.agent}", formats)
