"""Files a tuning run leaves behind: the best preset, the space used and the summaries.

The best parameters are written as a *full* configuration TOML (``best.toml``), so that
``flexhdp experiment`` and :func:`flexhdp.config.load_config` take it like any preset. All files
are written to a temporary sibling and renamed into place.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import tomli_w

from flexhdp.config import ExperimentConfig, config_to_dict
from flexhdp.results import atomic_write_text
from flexhdp.tuning.history import EvaluationRecord, TuningResult
from flexhdp.tuning.objective import ObjectiveSpec
from flexhdp.tuning.space import SearchSpace

__all__ = ["write_best_preset", "write_comparison", "write_space", "write_summary"]


def write_best_preset(
    base: ExperimentConfig, space: SearchSpace, best: EvaluationRecord, path: Path
) -> None:
    """Write ``base`` with ``best.params`` applied as a full preset TOML.

    The preset's ``name`` becomes ``<base name>-tuned``.
    """
    data: dict[str, Any] = config_to_dict(space.apply(base, best.params))
    data["name"] = f"{data['name']}-tuned"
    header = (
        f"# Tuned by Bayesian optimisation (evaluation #{best.index}, objective "
        f"{best.objective:.6g}).\n# Tuned values:\n"
        + "".join(f"#   {k} = {_fmt(v)}\n" for k, v in best.params.items())
    )
    atomic_write_text(path, header + tomli_w.dumps(data))


def write_space(space: SearchSpace, path: Path) -> None:
    """Write the search space used (reloadable with :func:`flexhdp.tuning.load_space`)."""
    data = space.to_dict()
    if not data["description"]:
        del data["description"]
    atomic_write_text(path, tomli_w.dumps(data))


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _current(config: ExperimentConfig, space: SearchSpace) -> dict[str, str]:
    """The configuration's own value of each parameter, as text ('mixed' if keys differ)."""
    out = {}
    for name, values in space.config_values(config).items():
        texts = {"unset" if v is None else _fmt(v) for v in values}
        out[name] = texts.pop() if len(texts) == 1 else "mixed"
    return out


def _objective_text(value: float) -> str:
    return f"{value:.6g}" if math.isfinite(value) else "failed"


def summary_lines(
    result: TuningResult,
    space: SearchSpace,
    objective: ObjectiveSpec,
    config: ExperimentConfig,
    *,
    trials: int,
) -> list[str]:
    """Markdown lines describing one tuning run."""
    records = result.records
    n_failed = sum(1 for r in records if not math.isfinite(r.objective))
    wall = sum(r.wall_time for r in records)
    lines = [
        f"- configuration: `{config.name}`, {config.episodes} episodes per trial",
        f"- objective: {objective.describe()}",
        f"- budget: {len(records)} evaluations x {trials} trials x {config.episodes} episodes "
        f"({n_failed} failed evaluations); evaluation wall time {wall:.0f} s",
    ]
    start = next((r for r in records if r.source == "start"), None)
    if start is not None:
        lines.append(
            f"- starting point (the configuration's values): {_objective_text(start.objective)}"
        )
    elif space.values_in(config) is None:
        lines.append("- starting point: not evaluated (the configuration lies outside the space)")
    best = result.best
    if best is None:
        lines.append("- best: none (every evaluation failed)")
        return lines
    lines.append(
        f"- best: {_objective_text(best.objective)} at evaluation #{best.index} ({best.source})"
    )
    lines += ["", "| parameter | configuration | best found | range |", "|---|---|---|---|"]
    current = _current(config, space)
    for p in space.parameters:
        scale = ", log" if p.log else ""
        span = " / ".join(p.choices) if p.is_choice else f"[{_fmt(p.low)}, {_fmt(p.high)}]{scale}"
        lines.append(f"| {p.name} | {current[p.name]} | {_fmt(best.params[p.name])} | {span} |")
    return lines


def write_summary(
    path: Path,
    result: TuningResult,
    space: SearchSpace,
    objective: ObjectiveSpec,
    config: ExperimentConfig,
    *,
    trials: int,
) -> None:
    """Write ``summary.md`` of one tuning run."""
    title = f"# Tuning summary: {config.name}"
    body = summary_lines(result, space, objective, config, trials=trials)
    atomic_write_text(path, "\n".join([title, "", *body]) + "\n")


def write_comparison(
    path: Path,
    runs: Sequence[tuple[str, TuningResult, SearchSpace, ExperimentConfig]],
    objective: ObjectiveSpec,
    *,
    trials: int,
    seed: int,
) -> str:
    """Write the side-by-side markdown of the fair protocol and return its text.

    One table compares the agents' best objectives; one table per agent lists its tuned values
    against the configuration's own.
    """
    lines = [
        "# Fair tuning comparison",
        "",
        "Both agents were tuned with the same objective, evaluation budget, trial seeds and "
        "proposal seed (paper Section V.C).",
        "",
        f"- objective: {objective.describe()}",
        f"- seed: {seed}, trials per evaluation: {trials}",
        "",
        "| agent | evaluations | start | best | best at |",
        "|---|---|---|---|---|",
    ]
    for name, result, _space, _config in runs:
        start = next((r for r in result.records if r.source == "start"), None)
        best = result.best
        lines.append(
            f"| {name} | {len(result.records)} | "
            f"{_objective_text(start.objective) if start else '-'} | "
            f"{_objective_text(best.objective) if best else 'failed'} | "
            f"{'#' + str(best.index) if best else '-'} |"
        )
    for name, result, space, config in runs:
        lines += ["", f"## {name}", ""]
        lines += summary_lines(result, space, objective, config, trials=trials)
    text = "\n".join(lines) + "\n"
    atomic_write_text(path, text)
    return text
