"""The file of one finished trial: ``trials/<agent>/trial-NNNN.npz`` or ``.failed.json``.

A study writes each trial's file the moment the trial finishes; these files are what makes a
study resumable, and every study-wide file (curves, flights, manifest) is assembled from them.
A successful trial is a :class:`TrialRecord`: the trial's identity (agent, index, the seed that
recreates it alone, :class:`~flexhdp.results.identity.TrialIdentity`) and the learner's
:class:`~flexhdp.results.trial_result.TrialResult`; a failed one is a :class:`FailureRecord`
(the identity, the error and its traceback).
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.mlac.decision import Decision
from flexhdp.results.files import atomic_write, read_json, reader, write_json
from flexhdp.results.identity import TRIAL_FORMAT_VERSION, TrialIdentity
from flexhdp.results.layout import TRIALS_DIR
from flexhdp.results.trial_result import (
    HELD_OUT_CURVES,
    HELD_OUT_FIELDS,
    HELD_OUT_FINAL,
    TrialResult,
)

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

#: The dtypes on disk of the final held-out flights' arrays (:data:`~flexhdp.results.
#: trial_result.HELD_OUT_FINAL`: starts, returns, crashes, flights); the figures' flights as
#: float32, which halves a study's trial files and draws the same.
_HELD_OUT_FINAL = dict(
    zip(HELD_OUT_FINAL, (np.float64, np.float64, np.bool_, np.float32), strict=True)
)


@dataclass(frozen=True, eq=False)
class TrialRecord:
    """One finished trial as a study stores it: the trial it was made for and its result.

    Attributes
    ----------
    identity : TrialIdentity
        The study trial (agent, trial index, seed, episodes, configuration fingerprint, format
        version); with the seed the trial is recreated alone:
        ``numpy.random.SeedSequence(identity.seed_entropy, spawn_key=identity.spawn_key)``.
        ``identity.episodes`` is the episodes the study ran the trial for (in a file of format
        1, which does not record them, the length of the returns).
    result : TrialResult
        What the learner's trial returned (:mod:`flexhdp.results.trial_result`); in a file,
        the held-out flights are float32 and the fields an older file lacks take their
        defaults (NaN greedy and held-out returns, zero evaluation time).
    dt : float
        Control step of the trajectories [s] (NaN where the env has none).
    """

    identity: TrialIdentity
    result: TrialResult
    dt: float = float("nan")

    @property
    def agent(self) -> str:
        """The agent's (configuration's) name."""
        return self.identity.agent

    @property
    def trial(self) -> int:
        """The trial's 0-based index."""
        return self.identity.trial


@dataclass(frozen=True)
class FailureRecord:
    """A trial that raised or produced a non-finite return.

    Attributes
    ----------
    identity : TrialIdentity
        As in :class:`TrialRecord` (``episodes`` None: not recorded, in files of format 1).
    error_type : str
        Exception class name (``"NonFiniteReturn"`` for NaN/inf returns).
    message : str
        The error message.
    traceback : str
        Formatted traceback from the worker ("" when there is none).
    wall_time : float
        Seconds spent before the failure.
    """

    identity: TrialIdentity
    error_type: str
    message: str
    traceback: str = ""
    wall_time: float = float("nan")

    @property
    def agent(self) -> str:
        """The agent's (configuration's) name."""
        return self.identity.agent

    @property
    def trial(self) -> int:
        """The trial's 0-based index."""
        return self.identity.trial


def trial_path(out_dir: str | os.PathLike[str], agent: str, trial: int) -> Path:
    """File of a successful trial: ``out_dir/trials/<agent>/trial-0007.npz``."""
    return Path(out_dir) / TRIALS_DIR / agent / f"trial-{trial:04d}.npz"


def failure_path(out_dir: str | os.PathLike[str], agent: str, trial: int) -> Path:
    """File of a failed trial: ``out_dir/trials/<agent>/trial-0007.failed.json``."""
    return Path(out_dir) / TRIALS_DIR / agent / f"trial-{trial:04d}.failed.json"


def write_trial(path: str | os.PathLike[str], record: TrialRecord) -> None:
    """Write a :class:`TrialRecord` as a compressed ``.npz``, atomically.

    A result without a ``phase`` (a learner without a curriculum) is written without the array.
    """
    result = record.result
    meta = {
        **_identity_fields(record.identity),
        "state_names": list(result.state_names),
        "action_names": list(result.action_names),
        "dt": float(record.dt),
        "memories": sorted(result.memory_sizes),
        "episodes_recorded": sorted(int(e) for e in result.trajectories),
        # small, and read with the rest of the metadata (NaN is written as JSON's NaN)
        "decisions": [d.to_dict() for d in result.decisions],
    }
    arrays: dict[str, np.ndarray] = {
        "meta": np.array(json.dumps(meta, sort_keys=True)),
        "returns": np.asarray(result.returns, dtype=np.float64),
        "steps": np.asarray(result.steps, dtype=np.int64),
        "wall_time": np.asarray(result.wall_time, dtype=np.float64),
        "greedy_returns": np.asarray(result.greedy_returns, dtype=np.float64),
        "evaluation_time": np.asarray(result.evaluation_time, dtype=np.float64),
    }
    if result.phase is not None:
        arrays["phase"] = np.asarray(result.phase, dtype=np.int64)
    for name in HELD_OUT_CURVES:
        arrays[name] = np.asarray(getattr(result, name), dtype=np.float64)
    for name, dtype in _HELD_OUT_FINAL.items():
        arrays[name] = np.asarray(getattr(result, name), dtype=dtype)
    for name, sizes in result.memory_sizes.items():
        arrays[f"memory_{name}"] = np.asarray(sizes, dtype=np.int64)
    for episode, traj in result.trajectories.items():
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
        result = TrialResult(
            returns=data["returns"],
            steps=data["steps"],
            wall_time=data["wall_time"],
            memory_sizes={name: data[f"memory_{name}"] for name in meta["memories"]},
            # absent: a learner without a curriculum
            phase=data["phase"] if "phase" in data.files else None,
            # absent from the files of studies that measured no greedy return
            greedy_returns=(
                data["greedy_returns"]
                if "greedy_returns" in data.files
                else np.full(data["returns"].shape, np.nan)
            ),
            trajectories=dict(sorted(trajectories.items())),
            state_names=tuple(meta["state_names"]),
            action_names=tuple(meta["action_names"]),
            decisions=tuple(Decision.from_dict(d) for d in meta.get("decisions", ())),
            # absent from the files of studies before the held-out evaluation
            **{k: data[k] for k in HELD_OUT_FIELDS if k in data.files},
        )
        identity = _recorded_identity(meta, result.n_episodes)
        return TrialRecord(identity=identity, result=result, dt=float(meta["dt"]))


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
        identity=_recorded_identity(d, None),
        error_type=d["error_type"],
        message=d["message"],
        traceback=d.get("traceback", ""),
        wall_time=float(d.get("wall_time", float("nan"))),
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


def _recorded_identity(meta: dict[str, Any], episodes: int | None) -> TrialIdentity:
    """The identity a file records; ``episodes`` where it records none (format 1)."""
    recorded = meta.get("episodes")
    fingerprint = meta.get("fingerprint")
    return TrialIdentity(
        agent=meta["agent"],
        trial=int(meta["trial"]),
        seed_entropy=int(meta["seed_entropy"]),
        spawn_key=tuple(int(k) for k in meta["spawn_key"]),
        episodes=episodes if recorded is None else int(recorded),
        fingerprint=None if fingerprint is None else str(fingerprint),
        format_version=int(meta.get("format_version", 1)),
    )
