"""Experiment runner: many independent trials of several agents, in parallel, resumable.

The paper evaluates each agent by the distribution of its learning curve over 64 independent
trials (Section V.C, "both agents are trained 64 times"; Section VI, Figures 6-7). This module
runs such studies:

* :func:`trial_seeds` gives every (agent, trial) its own :class:`numpy.random.SeedSequence`,
  derived from one root seed, so that a trial's result depends on nothing but its configuration
  and its seed: not on the number of workers, the order of execution or the other trials.
* :func:`map_trials` runs (configuration, seed) tasks through joblib, with local processes
  (loky, the default; no server) or on a ``dask.distributed`` cluster (joblib's Dask backend,
  the ``[dask]`` extra), and yields the results as they finish.
* :func:`run_study` runs N trials x agents into a results directory. Every finished trial is
  written at once, atomically, to ``trials/<agent>/``; a study that is killed (even with
  SIGKILL) and started again with the same arguments runs only the missing trials and ends
  with the same files. It then assembles ``curves.csv``, ``trajectories.npz`` and
  ``manifest.json`` (see :mod:`flexhdp.results`).

Seed scheme
-----------
Trial ``t`` of agent ``name`` uses ::

    numpy.random.SeedSequence(root_seed, spawn_key=(zlib.crc32(name.encode()), t))

The agent part of the key is derived from the agent's *name* (not its position in the study),
so adding or removing an agent, or changing the number of trials, never changes the other
trials' seeds. ``SeedSequence(entropy, spawn_key=...)`` is numpy's own mechanism for
independent child streams (it is what ``SeedSequence.spawn`` produces).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import importlib.util
import json
import math
import os
import re
import sys
import time
import tomllib
import traceback as _traceback
import warnings
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import tomli_w

from flexhdp import provenance as _provenance
from flexhdp import results as _results
from flexhdp.results import FailureRecord, Flight, TrialRecord

if TYPE_CHECKING:
    from flexhdp.config import ExperimentConfig
    from flexhdp.training import TrialResult

__all__ = [
    "BACKENDS",
    "SEED_SCHEME",
    "StudyMismatchError",
    "StudySummary",
    "TrialFailure",
    "agent_seed_key",
    "assemble_study",
    "choose_flight",
    "map_trials",
    "run_study",
    "study_fingerprint",
    "trial_seeds",
]

BACKENDS = ("loky", "dask")

SEED_SCHEME = (
    "trial t of agent NAME uses numpy.random.SeedSequence(root_seed, "
    "spawn_key=(zlib.crc32(NAME.encode('utf-8')), t))"
)

_AGENT_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")

TrialFunction = Callable[..., Any]
"""``trial_fn(config, seed, *, record_episodes=...) -> TrialResult``; default
:func:`flexhdp.training.run_trial`."""


# --------------------------------------------------------------------------------------------
# seeds
# --------------------------------------------------------------------------------------------
def agent_seed_key(agent: str) -> int:
    """The agent part of a trial's spawn key: CRC-32 of the UTF-8 name, in [0, 2**32)."""
    return zlib.crc32(agent.encode("utf-8"))


def trial_seeds(
    root_seed: int, agent_names: Sequence[str], trials: int
) -> dict[tuple[str, int], np.random.SeedSequence]:
    """One independent seed per (agent, trial), from one root seed.

    Parameters
    ----------
    root_seed : int
        Root entropy, >= 0.
    agent_names : sequence of str
        Agent names (distinct).
    trials : int
        Trials per agent, >= 1; trials are numbered 0 .. trials-1.

    Returns
    -------
    dict of (str, int) to numpy.random.SeedSequence
        ``SeedSequence(root_seed, spawn_key=(agent_seed_key(agent), trial))``.

    Raises
    ------
    ValueError, TypeError
        On a negative or non-int seed, trials < 1, or repeated or colliding names.
    """
    _check_int("root_seed", root_seed, 0, "trial_seeds")
    _check_int("trials", trials, 1, "trial_seeds")
    names = list(agent_names)
    if len(set(names)) != len(names):
        raise ValueError(
            f"The 'agent_names' parameter of trial_seeds must hold distinct names. Got {names}."
        )
    keys = {agent_seed_key(n): n for n in names}
    if len(keys) != len(names):  # pragma: no cover - a CRC-32 collision between two names
        raise ValueError(f"Agent names {names} collide in their seed keys; rename one.")
    return {
        (name, t): np.random.SeedSequence(root_seed, spawn_key=(agent_seed_key(name), t))
        for name in names
        for t in range(trials)
    }


