"""Convergence plot of a tuning run: best objective against evaluations, from history files.

Like every figure in flexhdp, the plot reads result files only and never re-runs training. A run
whose Gaussian process saw the symlog warp (``--warp symlog``) is drawn on a symlog axis, the
scale on which it was optimised: on a linear one, the crashes at -15,000 flatten the
differences between the good candidates that the search was about.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

__all__ = ["plot_convergence", "read_objectives", "read_warp"]


def read_objectives(history_path: str | Path) -> tuple[np.ndarray, list[str]]:
    """Objectives (``nan`` for failures), shape (n_evaluations,), and their sources."""
    values: list[float] = []
    sources: list[str] = []
    for line in Path(history_path).read_text(encoding="utf-8").splitlines():
        if not line.strip():
            continue
        record = json.loads(line)
        if record.get("kind") != "evaluation":
            continue
        objective = record.get("objective")
        values.append(math.nan if objective is None else float(objective))
        sources.append(str(record.get("source", "")))
    return np.asarray(values, dtype=np.float64), sources


def read_warp(history_path: str | Path) -> str:
    """The ``warp`` of a history's settings ("none" when its header has none)."""
    with Path(history_path).open(encoding="utf-8") as f:
        header = json.loads(f.readline() or "{}")
    return str(header.get("settings", {}).get("warp", "none"))


def _best_so_far(values: np.ndarray) -> np.ndarray:
    filled = np.where(np.isnan(values), -np.inf, values)
    best = np.maximum.accumulate(filled) if filled.size else filled
    return np.where(np.isinf(best), np.nan, best)


def plot_convergence(
    histories: str | Path | Mapping[str, str | Path],
    path: str | Path,
    *,
    title: str | None = None,
) -> Path:
    """Draw the best objective so far against the evaluation number and save it as PNG.

    Parameters
    ----------
    histories : path or dict of label -> path
        One history file, or several (the fair protocol draws both agents in one figure).
    path : str or Path
        Output image (``.png``).
    title : str, optional
        Figure title.

    Returns
    -------
    Path
        The written image.
    """
    # Deferred: matplotlib is only needed once a run has finished, and is slow to import.
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, MaxNLocator, SymmetricalLogLocator

    runs = {"": histories} if isinstance(histories, str | Path) else dict(histories)
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for i, (label, history) in enumerate(runs.items()):
        values, sources = read_objectives(history)
        x = np.arange(1, values.size + 1)
        colour = f"C{i}"
        ax.step(x, _best_so_far(values), where="post", color=colour, label=f"{label} best".strip())
        explored = np.array([s != "expected-improvement" for s in sources], dtype=bool)
        if explored.size:
            ax.scatter(x[explored], values[explored], s=14, marker="s", color=colour, alpha=0.35)
            ax.scatter(x[~explored], values[~explored], s=14, marker="o", color=colour, alpha=0.6)
    ax.plot([], [], "ks", alpha=0.35, label="start / random")
    ax.plot([], [], "ko", alpha=0.6, label="expected improvement")
    warped = any(read_warp(h) == "symlog" for h in runs.values())
    if warped:
        # symlog's linear zone: |y| < 1, below any return of a task (and the warp's own knee)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.yaxis.set_major_locator(SymmetricalLogLocator(base=10, linthresh=1.0, subs=(1, 2, 5)))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:,.0f}"))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("Evaluation [-]")
    ax.set_ylabel("Objective (maximised) [-]" + (", symlog scale" if warped else ""))
    ax.set_title(title or "Bayesian optimisation convergence")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(out)
    return out
