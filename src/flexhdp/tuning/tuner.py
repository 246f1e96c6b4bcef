"""The tuning loop: propose, evaluate, record, resume (paper Section V.C).

:func:`tune` runs Bayesian optimisation of any objective over a :class:`SearchSpace`:

1. evaluation 0 is the starting point (the preset's own values) when one is given;
2. the next ``initial`` evaluations are uniform random points of the space;
3. every further one maximises expected improvement under a Gaussian process fitted to all
   evaluations so far (:mod:`flexhdp.tuning.optimiser`).

After every evaluation the history file is rewritten atomically, so a killed run started again
with the same settings continues where it stopped and proposes what the uninterrupted run would
have proposed (the proposals are pure functions of the history, the seed and the index). A
training evaluation also keeps each finished trial's score (:mod:`flexhdp.tuning.evaluator`),
so a kill loses only the trials then running.

:func:`tune_config` is the training objective: each candidate configuration is trained for the
same ``trials`` seeds (derived from the tuning seed, identical for every candidate and for every
agent tuned with that seed) through the experiment runner's parallel executor
:func:`flexhdp.experiment.parallel.map_trials`, so a Dask cluster speeds tuning up as well.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp._validation import check_choice, check_instance, check_int, check_real
from flexhdp.config import EvaluationConfig, ExperimentConfig, config_to_dict
from flexhdp.tuning.convergence import plot_convergence
from flexhdp.tuning.evaluator import PENDING_FILE, Evaluator, make_training_evaluator
from flexhdp.tuning.export import write_best_preset, write_space, write_summary
from flexhdp.tuning.history import EvaluationRecord, TuningHistory, TuningResult
from flexhdp.tuning.objective import EvaluationOutcome, ObjectiveSpec
from flexhdp.tuning.optimiser import (
    WARPS,
    optimiser_random_state,
    propose_expected_improvement,
    propose_random,
)
from flexhdp.tuning.preflight import check_tuning
from flexhdp.tuning.settings import TuningSettings
from flexhdp.tuning.space import SearchSpace, Value

__all__ = [
    "TRIAL_STREAM",
    "evaluation_seeds",
    "history_settings",
    "propose",
    "tune",
    "tune_config",
    "tune_function",
]

#: spawn_key stream of the trial seeds (the optimiser uses stream 1).
TRIAL_STREAM = 0

HISTORY_FILE = "history.jsonl"
BEST_PRESET_FILE = "best.toml"
CONVERGENCE_FILE = "convergence.png"
SUMMARY_FILE = "summary.md"
SPACE_FILE = "space.toml"


def evaluation_seeds(seed: int, trials: int) -> list[np.random.SeedSequence]:
    """The trial seeds shared by every candidate of a tuning run with root ``seed``.

    Trial ``j`` gets ``SeedSequence(seed, spawn_key=(0, j))``: independent of the candidate,
    of the agent and of the number of evaluations, so two candidates (or two agents under the
    fair protocol) are always compared on the same seeds.
    """
    check_int(trials, "trials", "evaluation_seeds", low=1)
    return [np.random.SeedSequence(seed, spawn_key=(TRIAL_STREAM, j)) for j in range(trials)]


def propose(
    space: SearchSpace,
    records: tuple[EvaluationRecord, ...] | list[EvaluationRecord],
    index: int,
    *,
    seed: int,
    initial: int,
    start: Mapping[str, Value] | None,
    xi: float,
    warp: str = "none",
) -> tuple[dict[str, Value], str]:
    """The candidate of evaluation ``index`` and how it was proposed.

    Returns
    -------
    params : dict
        The assignment.
    source : {"start", "random", "expected-improvement"}
    """
    n_start = 0 if start is None else 1
    if index < n_start:
        return space.check_params(dict(start or {})), "start"
    rs = optimiser_random_state(seed, index)
    if index < n_start + initial:
        return propose_random(space, rs), "random"
    params = propose_expected_improvement(
        space,
        [r.params for r in records[:index]],
        [r.objective for r in records[:index]],
        rs,
        xi=xi,
        warp=warp,
    )
    return params, "expected-improvement"


def tune(
    evaluate: Evaluator,
    space: SearchSpace,
    history: TuningHistory,
    *,
    evaluations: int,
    initial: int = 5,
    seed: int = 0,
    start: Mapping[str, Value] | None = None,
    xi: float = 0.01,
    warp: str = "none",
    on_evaluation: Callable[[EvaluationRecord, TuningHistory], None] | None = None,
) -> TuningResult:
    """Run (or continue) Bayesian optimisation until the history has ``evaluations`` entries.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(params, index) -> EvaluationOutcome``; an exception it raises is recorded as
        a failed evaluation (objective ``-inf``), not propagated.
    space : SearchSpace
        Where to search.
    history : TuningHistory
        The history to continue; records already in it are not evaluated again.
    evaluations : int
        Total budget, including the starting point and the random initial points.
    initial : int
        Number of uniform random points before expected improvement takes over.
    seed : int
        Root seed of the proposals.
    start : dict, optional
        Evaluate this assignment first (the preset's own values).
    xi : float
        Expected-improvement margin, in units of the warped objective.
    warp : {"none", "symlog"}
        The map of the objective the Gaussian process is fitted to
        (:func:`flexhdp.tuning.optimiser.warp_objective`).
    on_evaluation : callable, optional
        Called after each new evaluation has been written.

    Returns
    -------
    TuningResult
    """
    check_int(evaluations, "evaluations", "tune", low=1)
    check_int(initial, "initial", "tune", low=0)
    check_int(seed, "seed", "tune", low=0)
    check_real(xi, "xi", "tune", low=0.0)
    check_choice(warp, "warp", "tune", WARPS)
    for record in history.records:
        space.check_params(record.params)
    new = 0
    while len(history) < evaluations:
        index = len(history)
        params, source = propose(
            space,
            history.records,
            index,
            seed=seed,
            initial=initial,
            start=start,
            xi=xi,
            warp=warp,
        )
        t0 = time.perf_counter()
        try:
            outcome = evaluate(dict(params), index)
        except Exception as exc:  # a crash of one candidate must not end the run
            outcome = EvaluationOutcome(-math.inf, (), (f"{type(exc).__name__}: {exc}",))
        record = EvaluationRecord(
            index=index,
            source=source,
            params=dict(params),
            objective=float(outcome.objective),
            trial_scores=tuple(outcome.trial_scores),
            failures=tuple(outcome.failures),
            wall_time=outcome.earlier_wall_time + time.perf_counter() - t0,
        )
        history.append(record)
        new += 1
        if on_evaluation is not None:
            on_evaluation(record, history)
    return TuningResult(history.records, history.best(), new, history.path.parent)


def tune_function(
    function: Callable[[dict[str, Value]], float],
    space: SearchSpace,
    out_dir: str | Path,
    *,
    evaluations: int,
    initial: int = 5,
    seed: int = 0,
    start: Mapping[str, Value] | None = None,
    xi: float = 0.01,
    warp: str = "none",
    name: str | None = None,
) -> TuningResult:
    """Maximise a plain function ``function(params) -> float`` (NaN or an exception = failure).

    The history goes to ``out_dir/history.jsonl``; its fingerprint holds the space, the seed,
    the proposal settings and ``name`` (default: the function's qualified name), which
    identifies the objective when a run is resumed.
    """
    check_choice(warp, "warp", "tune", WARPS)  # before the history file is written
    label = name if name is not None else getattr(function, "__qualname__", repr(function))
    settings = {
        "space": space.to_dict(),
        "objective": {"function": label},
        "seed": seed,
        "initial": initial,
        "start": dict(start) if start is not None else None,
        "xi": xi,
    }
    if warp != "none":
        settings["warp"] = warp
    history = TuningHistory(Path(out_dir) / HISTORY_FILE, settings)
    return tune(
        lambda params, _index: EvaluationOutcome.from_value(function(params)),
        space,
        history,
        evaluations=evaluations,
        initial=initial,
        seed=seed,
        start=start,
        xi=xi,
        warp=warp,
    )


#: Agent keys that joined the configuration after tuning format 1, with their defaults.
_LATER_AGENT_KEYS: dict[str, Any] = {
    "weighting": "uniform",
    "extrapolation": "linear",
    "max_condition": math.inf,
    "actor_step_limit": math.inf,
}


def _json_numbers(value: Any) -> Any:
    """``value`` with every non-finite float written as its text ("inf", "-inf", "nan").

    JSON has no infinity, and a configuration may hold one (the pendulum's ``max_age = inf``);
    the fingerprint only has to tell configurations apart, which the text does. Finite values
    are untouched, so the settings of every configuration without one stay as they were.
    """
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, dict):
        return {k: _json_numbers(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_numbers(v) for v in value]
    return value


def history_settings(
    config: ExperimentConfig, space: SearchSpace, settings: TuningSettings
) -> dict[str, Any]:
    """The settings a tuning history records of a run of ``config`` over ``space``.

    Everything the objective values depend on is in them (and so in the history's
    fingerprint): the space, the evaluated configuration, the objective, the trial count, the
    seed and the proposal settings; not where the trials run, nor the budget, which a resumed
    run may raise. ``["start"]`` is the starting assignment or None.
    """
    check_instance(settings, "settings", "tune_config", TuningSettings)
    space.validate_for(config)
    start = space.values_in(config) if settings.use_start else None
    # The greedy evaluation changes no training return (flexhdp.greedy), and the tuner
    # measures it after every episode exactly when the objective reads it: the interval of
    # the configuration is not a setting.
    evaluated = config_to_dict(config)
    evaluated.pop("evaluation_interval", None)
    # Keys added to the schema after a history format was fixed are left out at their
    # defaults (which reproduce the behaviour from before they existed), so that a history
    # written before them still resumes; an infinite default has no JSON form either.
    agent = evaluated.get("agent", {})  # a baseline's configuration has none
    for key, default in _LATER_AGENT_KEYS.items():
        if agent.get(key) == default:
            del agent[key]
    recorded = {
        "space": space.to_dict(),
        "config": _json_numbers(evaluated),
        "objective": settings.objective.to_dict(),
        "trials": settings.trials,
        "seed": settings.seed,
        "initial": settings.initial,
        "start": start,
        "xi": settings.xi,
    }
    # Only a warp changes the proposals, so histories written before it existed still resume.
    if settings.warp != "none":
        recorded["warp"] = settings.warp
    return recorded


def tune_config(
    config: ExperimentConfig,
    space: SearchSpace,
    out_dir: str | Path,
    settings: TuningSettings | None = None,
    *,
    export_config: ExperimentConfig | None = None,
    log: Callable[[str], None] | None = None,
    trial_fn: Callable[..., Any] | None = None,
) -> TuningResult:
    """Tune the learning parameters of ``config`` over ``space`` by training trials.

    Parameters
    ----------
    config : ExperimentConfig
        The configuration each candidate modifies (with the tuning episode count).
    space : SearchSpace
        Validated against ``config`` before any training.
    out_dir : str or Path
        Receives ``history.jsonl``, ``space.toml``, ``best.toml`` (after every evaluation),
        ``summary.md`` and ``convergence.png`` (at the end).
    settings : TuningSettings, optional
        The objective, budget, seed, proposal settings and execution (default:
        ``TuningSettings()``).
    export_config : ExperimentConfig, optional
        Base of the exported ``best.toml`` (default ``config``); the CLI passes the preset
        without the tuning-only episode count, so the export is a full-length preset.
    log : callable, optional
        Receives one progress line per evaluation.
    trial_fn : callable, optional
        Replaces :func:`flexhdp.training.run_trial` (see ``map_trials``).

    Returns
    -------
    TuningResult

    Raises
    ------
    ValueError, TypeError
        Before anything is trained or written: a space that does not fit ``config`` (at its
        bounds, through :func:`~flexhdp.tuning.preflight.check_tuning`), an objective state the
        environment lacks, bad execution settings, or a history of other settings in
        ``out_dir``.
    flexhdp.results.ResultsFileError
        If the history in ``out_dir`` is damaged.
    """
    run = TuningSettings() if settings is None else settings
    recorded = history_settings(config, space, run)
    objective = run.objective
    out = Path(out_dir)
    # Every check before the history's first line: a refused run leaves no trace.
    check_tuning(
        config, space, objective, n_jobs=run.n_jobs, backend=run.backend, scheduler=run.scheduler
    )
    history = TuningHistory(out / HISTORY_FILE, recorded)
    write_space(space, out / SPACE_FILE)
    evaluate = make_training_evaluator(
        _evaluated(config, objective),
        space,
        objective,
        evaluation_seeds(run.seed, run.trials),
        n_jobs=run.n_jobs,
        backend=run.backend,
        scheduler=run.scheduler,
        trial_fn=trial_fn,
        pending=(out / PENDING_FILE, history.fingerprint),
        log=log,
    )
    base = export_config if export_config is not None else config

    def on_evaluation(record: EvaluationRecord, hist: TuningHistory) -> None:
        # the evaluation is in the history now: its kept trials are no longer needed
        (out / PENDING_FILE).unlink(missing_ok=True)
        best = hist.best()
        if best is not None and best.index == record.index:
            write_best_preset(base, space, best, out / BEST_PRESET_FILE)
        if log is not None:
            log(_progress_line(record, best, len(hist), run.evaluations))

    if log is not None and len(history):
        log(f"resuming {out / HISTORY_FILE}: {len(history)} of {run.evaluations} evaluations done")
    result = tune(
        evaluate,
        space,
        history,
        evaluations=run.evaluations,
        initial=run.initial,
        seed=run.seed,
        start=recorded["start"],
        xi=run.xi,
        warp=run.warp,
        on_evaluation=on_evaluation,
    )
    if result.best is not None:
        write_best_preset(base, space, result.best, out / BEST_PRESET_FILE)
    plot_convergence(out / HISTORY_FILE, out / CONVERGENCE_FILE)
    write_summary(out / SUMMARY_FILE, result, space, objective, config, trials=run.trials)
    return TuningResult(result.records, result.best, result.new_evaluations, out)


def _evaluated(config: ExperimentConfig, objective: ObjectiveSpec) -> ExperimentConfig:
    """``config`` as the trials of a tuning run train it: the greedy evaluation only where the
    objective reads it (see :func:`history_settings`), held-out starts where it flies them."""
    interval = 1 if objective.metric == "greedy" else 0
    evaluated = dataclasses.replace(config, evaluation_interval=interval)
    if objective.metric.startswith("held_out") and config.evaluation is None:
        # the held-out objective flies the default held-out starts (docs/generalisation.md)
        evaluated = dataclasses.replace(evaluated, evaluation=EvaluationConfig())
    return evaluated


def _progress_line(
    record: EvaluationRecord, best: EvaluationRecord | None, done: int, total: int
) -> str:
    value = f"{record.objective:.6g}" if math.isfinite(record.objective) else "failed"
    params = ", ".join(
        f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in record.params.items()
    )
    best_text = f"{best.objective:.6g} (#{best.index})" if best is not None else "none"
    return (
        f"[{done}/{total}] {record.source:<20s} objective {value:>10s}  best {best_text}  "
        f"{record.wall_time:.1f} s  {params}"
    )