# --------------------------------------------------------------------------------------------
# parallel map
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrialFailure:
    """The outcome of a trial that raised an exception or returned a non-finite return.

    Attributes
    ----------
    error_type : str
        Exception class name, or ``"NonFiniteReturn"``.
    message : str
        The error message.
    traceback : str
        The formatted traceback in the worker ("" for a non-finite return).
    wall_time : float
        Seconds the trial ran before failing.
    """

    error_type: str
    message: str
    traceback: str = ""
    wall_time: float = float("nan")

    def __str__(self) -> str:
        return f"{self.error_type}: {self.message}"


def _default_trial_fn() -> TrialFunction:
    from flexhdp.training import run_trial

    return run_trial


def _run_task(
    index: int,
    trial_fn: TrialFunction,
    config: Any,
    seed: np.random.SeedSequence,
    record_episodes: Sequence[int] | None,
) -> tuple[int, Any]:
    """Run one trial in a worker; never raises for an error of the trial itself."""
    t0 = time.perf_counter()
    try:
        if record_episodes is None:
            result = trial_fn(config, seed)
        else:
            result = trial_fn(config, seed, record_episodes=tuple(record_episodes))
    except Exception as exc:  # a failed trial is a result, the others must finish
        return index, TrialFailure(
            error_type=type(exc).__name__,
            message=str(exc),
            traceback=_traceback.format_exc(),
            wall_time=time.perf_counter() - t0,
        )
    returns = np.asarray(result.returns, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(returns))
    if bad.size:
        shown = ", ".join(str(int(e) + 1) for e in bad[:10])
        return index, TrialFailure(
            error_type="NonFiniteReturn",
            message=(
                f"{bad.size} episode(s) returned a non-finite return "
                f"(first: episode {shown}; value {returns[bad[0]]!r})"
            ),
            wall_time=time.perf_counter() - t0,
        )
    return index, result


def _check_int(param: str, value: Any, low: int, owner: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(
            f"The '{param}' parameter of {owner} must be an int >= {low}. "
            f"Got {value!r} ({type(value).__name__}) instead."
        )
    if value < low:
        raise ValueError(
            f"The '{param}' parameter of {owner} must be an int >= {low}. Got {value}."
        )


def _check_execution(n_jobs: Any, backend: Any, scheduler: Any, owner: str) -> None:
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int | np.integer) or n_jobs == 0:
        raise ValueError(
            f"The 'n_jobs' parameter of {owner} must be a non-zero int (-1: all cores). "
            f"Got {n_jobs!r} instead."
        )
    if backend not in BACKENDS:
        raise ValueError(
            f"The 'backend' parameter of {owner} must be one of {', '.join(map(repr, BACKENDS))}. "
            f"Got {backend!r} instead."
        )
    if backend == "dask" and not (isinstance(scheduler, str) and _is_scheduler_address(scheduler)):
        raise ValueError(
            f"The 'scheduler' parameter of {owner} must be the address of a dask.distributed "
            "scheduler when backend='dask': [PROTOCOL://]HOST:PORT with PROTOCOL tcp (the "
            f"default), tls, ws, wss or ucx, e.g. 'tcp://10.0.0.1:8786'. Got {scheduler!r} instead."
        )
    if backend == "dask" and importlib.util.find_spec("distributed") is None:
        raise ImportError("backend='dask' needs dask.distributed: pip install 'flexhdp[dask]'")
    if backend == "loky" and scheduler is not None:
        raise ValueError(
            f"The 'scheduler' parameter of {owner} is only used with backend='dask'. "
            f"Got {scheduler!r} with backend='loky'."
        )


