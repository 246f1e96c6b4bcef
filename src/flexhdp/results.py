"""Result files of a study: written atomically, read back by the figures and the report.

A results directory holds (paper Section VI: the learning curves of Figures 6-7 and the single
flight of Figures 8-9 are computed from these files only, never by re-running training):

==========================  ==================================================================
``config.toml``             the resolved configuration of every agent and the study settings
``trials/<agent>/``         one file per finished trial: ``trial-0007.npz`` (success) or
                            ``trial-0007.failed.json`` (the error); this is what makes a study
                            resumable
``curves.csv``              tidy learning curves: one row per (agent, trial, episode)
``trajectories.npz``        compressed state/action histories of the chosen flights
``flight_stats.csv``        per recorded episode of every trial: return, steps, and the
                            largest |value| and final value of every state
``manifest.json``           package versions, git commit, host, seeds, timings, failures, and
                            the machine of each run (:mod:`flexhdp.provenance`)
``bounds.json``             reference returns of the task (do nothing, PD, optimal control)
``figures/``, ``report.md`` made by :mod:`flexhdp.plotting` and :mod:`flexhdp.report`
==========================  ==================================================================

Every file is written to a temporary file in the same directory and moved into place with
:func:`os.replace`, so a reader (or a study killed at any instant) sees either the old file or
the complete new one, never a partial file.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import io
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import tomli_w

__all__ = [
    "BOUNDS",
    "CONFIG",
    "CURVES",
    "CURVE_COLUMNS",
    "FIGURES_DIR",
    "FLIGHT_STATS",
    "MANIFEST",
    "REPORT",
    "TEMP_FILE",
    "TRAJECTORIES",
    "TRIALS_DIR",
    "Curves",
    "DamagedFileWarning",
    "FailureRecord",
    "Flight",
    "ResultsFileError",
    "TrialRecord",
    "atomic_write",
    "atomic_write_text",
    "environment_info",
    "failure_path",
    "read_bounds",
    "read_curves",
    "read_failure",
    "read_flight_stats",
    "read_json",
    "read_study_config",
    "read_trajectories",
    "read_trial",
    "remove_temp_files",
    "set_aside",
    "trial_path",
    "write_bounds",
    "write_curves",
    "write_failure",
    "write_flight_stats",
    "write_json",
    "write_study_config",
    "write_trajectories",
    "write_trial",
]

CONFIG = "config.toml"
CURVES = "curves.csv"
TRAJECTORIES = "trajectories.npz"
FLIGHT_STATS = "flight_stats.csv"
MANIFEST = "manifest.json"
BOUNDS = "bounds.json"
REPORT = "report.md"
TRIALS_DIR = "trials"
FIGURES_DIR = "figures"

#: Columns of ``curves.csv``, in order. ``episode`` is 1-based (the paper's "training episode
#: number"); ``return`` is the episode's sum of rho(s_t, a_t); the memory sizes are counted after
#: the end-of-episode purge; ``wall_time_s`` is the episode's wall-clock time in seconds.
CURVE_COLUMNS = (
    "agent",
    "trial",
    "episode",
    "return",
    "steps",
    "phase",
    "actor_size",
    "critic_size",
    "model_size",
    "wall_time_s",
)

_FORMAT_VERSION = 1


class ResultsFileError(ValueError):
    """A results file is truncated, damaged or not in the format flexhdp writes."""


class DamagedFileWarning(UserWarning):
    """A damaged results file was set aside (see :func:`set_aside`) and will be made again."""


_Reader = TypeVar("_Reader", bound=Callable[..., Any])


def _reader(what: str) -> Callable[[_Reader], _Reader]:
    """Turn the format errors of a reader of ``path`` into a :class:`ResultsFileError`."""

    def decorate(fn: _Reader) -> _Reader:
        @functools.wraps(fn)
        def read(path: str | os.PathLike[str], *args: Any, **kwargs: Any) -> Any:
            try:
                return fn(path, *args, **kwargs)
            except ResultsFileError:
                raise
            except (ValueError, KeyError, IndexError, TypeError, EOFError, zipfile.BadZipFile) as e:
                raise ResultsFileError(
                    f"'{path}' cannot be read as {what}; it is truncated, damaged or not written "
                    f"by flexhdp ({type(e).__name__}: {e})."
                ) from e

        return read  # type: ignore[return-value]

    return decorate


# --------------------------------------------------------------------------------------------
# atomic writes
# --------------------------------------------------------------------------------------------
def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[Any]:
    """Open a temporary file next to ``path``; on success move it onto ``path``.

    Parameters
    ----------
    path : path-like
        Final file name. Its directory is created if missing.
    mode : {"wb", "w"}
        Binary or text (UTF-8, ``\\n`` line endings).

    Notes
    -----
    The data is flushed and fsync-ed before :func:`os.replace`, which is atomic on POSIX and
    Windows when source and target are on the same file system (hence the same directory). On an
    exception the temporary file is removed and ``path`` is left untouched. The file gets the
    permissions :func:`open` would have given it (the temporary file is created 0600).
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"The 'mode' parameter of atomic_write must be 'wb' or 'w'. Got {mode!r}.")
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:  # name the file to be written, not the temporary one
        raise type(exc)(exc.errno, exc.strerror, str(target)) from exc
    try:
        if mode == "w":
            handle: Any = open(fd, "w", encoding="utf-8", newline="\n")  # noqa: SIM115
        else:
            handle = open(fd, "wb")  # noqa: SIM115
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp_name, _default_mode())
        os.replace(tmp_name, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise


#: Names of the temporary files of :func:`atomic_write`: ``.<name>.<8 random chars>.tmp``.
TEMP_FILE = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")


def remove_temp_files(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files :func:`atomic_write` left in a results directory.

    A process killed while writing leaves its temporary file behind; it is never a result.
    Only names of the :data:`TEMP_FILE` pattern are removed, in the directories flexhdp writes
    to: the directory itself, ``figures/`` and ``trials/<agent>/``.

    Returns
    -------
    list of Path
        The files removed.
    """
    root = Path(out_dir)
    dirs = [root, root / FIGURES_DIR]
    trials = root / TRIALS_DIR
    if trials.is_dir():
        dirs += sorted(p for p in trials.iterdir() if p.is_dir())
    removed = []
    for d in dirs:
        if not d.is_dir():
            continue
        for p in sorted(d.iterdir()):
            if TEMP_FILE.match(p.name) and p.is_file():
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed


def set_aside(path: str | os.PathLike[str], suffix: str = ".corrupt") -> Path:
    """Rename a damaged file to ``<name>.corrupt`` (``.corrupt.1``, ... if taken); keep it.

    Returns
    -------
    Path
        The new name.
    """
    src = Path(path)
    target = src.with_name(src.name + suffix)
    n = 0
    while target.exists():
        n += 1
        target = src.with_name(f"{src.name}{suffix}.{n}")
    os.replace(src, target)
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_write(path, "w") as fh:
        fh.write(text)


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> None:
    """Write ``data`` as indented, key-sorted JSON, atomically."""
    atomic_write_text(
        path, json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n"
    )


@_reader("a JSON object")
def read_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a JSON object written by :func:`write_json`.

    Raises
    ------
    ResultsFileError
        If the file is not a JSON object (e.g. truncated).
    """
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    if not isinstance(data, dict):
        raise ResultsFileError(f"'{path}' does not hold a JSON object.")
    return data


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serialisable")


# --------------------------------------------------------------------------------------------
# per-trial records
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrialRecord:
    """One finished trial as stored on disk.

    Attributes
    ----------
    agent : str
        Agent (configuration) name, e.g. ``"paper-ffa"``.
    trial : int
        Trial index, 0-based.
    seed_entropy : int
        ``SeedSequence.entropy`` of the trial's seed.
    spawn_key : tuple of int
        ``SeedSequence.spawn_key`` of the trial's seed; with ``seed_entropy`` it recreates the
        trial alone: ``numpy.random.SeedSequence(seed_entropy, spawn_key=spawn_key)``.
    returns : ndarray, shape (n_episodes,)
        Episode returns, sum of rho(s_t, a_t) over the visited steps.
    steps : ndarray of int, shape (n_episodes,)
        Steps taken in each episode (150 at most for the quadrotor).
    phase : ndarray of int, shape (n_episodes,)
        Curriculum phase of each episode (1-based as reported by the agent).
    memory_sizes : dict of str to ndarray of int, shape (n_episodes,)
        Samples stored after the end-of-episode purge; keys ``"actor"``, ``"critic"``, ``"model"``.
    wall_time : ndarray, shape (n_episodes,)
        Wall-clock time of each episode [s].
    trajectories : dict of int to dict of str to ndarray
        1-based episode number -> ``{"states": (T+1, n_s), "actions": (T, n_a),
        "policy_actions": (T, n_a)}``; ``actions`` are the executed (explored, clipped) ones.
    state_names, action_names : tuple of str
        Names of the state and action components of the trajectories.
    dt : float
        Control step of the trajectories [s].
    """

    agent: str
    trial: int
    seed_entropy: int
    spawn_key: tuple[int, ...]
    returns: np.ndarray
    steps: np.ndarray
    phase: np.ndarray
    memory_sizes: dict[str, np.ndarray]
    wall_time: np.ndarray
    trajectories: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)
    state_names: tuple[str, ...] = ()
    action_names: tuple[str, ...] = ()
    dt: float = float("nan")

    @property
    def n_episodes(self) -> int:
        """Number of episodes."""
        return int(self.returns.shape[0])


@dataclass(frozen=True)
class FailureRecord:
    """A trial that raised or produced a non-finite return.

    Attributes
    ----------
    agent, trial, seed_entropy, spawn_key
        As in :class:`TrialRecord`.
    error_type : str
        Exception class name (``"NonFiniteReturn"`` for NaN/inf returns).
    message : str
        The error message.
    traceback : str
        Formatted traceback from the worker ("" when there is none).
    wall_time : float
        Seconds spent before the failure.
    """

    agent: str
    trial: int
    seed_entropy: int
    spawn_key: tuple[int, ...]
    error_type: str
    message: str
    traceback: str = ""
    wall_time: float = float("nan")


def trial_path(out_dir: str | os.PathLike[str], agent: str, trial: int) -> Path:
    """File of a successful trial: ``out_dir/trials/<agent>/trial-0007.npz``."""
    return Path(out_dir) / TRIALS_DIR / agent / f"trial-{trial:04d}.npz"


def failure_path(out_dir: str | os.PathLike[str], agent: str, trial: int) -> Path:
    """File of a failed trial: ``out_dir/trials/<agent>/trial-0007.failed.json``."""
    return Path(out_dir) / TRIALS_DIR / agent / f"trial-{trial:04d}.failed.json"


def write_trial(path: str | os.PathLike[str], record: TrialRecord) -> None:
    """Write a :class:`TrialRecord` as a compressed ``.npz``, atomically."""
    meta = {
        "format_version": _FORMAT_VERSION,
        "agent": record.agent,
        "trial": int(record.trial),
        "seed_entropy": int(record.seed_entropy),
        "spawn_key": [int(k) for k in record.spawn_key],
        "state_names": list(record.state_names),
        "action_names": list(record.action_names),
        "dt": float(record.dt),
        "memories": sorted(record.memory_sizes),
        "episodes_recorded": sorted(int(e) for e in record.trajectories),
    }
    arrays: dict[str, np.ndarray] = {
        "meta": np.array(json.dumps(meta, sort_keys=True)),
        "returns": np.asarray(record.returns, dtype=np.float64),
        "steps": np.asarray(record.steps, dtype=np.int64),
        "phase": np.asarray(record.phase, dtype=np.int64),
        "wall_time": np.asarray(record.wall_time, dtype=np.float64),
    }
    for name, sizes in record.memory_sizes.items():
        arrays[f"memory_{name}"] = np.asarray(sizes, dtype=np.int64)
    for episode, traj in record.trajectories.items():
        for key, value in traj.items():
            arrays[f"traj_{int(episode)}_{key}"] = np.asarray(value, dtype=np.float64)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
    with atomic_write(path, "wb") as fh:
        fh.write(buffer.getvalue())


@_reader("a trial file")
def read_trial(path: str | os.PathLike[str]) -> TrialRecord:
    """Read a :class:`TrialRecord` written by :func:`write_trial`.

    Raises
    ------
    ResultsFileError
        If the file is empty, truncated or not a trial file.
    """
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        trajectories: dict[int, dict[str, np.ndarray]] = {}
        prefix_len = len("traj_")
        for key in data.files:
            if key.startswith("traj_"):
                episode_str, name = key[prefix_len:].split("_", 1)
                trajectories.setdefault(int(episode_str), {})[name] = data[key]
        return TrialRecord(
            agent=meta["agent"],
            trial=int(meta["trial"]),
            seed_entropy=int(meta["seed_entropy"]),
            spawn_key=tuple(int(k) for k in meta["spawn_key"]),
            returns=data["returns"],
            steps=data["steps"],
            phase=data["phase"],
            memory_sizes={name: data[f"memory_{name}"] for name in meta["memories"]},
            wall_time=data["wall_time"],
            trajectories=dict(sorted(trajectories.items())),
            state_names=tuple(meta["state_names"]),
            action_names=tuple(meta["action_names"]),
            dt=float(meta["dt"]),
        )


def write_failure(path: str | os.PathLike[str], record: FailureRecord) -> None:
    """Write a :class:`FailureRecord` as JSON, atomically."""
    write_json(
        path,
        {
            "format_version": _FORMAT_VERSION,
            "agent": record.agent,
            "trial": int(record.trial),
            "seed_entropy": int(record.seed_entropy),
            "spawn_key": [int(k) for k in record.spawn_key],
            "error_type": record.error_type,
            "message": record.message,
            "traceback": record.traceback,
            "wall_time": float(record.wall_time),
        },
    )


@_reader("a failed-trial file")
def read_failure(path: str | os.PathLike[str]) -> FailureRecord:
    """Read a :class:`FailureRecord` written by :func:`write_failure`."""
    d = read_json(path)
    return FailureRecord(
        agent=d["agent"],
        trial=int(d["trial"]),
        seed_entropy=int(d["seed_entropy"]),
        spawn_key=tuple(int(k) for k in d["spawn_key"]),
        error_type=d["error_type"],
        message=d["message"],
        traceback=d.get("traceback", ""),
        wall_time=float(d.get("wall_time", float("nan"))),
    )


# --------------------------------------------------------------------------------------------
# curves.csv
# --------------------------------------------------------------------------------------------
def write_curves(path: str | os.PathLike[str], records: Iterable[TrialRecord]) -> None:
    """Write the tidy ``curves.csv`` (columns :data:`CURVE_COLUMNS`), atomically.

    Rows appear in the order of ``records`` and then by episode. Floats are written with
    :func:`repr`, which round-trips exactly.
    """
    with atomic_write(path, "w") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(CURVE_COLUMNS)
        for rec in records:
            sizes = [rec.memory_sizes.get(k) for k in ("actor", "critic", "model")]
            for e in range(rec.n_episodes):
                writer.writerow(
                    [
                        rec.agent,
                        rec.trial,
                        e + 1,
                        repr(float(rec.returns[e])),
                        int(rec.steps[e]),
                        int(rec.phase[e]),
                        *("" if s is None else int(s[e]) for s in sizes),
                        repr(float(rec.wall_time[e])),
                    ]
                )


@dataclass(frozen=True)
class Curves:
    """The contents of ``curves.csv`` as columns.

    Attributes
    ----------
    columns : dict of str to ndarray, each shape (n_rows,)
        ``agent`` is an object array of str; ``trial``, ``episode``, ``steps``, ``phase`` and the
        memory sizes are int64 (memory sizes -1 where missing); ``return`` and ``wall_time_s``
        are float64.
    """

    columns: dict[str, np.ndarray]

    @property
    def agents(self) -> list[str]:
        """Agent names in order of first appearance."""
        return list(dict.fromkeys(self.columns["agent"].tolist()))

    def trials(self, agent: str) -> np.ndarray:
        """Sorted trial indices present for ``agent``, shape (n_trials,)."""
        return np.unique(self.columns["trial"][self.columns["agent"] == agent])

    def matrix(self, agent: str, column: str = "return") -> np.ndarray:
        """One column of one agent as a (n_trials, n_episodes) array, trials sorted.

        Raises
        ------
        KeyError
            If ``agent`` or ``column`` is not in the file.
        ValueError
            If the trials of ``agent`` do not all have the same episodes.
        """
        if column not in self.columns:
            raise KeyError(f"curves.csv has no column {column!r}; columns: {list(self.columns)}")
        mask = self.columns["agent"] == agent
        if not np.any(mask):
            raise KeyError(f"curves.csv has no agent {agent!r}; agents: {self.agents}")
        trial = self.columns["trial"][mask]
        episode = self.columns["episode"][mask]
        values = self.columns[column][mask]
        trials = np.unique(trial)
        episodes = np.unique(episode)
        if trials.size * episodes.size != values.size:
            raise ResultsFileError(
                f"The trials of agent {agent!r} in curves.csv differ in episodes."
            )
        order = np.lexsort((episode, trial))
        return values[order].reshape(trials.size, episodes.size)

    def episodes(self, agent: str) -> np.ndarray:
        """Sorted 1-based episode numbers of ``agent``, shape (n_episodes,)."""
        return np.unique(self.columns["episode"][self.columns["agent"] == agent])


_INT_COLUMNS = ("trial", "episode", "steps", "phase", "actor_size", "critic_size", "model_size")
_FLOAT_COLUMNS = ("return", "wall_time_s")


@_reader("a curves file")
def read_curves(path: str | os.PathLike[str]) -> Curves:
    """Read ``curves.csv`` into :class:`Curves`.

    Raises
    ------
    ResultsFileError
        If the header is not :data:`CURVE_COLUMNS`, or a row is short or not numeric.
    """
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None or tuple(header) != CURVE_COLUMNS:
            raise ResultsFileError(
                f"'{path}' is not a curves file: expected the columns {', '.join(CURVE_COLUMNS)}."
            )
        rows = list(reader)
    for line, row in enumerate(rows, start=2):
        if len(row) != len(CURVE_COLUMNS):
            raise ResultsFileError(
                f"'{path}' line {line} has {len(row)} values instead of {len(CURVE_COLUMNS)}; "
                "the file is truncated or damaged."
            )
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(CURVE_COLUMNS):
        raw = [r[j] for r in rows]
        if name == "agent":
            cols[name] = np.array(raw, dtype=object)
        elif name in _INT_COLUMNS:
            cols[name] = np.array([int(v) if v != "" else -1 for v in raw], dtype=np.int64)
        else:
            cols[name] = np.array([float(v) for v in raw], dtype=np.float64)
    return Curves(cols)


# --------------------------------------------------------------------------------------------
# flight_stats.csv
# --------------------------------------------------------------------------------------------
def write_flight_stats(path: str | os.PathLike[str], records: Iterable[TrialRecord]) -> None:
    """Write one row per recorded episode of every trial, atomically.

    Columns: ``agent, trial, episode, return, steps``, then ``max_abs_<state>`` and
    ``final_<state>`` for every state of the first record (a study has one environment per
    file; records with other state names are skipped).
    """
    recs = list(records)
    names = next((r.state_names for r in recs if r.trajectories), ())
    header = ["agent", "trial", "episode", "return", "steps"]
    header += [f"max_abs_{n}" for n in names] + [f"final_{n}" for n in names]
    with atomic_write(path, "w") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        for rec in recs:
            if rec.state_names != names:
                continue
            for episode, traj in rec.trajectories.items():
                states = np.asarray(traj["states"])
                writer.writerow(
                    [
                        rec.agent,
                        rec.trial,
                        episode,
                        repr(float(rec.returns[episode - 1])),
                        int(rec.steps[episode - 1]),
                    ]
                    + [repr(float(v)) for v in np.max(np.abs(states), axis=0)]
                    + [repr(float(v)) for v in states[-1]]
                )


@_reader("a flight-statistics file")
def read_flight_stats(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read ``flight_stats.csv`` into columns (``agent`` as str, the rest as numbers)."""
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = list(reader)
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        raw = [r[j] for r in rows]
        if name == "agent":
            cols[name] = np.array(raw, dtype=object)
        elif name in ("trial", "episode", "steps"):
            cols[name] = np.array([int(v) for v in raw], dtype=np.int64)
        else:
            cols[name] = np.array([float(v) for v in raw], dtype=np.float64)
    return cols


# --------------------------------------------------------------------------------------------
# trajectories.npz
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Flight:
    """One recorded episode, as plotted in Figures 8 and 9.

    Attributes
    ----------
    agent : str
    trial : int
        0-based trial index.
    episode : int
        1-based episode number.
    states : ndarray, shape (T+1, n_s)
        s_0 ... s_T in the units of the env (quadrotor: m, m/s, rad, rad/s).
    actions : ndarray, shape (T, n_a)
        Executed actions (after exploration and clipping).
    policy_actions : ndarray, shape (T, n_a)
        The actor's actions before exploration.
    state_names, action_names : tuple of str
    dt : float
        Control step [s].
    episode_return : float
        The episode's return as recorded in ``curves.csv``.
    """

    agent: str
    trial: int
    episode: int
    states: np.ndarray
    actions: np.ndarray
    policy_actions: np.ndarray
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    dt: float
    episode_return: float

    @property
    def key(self) -> str:
        """Name of this flight inside ``trajectories.npz``."""
        return f"{self.agent}/trial-{self.trial:04d}/episode-{self.episode:04d}"

    @property
    def time(self) -> np.ndarray:
        """Time of each state, shape (T+1,) [s]."""
        return np.arange(self.states.shape[0]) * self.dt


def write_trajectories(path: str | os.PathLike[str], flights: Sequence[Flight]) -> None:
    """Write flights to a compressed ``.npz``, atomically."""
    arrays: dict[str, np.ndarray] = {}
    index = []
    for f in flights:
        for name in ("states", "actions", "policy_actions"):
            arrays[f"{f.key}/{name}"] = np.asarray(getattr(f, name), dtype=np.float64)
        index.append(
            {
                "key": f.key,
                "agent": f.agent,
                "trial": int(f.trial),
                "episode": int(f.episode),
                "state_names": list(f.state_names),
                "action_names": list(f.action_names),
                "dt": float(f.dt),
                "episode_return": float(f.episode_return),
            }
        )
    arrays["index"] = np.array(json.dumps(index, sort_keys=True))
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
    with atomic_write(path, "wb") as fh:
        fh.write(buffer.getvalue())


@_reader("a trajectories file")
def read_trajectories(path: str | os.PathLike[str]) -> list[Flight]:
    """Read the flights written by :func:`write_trajectories`."""
    with np.load(path, allow_pickle=False) as data:
        index = json.loads(str(data["index"]))
        return [
            Flight(
                agent=d["agent"],
                trial=int(d["trial"]),
                episode=int(d["episode"]),
                states=data[f"{d['key']}/states"],
                actions=data[f"{d['key']}/actions"],
                policy_actions=data[f"{d['key']}/policy_actions"],
                state_names=tuple(d["state_names"]),
                action_names=tuple(d["action_names"]),
                dt=float(d["dt"]),
                episode_return=float(d["episode_return"]),
            )
            for d in index
        ]


# --------------------------------------------------------------------------------------------
# config.toml, bounds.json
# --------------------------------------------------------------------------------------------
def write_study_config(path: str | os.PathLike[str], study: Mapping[str, Any]) -> None:
    """Write the resolved study configuration as TOML, atomically.

    Parameters
    ----------
    study : mapping
        ``{"study": {...}, "agents": {name: config_to_dict(cfg), ...}}``; must be TOML
        serialisable (no None).
    """
    atomic_write_text(path, tomli_w.dumps(dict(study)))


@_reader("a study configuration (TOML)")
def read_study_config(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a TOML file written by :func:`write_study_config`."""
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def write_bounds(path: str | os.PathLike[str], bounds: Mapping[str, Any]) -> None:
    """Write the task's reference returns (see :mod:`flexhdp.optimal_control`), atomically."""
    write_json(path, bounds)


def read_bounds(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read ``bounds.json``."""
    return read_json(path)


# --------------------------------------------------------------------------------------------
# provenance for manifest.json
# --------------------------------------------------------------------------------------------
_PACKAGES = (
    "flexhdp",
    "numpy",
    "scipy",
    "numba",
    "llvmlite",
    "threadpoolctl",
    "gymnasium",
    "joblib",
    "matplotlib",
    "tqdm",
    "tomli_w",
    "distributed",
)


def environment_info() -> dict[str, Any]:
    """Versions, git commit and host, for ``manifest.json``.

    Returns
    -------
    dict
        ``{"python": ..., "packages": {name: version or None}, "git": {"commit", "dirty"} or
        None, "host": {"name", "platform", "machine", "cpu_count"}}``.
    """
    packages: dict[str, str | None] = {}
    for name in _PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {
        "python": sys.version.split()[0],
        "packages": packages,
        "git": _git_info(),
        "host": {
            "name": platform.node(),
            "platform": platform.platform(),
            "machine": platform.machine(),
            "cpu_count": os.cpu_count(),
        },
    }


def _git_info() -> dict[str, Any] | None:
    """Commit of the source tree the package was imported from, if it is a git checkout, and
    whether the package's files differ from it (``dirty``)."""
    src = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=src, capture_output=True, text=True, timeout=10
        )
        if commit.returncode != 0:
            return None
        # Only the package's own source counts: results written into the checkout do not.
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=normal", "--", "."],
            cwd=src,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit.stdout.strip(), "dirty": bool(status.stdout.strip())}
