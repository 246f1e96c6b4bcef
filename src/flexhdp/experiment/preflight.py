"""Every check of a run, made before its first trial and before anything is written.

A run that fails a check after training (a report threshold, an objective state) or after a
first write (a scheduler it cannot reach, after ``config.toml``) either wastes the training
or ties its directory to settings that never ran. :func:`check_run` is the one function that
every command calls with what it has, before it trains or writes: the study runner (and with
it ``experiment``, ``reproduce`` and ``train``), ``tune`` with the configurations its search
space can produce, and ``report`` with its thresholds. It raises the project's parameter
errors (``ValueError``, ``TypeError``, naming the parameter) and, for a scheduler it cannot
reach, ``ConnectionError``.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from flexhdp._validation import fail
from flexhdp.baselines import check_baseline
from flexhdp.config import ExperimentConfig
from flexhdp.envs import make_from_config
from flexhdp.experiment.parallel import check_execution, check_scheduler
from flexhdp.trial_state import check_config

__all__ = ["AGENT_NAME", "check_run", "check_thresholds"]

#: An agent's name: it names files and folders.
AGENT_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


def check_run(
    configs: Mapping[str, ExperimentConfig] | None = None,
    *,
    owner: str,
    n_jobs: Any = 1,
    backend: Any = "loky",
    scheduler: Any = None,
    thresholds: Iterable[Any] | None = None,
    states: Sequence[str] = (),
    connect: bool = True,
) -> dict[str, float]:
    """Check a run before its first trial; each agent's control step dt.

    Parameters
    ----------
    configs : mapping of str to ExperimentConfig, optional
        Agent name -> configuration. Each name must name files (letters, digits, ``_.+-``);
        each configuration's environment, curriculum and agent are built once
        (:func:`flexhdp.trial_state.check_config`), a baseline's model once
        (:func:`flexhdp.baselines.check_baseline`).
    owner : str
        What the messages name as the owner of a bad parameter (``run_study``, ``tune``, ...).
    n_jobs, backend, scheduler
        As in :func:`~flexhdp.experiment.map_trials`; with ``backend="dask"`` and ``connect``
        the scheduler is reached once.
    thresholds : iterable of real, optional
        A report's return thresholds: finite reals.
    states : sequence of str
        State names every configuration's environment must have (an objective's state).

    Raises
    ------
    ValueError, TypeError
        Naming the parameter, the value and what was expected.
    ImportError
        A baseline without Stable-Baselines3, or ``backend="dask"`` without dask.distributed.
    ConnectionError
        If the scheduler cannot be reached.
    """
    if thresholds is not None:
        check_thresholds(thresholds, owner)
    dts: dict[str, float] = {}
    if configs is not None:
        _check_names(configs, owner)
        for name, config in configs.items():
            dts[name] = _check_config(name, config, owner, states)
    check_execution(n_jobs, backend, scheduler, owner)
    if backend == "dask" and connect:
        check_scheduler(scheduler)
    return dts


def check_thresholds(thresholds: Iterable[Any], owner: str) -> tuple[float, ...]:
    """A report's return thresholds: finite reals (a NaN would never be reached)."""
    values = tuple(thresholds)
    for value in values:
        if (
            isinstance(value, bool)
            or not isinstance(value, numbers.Real)
            or not math.isfinite(float(value))
        ):
            fail("threshold", owner, "a finite real number (a return)", value)
    return tuple(float(v) for v in values)


def _check_names(configs: Any, owner: str) -> None:
    expected = "a non-empty mapping of agent names to ExperimentConfig"
    if not isinstance(configs, Mapping):
        fail("configs", owner, expected, configs, TypeError)
    if not configs:
        fail("configs", owner, expected, configs)
    for name in configs:
        if not isinstance(name, str) or not AGENT_NAME.match(name):
            fail(
                "configs",
                owner,
                "keyed by agent names of letters, digits and '_.+-' (they name files)",
                name,
            )


def _check_config(name: str, config: Any, owner: str, states: Sequence[str]) -> float:
    """Build agent ``name``'s environment, curriculum and agent (or its baseline's model) once;
    its control step dt."""
    if not isinstance(config, ExperimentConfig):
        fail(
            "configs",
            owner,
            "a mapping of agent names to ExperimentConfig",
            {name: config},
            TypeError,
        )
    try:
        if config.baseline is not None:
            dt = check_baseline(config)
        else:
            dt = float(check_config(config).dt)
        if states:
            _check_states(config, states)
    except TypeError as exc:
        raise TypeError(f"Agent {name!r}: {exc}") from exc
    except ValueError as exc:
        raise ValueError(f"Agent {name!r}: {exc}") from exc
    return dt


def _check_states(config: ExperimentConfig, states: Sequence[str]) -> None:
    """Each of ``states`` is a state of ``config``'s environment (where it names its states)."""
    env = make_from_config(config.env)
    try:
        names = getattr(env.unwrapped, "state_names", None)
    finally:
        env.close()
    if names is None:
        return
    for state in states:
        if state not in names:
            fail("state", f"the objective of {config.name!r}", f"one of {list(names)}", state)