_SCHEDULER_ADDRESS = re.compile(
    r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>\d{1,5})$"
)


def _is_scheduler_address(address: str) -> bool:
    """A dask.distributed address: ``[protocol://]host:port``, or ``inproc://...``."""
    if address.startswith("inproc://"):
        return len(address) > len("inproc://")
    match = _SCHEDULER_ADDRESS.match(address)
    return match is not None and 0 < int(match["port"]) < 65536


def map_trials(
    tasks: Sequence[tuple[Any, ...]],
    *,
    n_jobs: int = -1,
    backend: str = "loky",
    scheduler: str | None = None,
    progress: bool = True,
    trial_fn: TrialFunction | None = None,
    desc: str = "trials",
) -> Iterator[tuple[int, Any]]:
    """Run trials in parallel and yield ``(task index, TrialResult | TrialFailure)`` as they finish.

    Parameters
    ----------
    tasks : sequence of tuple
        ``(config, seed)`` or ``(config, seed, record_episodes)``: an
        :class:`~flexhdp.config.ExperimentConfig`, its :class:`numpy.random.SeedSequence` and
        optionally the 1-based episodes whose trajectories to record (None: the config's).
    n_jobs : int
        Worker processes (loky) or concurrent tasks (dask); -1 uses all cores / all workers.
        1 runs in this process.
    backend : {"loky", "dask"}
        "loky": local processes, no server. "dask": joblib's Dask backend on the
        ``dask.distributed`` scheduler at ``scheduler`` (requires the ``[dask]`` extra and
        flexhdp installed on the workers).
    scheduler : str, optional
        Scheduler address for backend="dask", e.g. ``"tcp://10.0.0.1:8786"``.
    progress : bool
        Show a tqdm progress bar on stderr.
    trial_fn : callable, optional
        ``trial_fn(config, seed, *, record_episodes=...)``; default
        :func:`flexhdp.training.run_trial`. Must be picklable by reference (a module-level
        function of an importable module).
    desc : str
        Label of the progress bar.

    Yields
    ------
    (int, TrialResult or TrialFailure)
        In order of completion, not of submission. A trial that raises or returns a non-finite
        return yields a :class:`TrialFailure`; the other trials go on.

    Notes
    -----
    Each result is a pure function of its (config, seed), so the set of results does not
    depend on ``n_jobs``, the backend or the order of completion. Loky workers are limited to
    one BLAS/OpenMP thread each, so that ``n_jobs`` processes use ``n_jobs`` cores.
    """
    _check_execution(n_jobs, backend, scheduler, "map_trials")
    for i, task in enumerate(tasks):
        if not isinstance(task, tuple) or len(task) not in (2, 3):
            raise ValueError(
                "The 'tasks' parameter of map_trials must hold tuples (config, seed) or "
                f"(config, seed, record_episodes). Got {type(task).__name__} at index {i}."
            )
        if not isinstance(task[1], np.random.SeedSequence):
            raise TypeError(
                "The seed of each task of map_trials must be a numpy.random.SeedSequence. "
                f"Got {type(task[1]).__name__} at index {i}."
            )
    fn = trial_fn if trial_fn is not None else _default_trial_fn()
    return _map_trials(list(tasks), n_jobs, backend, scheduler, progress, fn, desc)


