"""``held_out.npz``: every trial's final greedy flights from the held-out starts, per agent.

``curves.csv`` holds the held-out mean, worst start and share out of bounds after each episode;
this file holds what those summarise, for the figures and the report: per agent the starts,
each trial's return and out-of-bounds flag from each start after its final episode, and the
states of one trial's flights (the trial whose held-out mean is closest to the median, ties to
the lowest index, as the flights of ``trajectories.npz`` are chosen).
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from flexhdp import formats
from flexhdp.results.files import ResultsFileError, atomic_write, reader
from flexhdp.results.trials import TrialRecord

__all__ = ["HeldOutResults", "read_held_out", "write_held_out"]


@dataclass(frozen=True, eq=False)
class HeldOutResults:
    """One agent's final held-out flights.

    Attributes
    ----------
    agent : str
    trials : ndarray of int, shape (n_trials,)
    starts : ndarray, shape (M, n_s)
    returns : ndarray, shape (n_trials, M)
    crashes : ndarray of bool, shape (n_trials, M)
    flight_trial : int
        The trial whose flights ``flights`` holds (-1 when none were recorded).
    flights : ndarray, shape (M, T + 1, n_s)
        Its states from each start, NaN after a flight that ended early.
    state_names : tuple of str
    """

    agent: str
    trials: np.ndarray
    starts: np.ndarray
    returns: np.ndarray
    crashes: np.ndarray
    flight_trial: int
    flights: np.ndarray
    state_names: tuple[str, ...]


def _chosen(records: list[TrialRecord]) -> TrialRecord:
    median = float(np.median([r.result.held_out_mean[-1] for r in records]))
    return min(records, key=lambda r: (abs(float(r.result.held_out_mean[-1]) - median), r.trial))


def write_held_out(path: str | os.PathLike[str], records: Iterable[TrialRecord]) -> bool:
    """Write the file for the trials with held-out flights; False (nothing written) if none."""
    by_agent: dict[str, list[TrialRecord]] = {}
    for r in records:
        if r.result.held_out_returns.size and np.isfinite(r.result.held_out_mean[-1]):
            by_agent.setdefault(r.agent, []).append(r)
    if not by_agent:
        return False
    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, dict[str, object]] = {}
    for i, (agent, recs) in enumerate(by_agent.items()):
        chosen = _chosen(recs)
        arrays[f"a{i}_trials"] = np.array([r.trial for r in recs], dtype=np.int64)
        arrays[f"a{i}_starts"] = np.asarray(recs[0].result.held_out_starts, dtype=np.float64)
        arrays[f"a{i}_returns"] = np.stack([r.result.held_out_returns for r in recs])
        arrays[f"a{i}_crashes"] = np.stack([r.result.held_out_crashes for r in recs]).astype(bool)
        arrays[f"a{i}_flights"] = np.asarray(chosen.result.held_out_flights, dtype=np.float32)
        has = chosen.result.held_out_flights.size > 0
        meta[agent] = {
            "index": i,
            "flight_trial": int(chosen.trial) if has else -1,
            "state_names": list(chosen.result.state_names),
        }
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    arrays["format_version"] = np.array(formats.HELD_OUT_FLIGHTS)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
    with atomic_write(path, "wb") as fh:
        fh.write(buffer.getvalue())
    return True


@reader("a held-out flights file")
def read_held_out(path: str | os.PathLike[str]) -> dict[str, HeldOutResults]:
    """Read ``held_out.npz``: each agent's :class:`HeldOutResults`.

    Raises
    ------
    ResultsFileError
        If the file is damaged or not a held-out file.
    """
    with np.load(path, allow_pickle=False) as data:
        if "meta" not in data.files:
            raise ResultsFileError(f"'{path}' is not a held-out flights file (no metadata).")
        # absent from the files written before the version was recorded: version 1
        version = int(data["format_version"]) if "format_version" in data.files else 1
        if version > formats.HELD_OUT_FLIGHTS:
            raise ResultsFileError(
                f"'{path}' is a held-out flights file of format {version}, newer than this "
                f"flexhdp reads ({formats.HELD_OUT_FLIGHTS})."
            )
        meta = json.loads(str(data["meta"]))
        out = {}
        for agent, m in meta.items():
            k = f"a{int(m['index'])}"
            out[agent] = HeldOutResults(
                agent=agent,
                trials=data[f"{k}_trials"],
                starts=data[f"{k}_starts"],
                returns=data[f"{k}_returns"],
                crashes=data[f"{k}_crashes"],
                flight_trial=int(m["flight_trial"]),
                flights=data[f"{k}_flights"].astype(np.float64),
                state_names=tuple(m["state_names"]),
            )
        return out
