"""Run a study: N trials of several agents into a results directory, resumable.

The paper evaluates each agent by the distribution of its learning curve over 64 independent
trials (Section V.C, "both agents are trained 64 times"; Section VI, Figures 6-7).
:func:`run_study` runs such a study: every trial gets its own seed
(:mod:`flexhdp.seeds`), the trials run in parallel
(:mod:`flexhdp.experiment.parallel`), and every finished trial is written at once, atomically,
to ``trials/<agent>/``. A study that is killed (even with SIGKILL) and started again with the
same arguments runs only the missing trials (:mod:`flexhdp.experiment.directory`) and ends with
the same files; the study-wide files are then assembled (:mod:`flexhdp.experiment.assembly`).
"""

from __future__ import annotations

import datetime as _dt
import os
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexhdp import results as _results
from flexhdp._validation import check_int, fail
from flexhdp.config import ExperimentConfig
from flexhdp.experiment.assembly import assemble_study
from flexhdp.experiment.directory import (
    LegacyTrialFileWarning,
    expected_identity,
    prepare_out_dir,
    record_episodes,
    study_dict,
    trial_state,
)
from flexhdp.experiment.parallel import (
    TrialFailure,
    TrialFunction,
    effective_n_jobs,
    map_trials,
)
from flexhdp.experiment.preflight import check_run
from flexhdp.results import FailureRecord, TrialIdentity, TrialRecord
from flexhdp.seeds import trial_seeds

__all__ = ["StudySummary", "run_study"]


@dataclass(frozen=True)
class StudySummary:
    """What :func:`run_study` did.

    Attributes
    ----------
    out_dir : Path
    agents : tuple of str
    trials : int
        Trials of the agent with the most (every agent's, unless counts were given per agent).
    n_run : int
        Trials run by this call.
    n_reused : int
        Trials found already finished in ``out_dir`` (resume).
    failures : tuple of FailureRecord
        All failed trials of the study (this call's and earlier ones).
    wall_time : float
        Wall-clock time of this call [s].
    """

    out_dir: Path
    agents: tuple[str, ...]
    trials: int
    n_run: int
    n_reused: int
    failures: tuple[FailureRecord, ...] = field(default_factory=tuple)
    wall_time: float = 0.0
    agent_trials: Mapping[str, int] = field(default_factory=dict)
    """Trials of each agent."""

    @property
    def complete(self) -> bool:
        """True when every trial finished without failure."""
        return not self.failures

    @property
    def exit_code(self) -> int:
        """0 when every trial succeeded, 1 when some failed."""
        return 0 if self.complete else 1


def _to_failure(identity: TrialIdentity, failure: TrialFailure) -> FailureRecord:
    return FailureRecord(
        identity=identity,
        error_type=failure.error_type,
        message=failure.message,
        traceback=failure.traceback,
        wall_time=failure.wall_time,
    )