def _map_trials(
    tasks: list[tuple[Any, ...]],
    n_jobs: int,
    backend: str,
    scheduler: str | None,
    progress: bool,
    fn: TrialFunction,
    desc: str,
) -> Iterator[tuple[int, Any]]:
    import joblib
    from tqdm.auto import tqdm

    if not tasks:
        return
    calls = (
        joblib.delayed(_run_task)(i, fn, t[0], t[1], t[2] if len(t) == 3 else None)
        for i, t in enumerate(tasks)
    )
    bar = tqdm(total=len(tasks), desc=desc, unit="trial", disable=not progress, file=sys.stderr)
    client = None
    try:
        if backend == "dask":
            try:
                from distributed import Client
            except ImportError as exc:  # pragma: no cover - depends on the installation
                raise ImportError(
                    "backend='dask' needs dask.distributed: pip install 'flexhdp[dask]'"
                ) from exc
            try:
                client = Client(scheduler)
            except OSError as exc:
                raise ConnectionError(
                    f"Cannot connect to the dask.distributed scheduler at {scheduler!r}: {exc}"
                ) from exc
            config = joblib.parallel_config(backend="dask")
        else:
            config = joblib.parallel_config(backend="loky", inner_max_num_threads=1)
        with config:
            parallel = joblib.Parallel(
                n_jobs=n_jobs, return_as="generator_unordered", batch_size=1, pre_dispatch="all"
            )
            n_failed = 0
            for index, outcome in parallel(calls):
                if isinstance(outcome, TrialFailure):
                    n_failed += 1
                    bar.set_postfix(failed=n_failed)
                bar.update(1)
                yield index, outcome
    finally:
        bar.close()
        if client is not None:
            client.close()


# --------------------------------------------------------------------------------------------
# studies
# --------------------------------------------------------------------------------------------
class StudyMismatchError(ValueError):
    """The results directory holds a different study; nothing was written."""


@dataclass(frozen=True)
class StudySummary:
    """What :func:`run_study` did.

    Attributes
    ----------
    out_dir : Path
    agents : tuple of str
    trials : int
        Trials per agent.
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

    @property
    def complete(self) -> bool:
        """True when every trial finished without failure."""
        return not self.failures

    @property
    def exit_code(self) -> int:
        """0 when every trial succeeded, 1 when some failed."""
        return 0 if self.complete else 1


def _record_episodes(config: ExperimentConfig) -> tuple[int, ...]:
    """The config's recorded episodes plus the final one (the flight of Figures 8-9)."""
    return tuple(
        sorted({e for e in config.record_episodes if e <= config.episodes} | {config.episodes})
    )


def _study_dict(configs: Mapping[str, ExperimentConfig], trials: int, root_seed: int) -> dict:
    from flexhdp.config import config_to_dict

    agents = {}
    for name, cfg in configs.items():
        d = config_to_dict(cfg)
        d["trials"] = trials
        d["seed"] = root_seed
        agents[name] = d
    study = {
        "study": {
            "format_version": 1,
            "agents": list(configs),
            "trials": trials,
            "root_seed": root_seed,
            "seed_scheme": SEED_SCHEME,
            "record_episodes": {n: list(_record_episodes(c)) for n, c in configs.items()},
        },
        "agents": agents,
    }
    # Normalise through TOML so that what is compared is exactly what the file holds.
    return tomllib.loads(tomli_w.dumps(study))


def _without_trials(study: Mapping[str, Any]) -> dict[str, Any]:
    """The study minus its trial count: a study may grow or shrink and keep its trials."""
    d = json.loads(json.dumps(study))
    d.get("study", {}).pop("trials", None)
    for agent in d.get("agents", {}).values():
        agent.pop("trials", None)
    return d


