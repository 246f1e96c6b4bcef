"""The report's generalisation table: each agent judged on the held-out starts.

For every agent whose trials flew the held-out starts (an ``[evaluation]`` table,
docs/generalisation.md), after its final episode:

* the held-out mean: the median over trials of each trial's mean return over the starts, with
  its [32nd, 68th] band, and its ratio to the PD law's mean and to the optimum's mean over the
  same starts (ratios of negative returns: 1 is as good as the reference, 2 loses twice as
  much);
* the worst start: the median over trials of each trial's worst start, and its ratios to the
  PD law's and the optimum's worst start;
* the share of flights out of bounds (over all trials and starts) and the trials with any
  crash;
* the greedy return of the headline table beside them: from s0, the paper's single start (on an
  env with random starts, from the one start each trial's greedy evaluation draws);
* the evaluation's cost: the share of the trials' wall time spent on the held-out flights.

The references from the same starts (:func:`flexhdp.reference.start_references`) take
seconds per start for the optimum, so they are computed once per task and start distribution
and cached in ``start_references.json`` (:func:`start_references_cached`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.config import config_from_dict
from flexhdp.held_out import held_out_starts
from flexhdp.reference import StartReferences, start_references
from flexhdp.report.summary import format_return
from flexhdp.results import (
    CONFIG,
    CURVES,
    FIGURES_DIR,
    START_REFERENCES,
    read_curves,
    read_start_references,
    read_study_config,
    write_start_references,
)

__all__ = ["generalisation_section", "generalisation_summary", "start_references_cached"]


def _key(cfg: Mapping[str, Any], *, with_interval: bool = False) -> str:
    """A set of held-out starts' key: the JSON of its env id, kwargs and ``[evaluation]`` table.

    The table's ``interval`` says when the starts are flown, not which they are, so it is left
    out: studies that differ only in it share their references. ``with_interval`` gives the key
    files written before this kept it under.
    """
    env = cfg["env"]
    table = dict(cfg["evaluation"])
    if not with_interval:
        table.pop("interval", None)
    return json.dumps(
        {"id": env["id"], "kwargs": env.get("kwargs", {}), "evaluation": table}, sort_keys=True
    )


def _cached_entry(cached: Mapping[str, Any], cfg: Mapping[str, Any]) -> str:
    """The key ``cached`` holds ``cfg``'s references under: today's, else the older one."""
    key = _key(cfg)
    legacy = _key(cfg, with_interval=True)
    return legacy if key not in cached and legacy in cached else key


def start_references_cached(
    results_dir: str | os.PathLike[str], *, optimal: bool = True
) -> dict[str, StartReferences]:
    """The references from each agent's held-out starts, cached in ``start_references.json``.

    Returns
    -------
    dict of str to StartReferences
        Per agent with an ``[evaluation]`` table (agents with the same env and table share one).
    """
    root = Path(results_dir)
    study = read_study_config(root / CONFIG)
    path = root / START_REFERENCES
    # a cache of another format version reads as none, and is written again in this one
    cached = read_start_references(path)
    changed = False
    out: dict[str, StartReferences] = {}
    for agent, cfg in study["agents"].items():
        if "evaluation" not in cfg:
            continue
        key = _cached_entry(cached, cfg)
        if key not in cached or (optimal and cached[key].get("optimal") is None):
            starts = held_out_starts(config_from_dict(cfg))
            env = cfg["env"]
            refs = start_references(env["id"], env.get("kwargs", {}), starts, optimal=optimal)
            cached[key] = refs.to_dict()
            changed = True
        out[agent] = StartReferences.from_dict(cached[key])
    if changed:
        write_start_references(path, cached)
    return out


def _ratio(value: float, reference: Any) -> float | None:
    """``value / reference`` for negative returns (None without a reference)."""
    if reference is None or reference == 0.0 or not math.isfinite(value):
        return None
    return float(value / reference)


def _agent(curves: Any, agent: str, refs: StartReferences | None) -> dict[str, Any] | None:
    mean = curves.matrix(agent, "held_out_mean")
    if mean.size == 0 or not np.any(np.isfinite(mean[:, -1])):
        return None
    final = mean[:, -1]
    worst = curves.matrix(agent, "held_out_worst")[:, -1]
    oob = curves.matrix(agent, "held_out_out_of_bounds")[:, -1]
    greedy = curves.matrix(agent, "greedy_return")[:, -1]
    wall = float(np.sum(curves.matrix(agent, "wall_time_s")))
    spent = float(np.sum(curves.matrix(agent, "evaluation_time_s")))
    low, med, high = (float(v) for v in np.percentile(final, [32.0, 50.0, 68.0]))
    row: dict[str, Any] = {
        "agent": agent,
        "trials": int(final.size),
        "held_out_mean_median": med,
        "held_out_mean_low": low,
        "held_out_mean_high": high,
        "worst_start_median": float(np.median(worst)),
        "out_of_bounds_share": float(np.mean(oob)),
        "trials_with_a_crash": int(np.sum(oob > 0.0)),
        "greedy_s0_median": float(np.median(greedy)) if np.any(np.isfinite(greedy)) else None,
        "evaluation_cpu_share": spent / wall if wall > 0.0 else None,
    }
    if refs is not None:
        pd_mean = None if refs.pd is None else float(np.mean(refs.pd))
        opt_mean = None if refs.optimal is None else float(np.mean(refs.optimal))
        worst_of = {
            name: None if r is None else float(np.min(r))
            for name, r in (("pd", refs.pd), ("optimal", refs.optimal))
        }
        row.update(
            ratio_to_pd=_ratio(med, pd_mean),
            ratio_to_optimal=_ratio(med, opt_mean),
            worst_ratio_to_pd=_ratio(row["worst_start_median"], worst_of["pd"]),
            worst_ratio_to_optimal=_ratio(row["worst_start_median"], worst_of["optimal"]),
        )
    return row


def generalisation_summary(
    results_dir: str | os.PathLike[str], *, references: bool = True
) -> dict[str, Any] | None:
    """The generalisation table's numbers (``summary.json``'s ``generalisation``), or None
    where no agent flew held-out starts."""
    root = Path(results_dir)
    study = read_study_config(root / CONFIG)
    if not any("evaluation" in cfg for cfg in study["agents"].values()):
        return None
    curves = read_curves(root / CURVES)
    refs = start_references_cached(root) if references else {}
    rows = [
        row
        for agent in curves.agents
        if (row := _agent(curves, agent, refs.get(agent))) is not None
    ]
    if not rows:
        return None
    references_rows: dict[str, dict[str, Any]] = {}
    for agent, r in refs.items():
        for name in ("do_nothing", "pd", "optimal"):
            returns = getattr(r, name)
            if returns is None:
                continue
            crashed = getattr(r, f"{name}_out_of_bounds")
            references_rows.setdefault(_key(study["agents"][agent]), {})[name] = {
                "mean": float(np.mean(returns)),
                "worst": float(np.min(returns)),
                "out_of_bounds_share": float(np.mean(crashed)),
                "starts": int(returns.size),
            }
    return {"agents": rows, "references": references_rows}


def _cell(value: float | None, digits: int = 2) -> str:
    return "—" if value is None else f"{value:.{digits}f}x"


def _figures(root: Path | None, agents: list[str]) -> list[str]:
    """Links to the held-out figures that :func:`flexhdp.plotting.plot_study` drew."""
    if root is None:
        return []
    captions = {
        "held_out_returns": "Each held-out start's return after the final episode (median "
        "and band over trials) against its offset from s0, beside the PD law and the optimum "
        "from the same starts.",
        **{
            f"held_out_flights_{a}": f"{a}: one trial's greedy flights from every held-out "
            "start (the trial whose held-out mean is closest to the median); red: out of bounds."
            for a in agents
        },
    }
    out = []
    for stem, caption in captions.items():
        png = Path(FIGURES_DIR) / f"{stem}.png"
        if (root / png).is_file():
            out += ["", f"![{caption}]({png.as_posix()})", "", f"*{caption}*"]
    return out


def generalisation_section(
    summary: Mapping[str, Any] | None, root: str | os.PathLike[str] | None = None
) -> list[str]:
    """The report's section for :func:`generalisation_summary` (with the held-out figures of
    ``root``); none without one."""
    if not summary:
        return []
    lines = [
        "",
        "## Generalisation: the greedy policy from held-out starts",
        "",
        "After the final episode each trial's greedy policy is flown from the held-out starts "
        "(the same for every trial and agent, never trained from; docs/generalisation.md). "
        "Held-out mean: median [32nd, 68th] over trials of each trial's mean return over the "
        "starts; worst start: median over trials of each trial's worst start; ratios divide "
        "by the reference's mean (its worst start) over the same starts, so 1.00x is as good "
        "as the reference and 2.00x loses twice as much. 'Greedy return (one start)' is the "
        "headline's: from s0, or where the env draws its starts at random, from the one start "
        "each trial's greedy evaluation draws.",
        "",
        "| Agent | Trials | Held-out mean | x PD | x optimum | Worst start | x PD's worst "
        "| x optimum's worst "
        "| Flights out of bounds | Trials with a crash | Greedy return (one start) "
        "| Evaluation's share of the wall time |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary["agents"]:
        share = r.get("evaluation_cpu_share")
        lines.append(
            f"| {r['agent']} | {r['trials']} | {format_return(r['held_out_mean_median'])} "
            f"[{format_return(r['held_out_mean_low'])}, {format_return(r['held_out_mean_high'])}]"
            f" | {_cell(r.get('ratio_to_pd'))} | {_cell(r.get('ratio_to_optimal'))} "
            f"| {format_return(r['worst_start_median'])} | {_cell(r.get('worst_ratio_to_pd'))} "
            f"| {_cell(r.get('worst_ratio_to_optimal'))} "
            f"| {r['out_of_bounds_share']:.1%} | {r['trials_with_a_crash']} of {r['trials']} "
            f"| {format_return(r['greedy_s0_median'])} "
            f"| {'—' if share is None else f'{share:.1%}'} |"
        )
    shown: list[list[str]] = []
    for key, refs in summary.get("references", {}).items():
        block = _references_block(json.loads(key), refs)
        # agents whose envs differ only in how training starts (random_start) fly the same
        # held-out starts: their references are one table, shown once
        if block not in shown:
            shown.append(block)
            lines += block
    agents = [r["agent"] for r in summary["agents"]]
    return [*lines, *_figures(None if root is None else Path(root), agents), ""]


def _references_block(task: dict[str, Any], refs: dict[str, Any]) -> list[str]:
    """The references' table of one set of held-out starts."""
    ev = task["evaluation"]
    lines = [
        "",
        f"References from the same {next(iter(refs.values()))['starts']} starts "
        f"({task['id']}, {ev.get('distribution', 'normal')} spread "
        f"{ev.get('spread', 'of the env (start_std)')}, seed {ev.get('seed', 0)}):",
        "",
        "| Reference | Mean | Worst start | Flights out of bounds |",
        "|---|---|---|---|",
    ]
    names = {"do_nothing": "Do nothing", "pd": "PD law", "optimal": "Optimum per start"}
    for name, r in refs.items():
        lines.append(
            f"| {names[name]} | {format_return(r['mean'])} | {format_return(r['worst'])} "
            f"| {r['out_of_bounds_share']:.1%} |"
        )
    return lines
