"""The file of one finished trial: ``trials/<agent>/trial-NNNN.npz`` or ``.failed.json``.

A study writes each trial's file the moment the trial finishes; these files are what makes a
study resumable, and every study-wide file (curves, flights, manifest) is assembled from them.
A successful trial is a :class:`TrialRecord` (returns, steps, phases and memory sizes per
episode, the recorded trajectories, and the seed that recreates the trial alone); a failed one
is a :class:`FailureRecord` (the error and its traceback).
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.mlac.decision import Decision
from flexhdp.results.files import atomic_write, read_json, reader, write_json
from flexhdp.results.identity import TRIAL_FORMAT_VERSION, TrialIdentity
from flexhdp.results.layout import TRIALS_DIR

__all__ = [
    "HELD_OUT_CURVES",
    "HELD_OUT_FIELDS",
    "FailureRecord",
    "TrialRecord",
    "failure_path",
    "read_failure",
    "read_trial",
    "trial_path",
    "write_failure",
    "write_trial",
]

#: The per-episode held-out arrays of a trial (NaN where not measured; absent in older files).
HELD_OUT_CURVES = ("held_out_mean", "held_out_worst", "held_out_out_of_bounds")
#: The final held-out flights' arrays (empty where none; absent in older files).
_HELD_OUT_FINAL = {
    "held_out_starts": np.float64,
    "held_out_returns": np.float64,
    "held_out_crashes": np.bool_,
    # the figures' flights: float32 halves a study's trial files and draws the same
    "held_out_flights": np.float32,
}
#: Every held-out field of a trial record (and of training's ``TrialResult``).
HELD_OUT_FIELDS = (*HELD_OUT_CURVES, "evaluation_time", *_HELD_OUT_FINAL)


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
    greedy_returns : ndarray, shape (n_episodes,)
        Greedy return measured after each episode (:mod:`flexhdp.greedy`), NaN where none
        was; all NaN when not given (and in the files of studies that measured none).
    decisions : tuple of Decision
        The automatic curriculum's decisions (:class:`flexhdp.mlac.decision.Decision`); empty
        for a scripted curriculum and in older files.
    episodes : int, optional
        Episodes the study ran the trial for; None (the default): the length of ``returns``,
        and in the files of format 1.
    fingerprint : str, optional
        Fingerprint of the agent's configuration in its study; None in the files of format 1
        and in records not made by a study.
    format_version : int
        Format of the file it was read from (:data:`~flexhdp.results.identity.
        TRIAL_FORMAT_VERSION` for a record made now).
    held_out_mean, held_out_worst, held_out_out_of_bounds : ndarray, shape (n_episodes,)
        The held-out evaluation after each episode (:mod:`flexhdp.held_out`): mean return over
        the held-out starts, the worst start's, the share of flights out of bounds; NaN where
        none was measured (and in older files).
    evaluation_time : ndarray, shape (n_episodes,)
        Seconds of each episode's wall time spent on the held-out flights (zeros in older files).
    held_out_starts : ndarray, shape (M, n_s)
        The held-out starts; ``held_out_returns`` (M,) and ``held_out_crashes`` (M,) bool:
        the final evaluated policy's return and out-of-bounds flag from each (empty when none).
    held_out_flights : ndarray, shape (M, T + 1, n_s)
        The final policy's flights from the held-out starts, NaN after a flight that ended
        early (float32 on disk; empty when none).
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
    greedy_returns: np.ndarray = None  # type: ignore[assignment]  # NaN, set in __post_init__
    decisions: tuple[Decision, ...] = ()
    held_out_mean: np.ndarray = None  # type: ignore[assignment]  # NaN, set in __post_init__
    held_out_worst: np.ndarray = None  # type: ignore[assignment]
    held_out_out_of_bounds: np.ndarray = None  # type: ignore[assignment]
    evaluation_time: np.ndarray = None  # type: ignore[assignment]  # zeros
    held_out_starts: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    held_out_returns: np.ndarray = field(default_factory=lambda: np.empty(0))
    held_out_crashes: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=bool))
    held_out_flights: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 0)))
    episodes: int | None = None
    fingerprint: str | None = None
    format_version: int = TRIAL_FORMAT_VERSION

    def __post_init__(self) -> None:
        for name in ("greedy_returns", *HELD_OUT_CURVES):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(self.returns.shape, np.nan))
        if self.evaluation_time is None:
            object.__setattr__(self, "evaluation_time", np.zeros(self.returns.shape))

    @property
    def has_held_out(self) -> bool:
        """Whether the trial measured a held-out return."""
        return bool(np.any(np.isfinite(self.held_out_mean)))

    @property
    def identity(self) -> TrialIdentity:
        """The study trial this record was made for."""
        return _identity_of(self, self.n_episodes if self.episodes is None else self.episodes)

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
    episodes, fingerprint, format_version
        As in :class:`TrialRecord` (``episodes`` None: not recorded, in files of format 1).
    """

    agent: str
    trial: int
    seed_entropy: int
    spawn_key: tuple[int, ...]
    error_type: str
    message: str
    traceback: str = ""
    wall_time: float = float("nan")
    episodes: int | None = None
    fingerprint: str | None = None
    format_version: int = TRIAL_FORMAT_VERSION

    @property
    def identity(self) -> TrialIdentity:
        """The study trial this record was made for."""
        return _identity_of(self, self.episodes)