def study_fingerprint(study: Mapping[str, Any]) -> str:
    """SHA-256 of the study's configuration, trial count excluded."""
    blob = json.dumps(_without_trials(study), sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            sub = f"{path}.{key}" if path else str(key)
            if key not in a:
                out.append(f"{sub}: missing here, {b[key]!r} in the directory")
            elif key not in b:
                out.append(f"{sub}: {a[key]!r} here, missing in the directory")
            else:
                out.extend(_differences(a[key], b[key], sub))
        return out
    return [] if a == b else [f"{path}: {a!r} here, {b!r} in the directory"]


def _prepare_out_dir(out: Path, study: dict[str, Any]) -> None:
    """Create ``out`` or check that it holds this study; write ``config.toml``."""
    cfg_path = out / _results.CONFIG
    if out.exists() and not out.is_dir():
        raise StudyMismatchError(f"The results directory '{out}' exists and is not a directory.")
    if cfg_path.is_file():
        try:
            existing = _results.read_study_config(cfg_path)
        except (OSError, ValueError) as exc:
            raise StudyMismatchError(f"Cannot read '{cfg_path}': {exc}") from exc
        diffs = _differences(_without_trials(study), _without_trials(existing))
        if diffs:
            shown = "; ".join(diffs[:8]) + (
                f"; and {len(diffs) - 8} more" if len(diffs) > 8 else ""
            )
            raise StudyMismatchError(
                f"The results directory '{out}' holds a study with a different configuration "
                f"({shown}). Nothing was changed; use another output directory or remove it."
            )
        held, wanted = _trials_held(out, existing), int(study["study"]["trials"])
        if wanted < held:
            left_out = f"trial {wanted}" if wanted == held - 1 else f"trials {wanted}-{held - 1}"
            raise StudyMismatchError(
                f"The results directory '{out}' holds {held} trials per agent; asking for "
                f"{wanted} would leave {left_out} out of its curves and report. Nothing was "
                f"changed; ask for {held} trials or more (to resume or grow the study), or use "
                "another output directory."
            )
    elif out.is_dir() and any(p.name != ".gitkeep" for p in out.iterdir()):
        raise StudyMismatchError(
            f"The results directory '{out}' is not empty and holds no study ({_results.CONFIG} is "
            "missing). Nothing was changed; use an empty or new directory."
        )
    _results.write_study_config(cfg_path, study)


def _trials_held(out: Path, study: Mapping[str, Any]) -> int:
    """Trials per agent of a study directory: its config's count, or more if files say so."""
    try:
        held = int(study["study"]["trials"])
    except (KeyError, TypeError, ValueError):
        held = 0
    for agent in study.get("study", {}).get("agents", []):
        folder = out / _results.TRIALS_DIR / str(agent)
        if folder.is_dir():
            for p in folder.iterdir():
                m = _TRIAL_FILE.match(p.name)
                if m:
                    held = max(held, int(m["trial"]) + 1)
    return held


_TRIAL_FILE = re.compile(r"^trial-(?P<trial>\d+)\.(?:npz|failed\.json)$")


def _finished(out: Path, agent: str, trial: int) -> str | None:
    """A trial's state: "ok", "failed" or None (not run yet, or its file was damaged)."""
    for state, path, read in (
        ("ok", _results.trial_path(out, agent, trial), _results.read_trial),
        ("failed", _results.failure_path(out, agent, trial), _results.read_failure),
    ):
        if not path.is_file():
            continue
        try:
            read(path)
        except _results.ResultsFileError as exc:
            kept = _results.set_aside(path)
            warnings.warn(
                f"{exc} It was set aside as '{kept.name}' and trial {trial} of agent "
                f"{agent!r} runs again.",
                _results.DamagedFileWarning,
                stacklevel=3,
            )
            continue
        return state
    return None


def _check_config(name: str, config: Any) -> float:
    """Build agent ``name``'s environment, curriculum and agent once; its control step dt."""
    from flexhdp.config import ExperimentConfig
    from flexhdp.training import check_config

    if not isinstance(config, ExperimentConfig):
        raise TypeError(
            "The 'configs' parameter of run_study must map agent names to ExperimentConfig. "
            f"Got {type(config).__name__} for agent {name!r} instead."
        )
    try:
        task = check_config(config)
    except TypeError as exc:
        raise TypeError(f"Agent {name!r}: {exc}") from exc
    except ValueError as exc:
        raise ValueError(f"Agent {name!r}: {exc}") from exc
    return float(task.dt)


def _to_record(
    agent: str, trial: int, seed: np.random.SeedSequence, result: TrialResult, dt: float
) -> TrialRecord:
    entropy = seed.entropy
    assert isinstance(entropy, int)
    return TrialRecord(
        agent=agent,
        trial=trial,
        seed_entropy=entropy,
        spawn_key=tuple(int(k) for k in seed.spawn_key),
        returns=np.asarray(result.returns, dtype=np.float64),
        steps=np.asarray(result.steps, dtype=np.int64),
        phase=np.asarray(result.phase, dtype=np.int64),
        memory_sizes={k: np.asarray(v, dtype=np.int64) for k, v in result.memory_sizes.items()},
        wall_time=np.asarray(result.wall_time, dtype=np.float64),
        trajectories={
            int(ep): {k: np.asarray(v, dtype=np.float64) for k, v in traj.items()}
            for ep, traj in result.trajectories.items()
        },
        state_names=tuple(result.state_names),
        action_names=tuple(result.action_names),
        dt=dt,
    )


def _to_failure(
    agent: str, trial: int, seed: np.random.SeedSequence, failure: TrialFailure
) -> FailureRecord:
    entropy = seed.entropy
    assert isinstance(entropy, int)
    return FailureRecord(
        agent=agent,
        trial=trial,
        seed_entropy=entropy,
        spawn_key=tuple(int(k) for k in seed.spawn_key),
        error_type=failure.error_type,
        message=failure.message,
        traceback=failure.traceback,
        wall_time=failure.wall_time,
    )


def run_study(
    configs: Mapping[str, ExperimentConfig],
    out_dir: str | os.PathLike[str],
    *,
    trials: int,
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
    trials : int
        Trials per agent (>= 1). A directory holding fewer trials of the same study is reused
        and grows: the missing trials are run. One holding more is refused
        (:class:`StudyMismatchError`): its curves and report would leave trials out.
    root_seed : int
        Root seed; see :func:`trial_seeds`.
    n_jobs, backend, scheduler, progress
        As in :func:`map_trials`.
    retry_failed : bool
        Run trials again that failed in an earlier call (by default a failure is a result).
    trial_fn : callable, optional
        As in :func:`map_trials`.

    Returns
    -------
    StudySummary

    Raises
    ------
    StudyMismatchError
        If ``out_dir`` holds a study with another configuration or root seed, or more trials
        than ``trials``, or is a non-empty directory without a study. Nothing is written in
        that case.
    ValueError, TypeError
        On invalid parameters, an unknown env id or env keyword, or a curriculum or agent that
        does not fit the environment: each configuration's environment, curriculum and agent
        are built once (:func:`flexhdp.training.check_config`) before anything is written.
    ImportError
        If backend="dask" and dask.distributed is not installed (before anything is written).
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
    if not isinstance(configs, Mapping) or not configs:
        raise ValueError(
            "The 'configs' parameter of run_study must be a non-empty mapping of agent names to "
            f"ExperimentConfig. Got {configs!r} instead."
        )
    for name in configs:
        if not isinstance(name, str) or not _AGENT_NAME.match(name):
            raise ValueError(
                "The agent names of run_study must be non-empty strings of letters, digits and "
                f"'_.+-' (they name files). Got {name!r} instead."
            )
    _check_int("trials", trials, 1, "run_study")
    _check_int("root_seed", root_seed, 0, "run_study")
    _check_execution(n_jobs, backend, scheduler, "run_study")
    out = Path(out_dir)
    # Every check comes before the first file is written: a refused study leaves no trace.
    dts = {name: _check_config(name, cfg) for name, cfg in configs.items()}
    study = _study_dict(configs, trials, root_seed)
    _prepare_out_dir(out, study)

    # A study killed while writing leaves a temporary file behind; it is never a result.
    _results.remove_temp_files(out)
    seeds = trial_seeds(root_seed, list(configs), trials)
    todo: list[tuple[str, int]] = []
    n_reused = 0
    for name in configs:
        for t in range(trials):
            state = _finished(out, name, t)
            if state is None or (state == "failed" and retry_failed):
                todo.append((name, t))
            else:
                n_reused += 1
    tasks = [(configs[a], seeds[(a, t)], _record_episodes(configs[a])) for a, t in todo]
    for index, outcome in map_trials(
        tasks,
        n_jobs=n_jobs,
        backend=backend,
        scheduler=scheduler,
        progress=progress,
        trial_fn=trial_fn,
        desc=f"{len(configs)} agent(s) x {trials} trial(s)",
    ):
        agent, t = todo[index]
        ok_path = _results.trial_path(out, agent, t)
        bad_path = _results.failure_path(out, agent, t)
        if isinstance(outcome, TrialFailure):
            _results.write_failure(bad_path, _to_failure(agent, t, seeds[(agent, t)], outcome))
            ok_path.unlink(missing_ok=True)
        else:
            record = _to_record(agent, t, seeds[(agent, t)], outcome, dts[agent])
            _results.write_trial(ok_path, record)
            bad_path.unlink(missing_ok=True)

    session = {
        "started": started,
        "finished": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "wall_time_s": time.perf_counter() - t_start,
        "trials_run": len(todo),
        "trials_reused": n_reused,
        "n_jobs": int(n_jobs),
        "effective_n_jobs": _effective_n_jobs(n_jobs, backend),
        "backend": backend,
        "scheduler": scheduler,
    }
    failures = assemble_study(out, session=session)
    return StudySummary(
        out_dir=out,
        agents=tuple(configs),
        trials=trials,
        n_run=len(todo),
        n_reused=n_reused,
        failures=tuple(failures),
        wall_time=time.perf_counter() - t_start,
    )


def _effective_n_jobs(n_jobs: int, backend: str) -> int | None:
    if backend != "loky":
        return None
    import joblib

    return int(joblib.effective_n_jobs(n_jobs))


def choose_flight(records: Sequence[TrialRecord], episode: int) -> TrialRecord | None:
    """The trial whose return in ``episode`` is closest to the median over ``records``.

    Ties go to the lowest trial index; trials that did not record ``episode`` are skipped.
    This is the flight shown in Figures 8 and 9 ("a single simulation" of a typical agent).

    Parameters
    ----------
    records : sequence of TrialRecord
        Successful trials of one agent.
    episode : int
        1-based episode number.

    Returns
    -------
    TrialRecord or None
        None when no trial recorded ``episode``.
    """
    candidates = [r for r in records if episode in r.trajectories]
    if not candidates:
        return None
    median = float(np.median([r.returns[episode - 1] for r in records]))
    return min(candidates, key=lambda r: (abs(float(r.returns[episode - 1]) - median), r.trial))


def _previous_sessions(path: Path, fingerprint: str) -> list[Any]:
    """The run history in the manifest ``path`` of this study; a damaged one is set aside."""
    if not path.is_file():
        return []
    try:
        old = _results.read_json(path)
        study = old.get("study", {})
        timings = old.get("timings", {})
        sessions = timings.get("sessions", []) if isinstance(timings, dict) else None
        if not isinstance(study, dict) or not isinstance(sessions, list):
            raise _results.ResultsFileError(
                f"'{path}' is not a manifest written by flexhdp (its 'study' or "
                "'timings.sessions' is missing or of the wrong type)."
            )
    except _results.ResultsFileError as exc:
        kept = _results.set_aside(path)
        warnings.warn(
            f"{exc} It was set aside as '{kept.name}'; the run history in {path.name} starts anew.",
            _results.DamagedFileWarning,
            stacklevel=3,
        )
        return []
    return list(sessions) if study.get("fingerprint") == fingerprint else []


def assemble_study(
    out_dir: str | os.PathLike[str], *, session: Mapping[str, Any] | None = None
) -> list[FailureRecord]:
    """Build ``curves.csv``, ``trajectories.npz`` and ``manifest.json`` from ``trials/``.

    Parameters
    ----------
    out_dir : path-like
        A results directory with ``config.toml``.
    session : mapping, optional
        Timing and execution facts of the call that ran the trials, appended to the manifest's
        list of sessions together with this machine's :func:`flexhdp.provenance.collect`.

    Returns
    -------
    list of FailureRecord
        The failed trials.
    """
    out = Path(out_dir)
    study = _results.read_study_config(out / _results.CONFIG)
    agents: list[str] = list(study["study"]["agents"])
    trials = int(study["study"]["trials"])
    records: dict[str, list[TrialRecord]] = {a: [] for a in agents}
    failures: list[FailureRecord] = []
    missing: list[str] = []
    for agent in agents:
        for t in range(trials):
            ok = _results.trial_path(out, agent, t)
            bad = _results.failure_path(out, agent, t)
            if ok.is_file():
                records[agent].append(_results.read_trial(ok))
            elif bad.is_file():
                failures.append(_results.read_failure(bad))
            else:
                missing.append(f"{agent}/{t}")
    _results.write_curves(out / _results.CURVES, [r for a in agents for r in records[a]])
    _results.write_flight_stats(
        out / _results.FLIGHT_STATS, [r for a in agents for r in records[a]]
    )

    flights: list[Flight] = []
    for agent in agents:
        episodes = int(study["agents"][agent]["episodes"])
        chosen = choose_flight(records[agent], episodes)
        if chosen is None:
            continue
        traj = chosen.trajectories[episodes]
        flights.append(
            Flight(
                agent=agent,
                trial=chosen.trial,
                episode=episodes,
                states=traj["states"],
                actions=traj["actions"],
                policy_actions=traj.get("policy_actions", traj["actions"]),
                state_names=chosen.state_names,
                action_names=chosen.action_names,
                dt=chosen.dt,
                episode_return=float(chosen.returns[episodes - 1]),
            )
        )
    _results.write_trajectories(out / _results.TRAJECTORIES, flights)

    manifest_path = out / _results.MANIFEST
    previous = _previous_sessions(manifest_path, study_fingerprint(study))
    compute = {
        a: {
            "trials": len(records[a]),
            "sum_s": math.fsum(float(np.sum(r.wall_time)) for r in records[a]),
            "mean_per_trial_s": (
                math.fsum(float(np.sum(r.wall_time)) for r in records[a]) / len(records[a])
                if records[a]
                else None
            ),
        }
        for a in agents
    }
    # CPU, BLAS kernel, numpy/numba targets, libc: why two machines differ in the last bits.
    # Each session keeps its own, so a study resumed elsewhere records both machines.
    machine = _provenance.collect()
    manifest = {
        "format_version": 1,
        "study": {
            "agents": agents,
            "trials": trials,
            "root_seed": int(study["study"]["root_seed"]),
            "seed_scheme": SEED_SCHEME,
            "seed_keys": {a: agent_seed_key(a) for a in agents},
            "fingerprint": study_fingerprint(study),
            "record_episodes": study["study"]["record_episodes"],
        },
        "status": "complete" if not failures and not missing else "incomplete",
        "counts": {
            "expected": trials * len(agents),
            "succeeded": sum(len(v) for v in records.values()),
            "failed": len(failures),
            "missing": len(missing),
        },
        "failures": [
            {
                "agent": f.agent,
                "trial": f.trial,
                "seed": {"entropy": f.seed_entropy, "spawn_key": list(f.spawn_key)},
                "error_type": f.error_type,
                "message": f.message,
            }
            for f in failures
        ],
        "missing": missing,
        "flights": [
            {"agent": f.agent, "trial": f.trial, "episode": f.episode, "key": f.key}
            for f in flights
        ],
        "flight_rule": (
            "final episode of the trial whose final-episode return is closest to the median "
            "(ties: lowest trial index)"
        ),
        "timings": {
            "compute": compute,
            "sessions": (
                [*previous, {**session, "provenance": machine}] if session is not None else previous
            ),
        },
        "environment": {**_results.environment_info(), "provenance": machine},
    }
    _results.write_json(manifest_path, manifest)
    return failures