def run_study(
    configs: Mapping[str, ExperimentConfig],
    out_dir: str | os.PathLike[str],
    *,
    trials: int | Mapping[str, int],
    root_seed: int,
    n_jobs: int = -1,
    backend: str = "loky",
    scheduler: str | None = None,
    progress: bool = True,
    retry_failed: bool = False,
    trial_fn: TrialFunction | None = None,
) -> StudySummary:
    """Run ``trials`` trials of every agent into ``out_dir``; resume what is already there.

    Parameters
    ----------
    configs : mapping of str to ExperimentConfig
        Agent name -> configuration; names become file names (letters, digits, ``_.+-``).
    out_dir : path-like
        Results directory: new, empty, or holding this same study (resume).
    trials : int or mapping of str to int
        Trials of every agent (>= 1), or of each agent (a count for every name of
        ``configs``). A directory holding fewer trials of the same study is reused and grows:
        the missing trials are run. So is one holding some of the agents: the new agents' trials
        are run (a trial's seed depends only on the root seed, the agent's name and the trial's
        number). One holding more trials of an agent, or an agent ``configs`` does not name, is
        refused (:class:`~flexhdp.experiment.StudyMismatchError`): its curves and report would
        leave trials out.
    root_seed : int
        Root seed; see :func:`~flexhdp.experiment.trial_seeds`.
    n_jobs, backend, scheduler, progress
        As in :func:`~flexhdp.experiment.map_trials`.
    retry_failed : bool
        Run trials again that failed in an earlier call (by default a failure is a result).
    trial_fn : callable, optional
        As in :func:`~flexhdp.experiment.map_trials`.

    Returns
    -------
    StudySummary

    Raises
    ------
    StudyMismatchError
        If ``out_dir`` holds a study with another configuration or root seed, or more trials
        than ``trials``, or is a non-empty directory without a study. Nothing is written in
        that case.
    flexhdp.results.ResultsFileError
        If the ``config.toml`` in ``out_dir`` is damaged (nothing is written), or a results
        file cannot be read back when the study is assembled.
    ValueError, TypeError
        On invalid parameters, an unknown env id or env keyword, or a curriculum or agent that
        does not fit the environment: each configuration's environment, curriculum and agent
        are built once (:func:`flexhdp.trial_state.check_config`) before anything is written; a
        baseline's model once (:func:`flexhdp.baselines.check_baseline`: unknown
        hyperparameters, spaces the baseline cannot handle).
    ImportError
        If backend="dask" and dask.distributed is not installed, or a configuration names a
        baseline and Stable-Baselines3 is not installed (before anything is written).
    OSError
        If a file cannot be written; the trials finished before are kept.

    Warns
    -----
    flexhdp.results.DamagedFileWarning
        When a trial file or ``manifest.json`` cannot be read: it is renamed to
        ``<name>.corrupt`` (kept, not deleted), and the trial runs again or the manifest's run
        history starts anew.

    Notes
    -----
    Each finished trial is written immediately by the calling process (not by the workers) to
    ``trials/<agent>/trial-NNNN.npz`` or ``.failed.json``, through a temporary file and
    :func:`os.replace`. Killing the study at any moment therefore loses at most the trials in
    flight; running it again with the same arguments runs only those and produces the same
    files, except for the timing fields. The temporary files a killed study leaves behind (in
    the directory, ``figures/`` and ``trials/<agent>/``) are removed when it starts again.
    """
    t_start = time.perf_counter()
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    # Every check comes before the first file is written: a refused study leaves no trace.
    dts = check_run(configs, owner="run_study", n_jobs=n_jobs, backend=backend, scheduler=scheduler)
    per_agent = _agent_trials(trials, configs)
    root_seed = check_int(root_seed, "root_seed", "run_study", low=0)
    out = Path(out_dir)
    study = study_dict(configs, per_agent, root_seed)
    seeds = trial_seeds(root_seed, list(configs), max(per_agent.values()))
    identities = {
        (a, t): expected_identity(study, a, t, seeds[(a, t)])
        for a in configs
        for t in range(per_agent[a])
    }
    # One writer: the check of the directory and every write after it, under one lock.
    with _results.directory_lock(out, "flexhdp"):
        prepare_out_dir(out, study)
        # A study killed while writing leaves a temporary file behind; it is never a result.
        _results.remove_temp_files(out)
        todo, n_reused = _plan(out, identities, retry_failed)
        tasks = [(configs[a], seeds[(a, t)], record_episodes(configs[a])) for a, t in todo]
        for index, outcome in map_trials(
            tasks,
            n_jobs=n_jobs,
            backend=backend,
            scheduler=scheduler,
            progress=progress,
            trial_fn=trial_fn,
            desc=f"{len(configs)} agent(s), {sum(per_agent.values())} trial(s)",
        ):
            _write_outcome(out, identities[todo[index]], outcome, dts)
        session = {
            "started": started,
            "finished": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "wall_time_s": time.perf_counter() - t_start,
            "trials_run": len(todo),
            "trials_reused": n_reused,
            "n_jobs": int(n_jobs),
            "effective_n_jobs": effective_n_jobs(n_jobs, backend),
            "backend": backend,
            "scheduler": scheduler,
        }
        failures = assemble_study(out, session=session)
    return StudySummary(
        out_dir=out,
        agents=tuple(configs),
        trials=max(per_agent.values()),
        n_run=len(todo),
        n_reused=n_reused,
        failures=tuple(failures),
        wall_time=time.perf_counter() - t_start,
        agent_trials=per_agent,
    )


def _plan(
    out: Path, identities: Mapping[tuple[str, int], TrialIdentity], retry_failed: bool
) -> tuple[list[tuple[str, int]], int]:
    """The trials to run, and how many finished ones are reused (each file's identity checked;
    one warning for the files older than the identity)."""
    todo: list[tuple[str, int]] = []
    legacy = 0
    for (agent, t), identity in identities.items():
        state, old = trial_state(out, agent, t, identity)
        if state is None or (state == "failed" and retry_failed):
            todo.append((agent, t))
        else:
            legacy += old
    if legacy:
        warnings.warn(
            f"{legacy} trial file(s) in '{out}' predate format {_results.TRIAL_FORMAT_VERSION} "
            "and record no configuration fingerprint; they were reused on their agent, trial, "
            "seed and episode count, and the directory's config.toml vouches for the rest.",
            LegacyTrialFileWarning,
            stacklevel=3,
        )
    return todo, len(identities) - len(todo)


def _write_outcome(
    out: Path, identity: TrialIdentity, outcome: Any, dts: Mapping[str, float]
) -> None:
    """Write a finished trial's file (and remove the other kind's, from an earlier run)."""
    agent, t = identity.agent, identity.trial
    ok_path = _results.trial_path(out, agent, t)
    bad_path = _results.failure_path(out, agent, t)
    if isinstance(outcome, TrialFailure):
        _results.write_failure(bad_path, _to_failure(identity, outcome))
        ok_path.unlink(missing_ok=True)
    else:
        record = TrialRecord(identity=identity, result=outcome, dt=dts[agent])
        _results.write_trial(ok_path, record)
        bad_path.unlink(missing_ok=True)


def _agent_trials(trials: object, configs: Mapping[str, ExperimentConfig]) -> dict[str, int]:
    """``run_study``'s ``trials`` as a count per agent, each checked (>= 1)."""
    if isinstance(trials, Mapping):
        if set(trials) != set(configs):
            fail(
                "trials",
                "run_study",
                f"an int or a mapping with a count for each agent ({', '.join(configs)})",
                dict(trials),
            )
        return {
            name: check_int(trials[name], f"trials[{name!r}]", "run_study", low=1)
            for name in configs
        }
    n = check_int(trials, "trials", "run_study", low=1)
    return {name: n for name in configs}
