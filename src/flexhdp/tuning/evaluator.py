"""The training evaluator: a candidate's trials, run in parallel and kept one by one.

One evaluation of a training objective is several trials on the tuning seeds, and one trial of
a deep-RL baseline takes minutes, so a campaign killed mid-evaluation (a session's end, a crash)
would lose the trials already finished. After each finished trial the evaluator writes its
score to ``pending.json`` beside the history. A campaign started again with the same settings
runs only the trials of the interrupted evaluation that had not finished. Each trial's score is
a pure function of (candidate, seed), so the resumed evaluation's objective is the uninterrupted
one's.

The file names the history's fingerprint, the evaluation's index and its candidate. A file that
does not match all three (a campaign with other settings, an evaluation already in the history)
is stale: it is ignored and overwritten. The tuner removes it once the evaluation is in the
history. Format::

    {"fingerprint": "<sha256>", "index": 7, "params": {...}, "wall_time": 812.5,
     "trials": {"0": {"score": -493.2, "failure": null}, "2": {"score": null, "failure": "..."}}}

``wall_time`` is the evaluation's seconds so far, over every process that worked on it; a
failed trial's score is ``null`` (``-inf``).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.config import ExperimentConfig
from flexhdp.experiment.parallel import map_trials
from flexhdp.results import atomic_write_text
from flexhdp.tuning.objective import EvaluationOutcome, ObjectiveSpec
from flexhdp.tuning.space import SearchSpace, Value

__all__ = ["PENDING_FILE", "Evaluator", "PendingEvaluation", "make_training_evaluator"]

PENDING_FILE = "pending.json"

Evaluator = Callable[[dict[str, Value], int], EvaluationOutcome]


def _json_score(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


@dataclass
class PendingEvaluation:
    """The finished trials of the evaluation in progress (see the module docstring).

    Parameters
    ----------
    path : Path
        The ``pending.json`` file.
    fingerprint : str
        The history's fingerprint.
    index : int
        The evaluation's index in the history.
    params : dict
        The candidate.
    scores : dict
        ``{trial index: score}`` of the finished trials, ``-inf`` for a failed one.
    failures : dict
        ``{trial index: message}`` of the failed trials.
    wall_time : float
        Seconds spent on this evaluation so far: by earlier processes, when just opened.
    """

    path: Path
    fingerprint: str
    index: int
    params: dict[str, Value]
    scores: dict[int, float] = field(default_factory=dict)
    failures: dict[int, str] = field(default_factory=dict)
    wall_time: float = 0.0

    @classmethod
    def open(
        cls, path: str | Path, fingerprint: str, index: int, params: Mapping[str, Value]
    ) -> PendingEvaluation:
        """The evaluation ``index`` of ``params``, with the trials a matching file holds."""
        p = Path(path)
        # the candidate as the file holds it: the comparison is between JSON values
        candidate = json.loads(json.dumps(dict(params), allow_nan=False))
        fresh = cls(p, fingerprint, index, candidate)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):  # missing, or torn by hand: start the evaluation afresh
            return fresh
        if not isinstance(data, dict) or (
            data.get("fingerprint"),
            data.get("index"),
            data.get("params"),
        ) != (fingerprint, index, candidate):
            return fresh
        kept = cls(p, fingerprint, index, candidate)
        try:
            for key, trial in data.get("trials", {}).items():
                score = trial.get("score")
                kept.scores[int(key)] = -math.inf if score is None else float(score)
                if trial.get("failure") is not None:
                    kept.failures[int(key)] = str(trial["failure"])
            kept.wall_time = float(data.get("wall_time", 0.0))
        except (AttributeError, TypeError, ValueError):  # edited into another shape
            return fresh
        return kept

    def record(self, trial: int, score: float, failure: str | None, wall_time: float) -> None:
        """Keep a finished trial; ``wall_time`` is the evaluation's seconds so far."""
        self.scores[trial] = score
        if failure is not None:
            self.failures[trial] = failure
        self.wall_time = wall_time
        trials = {
            str(i): {"score": _json_score(s), "failure": self.failures.get(i)}
            for i, s in sorted(self.scores.items())
        }
        data = {
            "fingerprint": self.fingerprint,
            "index": self.index,
            "params": self.params,
            "wall_time": self.wall_time,
            "trials": trials,
        }
        # A kill at any moment leaves either the old or the new complete file.
        atomic_write_text(self.path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def _trial_score(objective: ObjectiveSpec, result: Any) -> tuple[float, str | None]:
    """A trial's score and, for a failed trial, why (without the "trial i:" prefix)."""
    if not hasattr(result, "returns"):  # a TrialFailure
        return -math.inf, str(result)
    try:
        score = objective.trial_score(result)
    except (ValueError, KeyError, IndexError) as exc:
        return -math.inf, f"{type(exc).__name__}: {exc}"
    return score, None if math.isfinite(score) else "non-finite return"


def make_training_evaluator(
    config: ExperimentConfig,
    space: SearchSpace,
    objective: ObjectiveSpec,
    seeds: list[np.random.SeedSequence],
    *,
    n_jobs: int = -1,
    backend: str = "loky",
    scheduler: str | None = None,
    trial_fn: Callable[..., Any] | None = None,
    pending: tuple[Path, str] | None = None,
    log: Callable[[str], None] | None = None,
) -> Evaluator:
    """An evaluator that trains ``len(seeds)`` trials of each candidate in parallel.

    The trials of one candidate go to :func:`flexhdp.experiment.parallel.map_trials` together,
    so they run on ``n_jobs`` local processes or on the Dask cluster at ``scheduler``. Only the
    trajectories the objective needs are recorded. ``trial_fn`` replaces
    :func:`flexhdp.training.run_trial` (see ``map_trials``). ``pending``, the
    ``(pending.json path, history fingerprint)``, keeps each finished trial there and skips
    the trials it already holds (see the module docstring); ``log`` is told how many.
    """
    record = objective.record_episodes(int(config.episodes))

    def evaluate(params: dict[str, Value], index: int) -> EvaluationOutcome:
        t0 = time.perf_counter()
        kept = None if pending is None else PendingEvaluation.open(*pending, index, params)
        done = {} if kept is None else dict(kept.scores)
        failures = {} if kept is None else dict(kept.failures)
        earlier = 0.0 if kept is None else kept.wall_time
        scores = [done.get(i, -math.inf) for i in range(len(seeds))]
        todo = [i for i in range(len(seeds)) if i not in done]
        if kept is not None and done and log is not None:
            log(
                f"evaluation {index}: {len(done)} of {len(seeds)} trials kept from an "
                f"interrupted run ({kept.path}); running the other {len(todo)}"
            )
        candidate = space.apply(config, params)
        for j, result in map_trials(
            [(candidate, seeds[i], record) for i in todo],
            n_jobs=n_jobs,
            backend=backend,
            scheduler=scheduler,
            progress=False,
            trial_fn=trial_fn,
            desc=f"evaluation {index}",
        ):
            i = todo[j]
            scores[i], failure = _trial_score(objective, result)
            if failure is not None:
                failures[i] = failure
            if kept is not None:
                kept.record(i, scores[i], failure, earlier + time.perf_counter() - t0)
        messages = tuple(sorted(f"trial {i}: {m}" for i, m in failures.items()))
        return EvaluationOutcome(objective.combine(scores), tuple(scores), messages, earlier)

    return evaluate