def trial_path(out_dir: str | os.PathLike[str], agent: str, trial: int) -> Path:
    """File of a successful trial: ``out_dir/trials/<agent>/trial-0007.npz``."""
    return Path(out_dir) / TRIALS_DIR / agent / f"trial-{trial:04d}.npz"


def failure_path(out_dir: str | os.PathLike[str], agent: str, trial: int) -> Path:
    """File of a failed trial: ``out_dir/trials/<agent>/trial-0007.failed.json``."""
    return Path(out_dir) / TRIALS_DIR / agent / f"trial-{trial:04d}.failed.json"


def write_trial(path: str | os.PathLike[str], record: TrialRecord) -> None:
    """Write a :class:`TrialRecord` as a compressed ``.npz``, atomically."""
    meta = {
        **_identity_fields(record.identity),
        "state_names": list(record.state_names),
        "action_names": list(record.action_names),
        "dt": float(record.dt),
        "memories": sorted(record.memory_sizes),
        "episodes_recorded": sorted(int(e) for e in record.trajectories),
        # small, and read with the rest of the metadata (NaN is written as JSON's NaN)
        "decisions": [d.to_dict() for d in record.decisions],
    }
    arrays: dict[str, np.ndarray] = {
        "meta": np.array(json.dumps(meta, sort_keys=True)),
        "returns": np.asarray(record.returns, dtype=np.float64),
        "steps": np.asarray(record.steps, dtype=np.int64),
        "phase": np.asarray(record.phase, dtype=np.int64),
        "wall_time": np.asarray(record.wall_time, dtype=np.float64),
        "greedy_returns": np.asarray(record.greedy_returns, dtype=np.float64),
        "evaluation_time": np.asarray(record.evaluation_time, dtype=np.float64),
    }
    for name in HELD_OUT_CURVES:
        arrays[name] = np.asarray(getattr(record, name), dtype=np.float64)
    for name, dtype in _HELD_OUT_FINAL.items():
        arrays[name] = np.asarray(getattr(record, name), dtype=dtype)
    for name, sizes in record.memory_sizes.items():
        arrays[f"memory_{name}"] = np.asarray(sizes, dtype=np.int64)
    for episode, traj in record.trajectories.items():
        for key, value in traj.items():
            arrays[f"traj_{int(episode)}_{key}"] = np.asarray(value, dtype=np.float64)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
    with atomic_write(path, "wb") as fh:
        fh.write(buffer.getvalue())


@reader("a trial file")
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
            # absent from the files of studies that measured no greedy return
            greedy_returns=(
                data["greedy_returns"]
                if "greedy_returns" in data.files
                else np.full(data["returns"].shape, np.nan)
            ),
            trajectories=dict(sorted(trajectories.items())),
            state_names=tuple(meta["state_names"]),
            action_names=tuple(meta["action_names"]),
            dt=float(meta["dt"]),
            decisions=tuple(Decision.from_dict(d) for d in meta.get("decisions", ())),
            **_recorded_identity(meta),
            # absent from the files of studies before the held-out evaluation
            **{k: data[k] for k in HELD_OUT_FIELDS if k in data.files},
        )


def write_failure(path: str | os.PathLike[str], record: FailureRecord) -> None:
    """Write a :class:`FailureRecord` as JSON, atomically."""
    write_json(
        path,
        {
            **_identity_fields(record.identity),
            "error_type": record.error_type,
            "message": record.message,
            "traceback": record.traceback,
            "wall_time": float(record.wall_time),
        },
    )


@reader("a failed-trial file")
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
        **_recorded_identity(d),
    )


def _identity_fields(identity: TrialIdentity) -> dict[str, Any]:
    """A trial file's identity fields, written now in :data:`TRIAL_FORMAT_VERSION`."""
    fields: dict[str, Any] = {
        "format_version": TRIAL_FORMAT_VERSION,
        "agent": identity.agent,
        "trial": identity.trial,
        "seed_entropy": identity.seed_entropy,
        "spawn_key": list(identity.spawn_key),
    }
    # A field not known is left out, as format 1 left it out.
    if identity.episodes is not None:
        fields["episodes"] = identity.episodes
    if identity.fingerprint is not None:
        fields["fingerprint"] = identity.fingerprint
    return fields


def _recorded_identity(meta: dict[str, Any]) -> dict[str, Any]:
    """The identity fields beyond agent, trial and seed that a file records (format 1: none)."""
    episodes = meta.get("episodes")
    fingerprint = meta.get("fingerprint")
    return {
        "episodes": None if episodes is None else int(episodes),
        "fingerprint": None if fingerprint is None else str(fingerprint),
        "format_version": int(meta.get("format_version", 1)),
    }


def _identity_of(record: TrialRecord | FailureRecord, episodes: int | None) -> TrialIdentity:
    """The identity a trial or failure record carries, with ``episodes`` as it resolves them."""
    return TrialIdentity(
        agent=record.agent,
        trial=int(record.trial),
        seed_entropy=int(record.seed_entropy),
        spawn_key=tuple(int(k) for k in record.spawn_key),
        episodes=None if episodes is None else int(episodes),
        fingerprint=record.fingerprint,
        format_version=record.format_version,
    )
