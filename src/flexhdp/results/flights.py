"""The recorded flights of a study: ``flight_stats.csv`` and ``trajectories.npz``.

Each trial records the trajectories of a few episodes. ``flight_stats.csv`` summarises every
recorded episode of every trial (return, steps, the largest and the final value of each state);
``trajectories.npz`` holds the full state and action histories of the flights chosen for
Figures 8 and 9, one :class:`Flight` per agent.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from flexhdp.results.files import atomic_write, reader
from flexhdp.results.trials import TrialRecord

__all__ = [
    "Flight",
    "read_flight_stats",
    "read_trajectories",
    "write_flight_stats",
    "write_trajectories",
]


def write_flight_stats(path: str | os.PathLike[str], records: Iterable[TrialRecord]) -> None:
    """Write one row per recorded episode of every trial, atomically.

    Columns: ``agent, trial, episode, return, steps``, then ``max_abs_<state>`` and
    ``final_<state>`` for every state of the first record (a study has one environment per
    file; records with other state names are skipped).
    """
    recs = list(records)
    names = next((r.result.state_names for r in recs if r.result.trajectories), ())
    header = ["agent", "trial", "episode", "return", "steps"]
    header += [f"max_abs_{n}" for n in names] + [f"final_{n}" for n in names]
    with atomic_write(path, "w") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        for rec in recs:
            if rec.result.state_names != names:
                continue
            for episode, traj in rec.result.trajectories.items():
                states = np.asarray(traj["states"])
                writer.writerow(
                    [
                        rec.agent,
                        rec.trial,
                        episode,
                        repr(float(rec.result.returns[episode - 1])),
                        int(rec.result.steps[episode - 1]),
                    ]
                    + [repr(float(v)) for v in np.max(np.abs(states), axis=0)]
                    + [repr(float(v)) for v in states[-1]]
                )


@reader("a flight-statistics file")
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


@reader("a trajectories file")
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
