"""The parallel executor of trials: local processes (loky) or a ``dask.distributed`` cluster.

:func:`map_trials` runs (configuration, seed) tasks through joblib and yields the results as
they finish. A trial's result is a pure function of its configuration and its seed, so the set
of results does not depend on the number of workers, the backend or the order of completion.
A trial that raises, or returns a non-finite return, is a result too (:class:`TrialFailure`):
the other trials go on. Both the study runner and the tuner run their trials here.
"""

from __future__ import annotations

import importlib.util
import re
import sys
import time
import traceback as _traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import joblib
import numpy as np
from tqdm.auto import tqdm

from flexhdp import baselines, training
from flexhdp._validation import check_choice, check_instance, fail
from flexhdp.config import ExperimentConfig

__all__ = [
    "BACKENDS",
    "TrialFailure",
    "TrialFunction",
    "check_execution",
    "check_scheduler",
    "effective_n_jobs",
    "map_trials",
    "run_config_trial",
]

BACKENDS = ("loky", "dask")

TrialFunction = Callable[..., Any]
"""``trial_fn(config, seed, *, record_episodes=...) -> TrialResult``; default
:func:`run_config_trial`."""

_DASK_MISSING = "backend='dask' needs dask.distributed: pip install 'flexhdp[dask]'"


def run_config_trial(
    config: Any, seed: np.random.SeedSequence, *, record_episodes: Sequence[int] | None = None
) -> Any:
    """The trial of ``config``'s learner: :func:`flexhdp.baselines.run_baseline_trial` for a
    ``[baseline]`` configuration, :func:`flexhdp.training.run_trial` for any other.

    Both are looked up at each call, not bound at import, so that a replaced
    ``flexhdp.training.run_trial`` (a test's stand-in) is the one that runs.
    """
    if isinstance(config, ExperimentConfig) and config.baseline is not None:
        return baselines.run_baseline_trial(config, seed, record_episodes=record_episodes)
    return training.run_trial(config, seed, record_episodes=record_episodes)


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


def check_execution(n_jobs: Any, backend: Any, scheduler: Any, owner: str) -> None:
    """Check the execution settings of :func:`map_trials` for the function ``owner``.

    Raises
    ------
    ValueError, TypeError
        On a zero or non-int ``n_jobs``, an unknown backend, or a scheduler address that does
        not fit the backend.
    ImportError
        If backend="dask" and dask.distributed is not installed.
    """
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int | np.integer):
        fail("n_jobs", owner, "a non-zero int (-1: all cores)", n_jobs, TypeError)
    if n_jobs == 0:
        fail("n_jobs", owner, "a non-zero int (-1: all cores)", n_jobs)
    check_choice(backend, "backend", owner, BACKENDS)
    if backend == "dask" and not (isinstance(scheduler, str) and _is_scheduler_address(scheduler)):
        fail(
            "scheduler",
            owner,
            "the address of a dask.distributed scheduler when backend='dask': "
            "[PROTOCOL://]HOST:PORT with PROTOCOL tcp (the default), tls, ws, wss or ucx, "
            "e.g. 'tcp://10.0.0.1:8786'",
            scheduler,
        )
    if backend == "dask" and importlib.util.find_spec("distributed") is None:
        raise ImportError(_DASK_MISSING)
    if backend == "loky" and scheduler is not None:
        fail(
            "scheduler",
            owner,
            "None with backend='loky' (only used with backend='dask')",
            scheduler,
        )


#: Seconds to wait for the scheduler of a run's check (:func:`check_scheduler`).
SCHEDULER_TIMEOUT_S = 10


def _connect(scheduler: str, timeout: float | None = None) -> Any:
    """A ``distributed.Client`` of ``scheduler``; ``ConnectionError`` naming it if unreachable."""
    try:  # deferred: dask.distributed is the optional [dask] extra, slow to import
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(_DASK_MISSING) from exc
    try:
        return Client(scheduler) if timeout is None else Client(scheduler, timeout=timeout)
    except OSError as exc:
        raise ConnectionError(
            f"Cannot connect to the dask.distributed scheduler at {scheduler!r}: {exc}"
        ) from exc


def check_scheduler(scheduler: str, timeout: float | None = None) -> None:
    """Reach the scheduler once, before a run writes anything.

    Raises
    ------
    ConnectionError
        If it cannot be reached within ``timeout`` seconds (default
        :data:`SCHEDULER_TIMEOUT_S`).
    """
    _connect(scheduler, SCHEDULER_TIMEOUT_S if timeout is None else timeout).close()


_SCHEDULER_ADDRESS = re.compile(
    r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>\d{1,5})$"
)


def _is_scheduler_address(address: str) -> bool:
    """A dask.distributed address: ``[protocol://]host:port``, or ``inproc://...``."""
    if address.startswith("inproc://"):
        return len(address) > len("inproc://")
    match = _SCHEDULER_ADDRESS.match(address)
    return match is not None and 0 < int(match["port"]) < 65536


def effective_n_jobs(n_jobs: int, backend: str) -> int | None:
    """The worker processes ``n_jobs`` means on this machine (loky); None for dask."""
    if backend != "loky":
        return None
    return int(joblib.effective_n_jobs(n_jobs))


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
        ``trial_fn(config, seed, *, record_episodes=...)``; default :func:`run_config_trial`
        (:func:`flexhdp.training.run_trial`, or the baseline's trial for a ``[baseline]``
        configuration). Must be picklable by reference (a module-level function of an
        importable module).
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
    check_execution(n_jobs, backend, scheduler, "map_trials")
    for i, task in enumerate(tasks):
        shape = "a tuple (config, seed) or (config, seed, record_episodes)"
        check_instance(task, f"tasks[{i}]", "map_trials", tuple)
        if len(task) not in (2, 3):
            fail(f"tasks[{i}]", "map_trials", shape, task)
        check_instance(task[1], f"tasks[{i}][1]", "map_trials", np.random.SeedSequence)
    fn = trial_fn if trial_fn is not None else run_config_trial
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
            assert scheduler is not None  # check_execution
            client = _connect(scheduler)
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
