"""``curves.csv``: the tidy learning curves of a study, one row per (agent, trial, episode).

Figures 6 and 7 of the paper, the report's headline numbers and the comparison of two studies
are all computed from this file. Floats are written with :func:`repr`, so reading the file
back gives the returns bit for bit.
"""

from __future__ import annotations

import csv
import gzip
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexhdp.results.files import ResultsFileError, atomic_write, reader
from flexhdp.results.trials import TrialRecord

__all__ = [
    "CURVE_COLUMNS",
    "HELD_OUT_COLUMNS",
    "Curves",
    "curves_file",
    "read_curves",
    "write_curves",
]


#: Columns of ``curves.csv``, in order. ``episode`` is 1-based (the paper's "training episode
#: number"); ``return`` is the episode's training return, the sum of rho(s_t, a_t) while the
#: agent explores and learns; ``greedy_return`` is the greedy return measured after the episode
#: (:mod:`flexhdp.greedy`), empty after an episode with no evaluation; the memory sizes are
#: counted after the end-of-episode purge; ``wall_time_s`` is the episode's wall-clock time in
#: seconds. The held-out columns (:mod:`flexhdp.held_out`, an ``[evaluation]`` table) follow:
#: ``held_out_mean`` (the mean greedy return over the held-out starts), ``held_out_worst`` (the
#: worst start's), ``held_out_out_of_bounds`` (the share of those flights out of bounds, 0 to 1)
#: and ``evaluation_time_s`` (the seconds of ``wall_time_s`` the flights took); the first three
#: are empty after an episode with none.
CURVE_COLUMNS = (
    "agent",
    "trial",
    "episode",
    "return",
    "greedy_return",
    "steps",
    "phase",
    "actor_size",
    "critic_size",
    "model_size",
    "wall_time_s",
    "held_out_mean",
    "held_out_worst",
    "held_out_out_of_bounds",
    "evaluation_time_s",
)

#: The held-out columns, which the files written before the held-out evaluation lack.
HELD_OUT_COLUMNS = CURVE_COLUMNS[-4:]
# Files written before the greedy evaluation lack greedy_return, and those before the held-out
# evaluation the held-out columns: a header is valid if it holds the other columns, in order.
_ADDED_LATER = ("greedy_return", *HELD_OUT_COLUMNS)
#: The float columns that may be empty (a value not measured).
_OPTIONAL = ("greedy_return", "held_out_mean", "held_out_worst", "held_out_out_of_bounds")


def _float_cell(value: float) -> str:
    """``repr`` (exact round trip), or empty for NaN (a value not measured)."""
    return "" if np.isnan(value) else repr(value)


def _seconds_cell(value: float) -> str:
    """A duration in seconds to the microsecond: a clock's last digits are noise, not data, and
    at full precision they were about an eighth of a compressed file."""
    return f"{value:.6f}"


def write_curves(path: str | os.PathLike[str], records: Iterable[TrialRecord]) -> None:
    """Write the tidy ``curves.csv`` (columns :data:`CURVE_COLUMNS`), atomically.

    Rows appear in the order of ``records`` and then by episode. The returns and held-out
    figures are written with :func:`repr`, which round-trips exactly; the two timing columns to
    the microsecond (:func:`_seconds_cell`).
    """
    with atomic_write(path, "w") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(CURVE_COLUMNS)
        for rec in records:
            result = rec.result
            sizes = [result.memory_sizes.get(k) for k in ("actor", "critic", "model")]
            for e in range(result.n_episodes):
                writer.writerow(
                    [
                        rec.agent,
                        rec.trial,
                        e + 1,
                        repr(float(result.returns[e])),
                        _float_cell(float(result.greedy_returns[e])),
                        int(result.steps[e]),
                        "" if result.phase is None else int(result.phase[e]),
                        *("" if s is None else int(s[e]) for s in sizes),
                        _seconds_cell(float(result.wall_time[e])),
                        _float_cell(float(result.held_out_mean[e])),
                        _float_cell(float(result.held_out_worst[e])),
                        _float_cell(float(result.held_out_out_of_bounds[e])),
                        _seconds_cell(float(result.evaluation_time[e])),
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
        are float64, ``greedy_return`` and the held-out columns NaN where not measured (the
        held-out columns all NaN, and ``evaluation_time_s`` zero, in a file without them).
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


def _known_header(header: list[str]) -> bool:
    """``CURVE_COLUMNS`` in order, less some of the columns added later."""
    kept = [c for c in CURVE_COLUMNS if c in header or c not in _ADDED_LATER]
    return header == kept


_INT_COLUMNS = ("trial", "episode", "steps", "phase", "actor_size", "critic_size", "model_size")


def curves_file(path: str | os.PathLike[str]) -> Path:
    """``path`` (a ``curves.csv``), or ``path`` + ``.gz`` where only that exists.

    A committed study keeps its curves gzip-compressed (``curves.csv.gz``, a third of the size);
    every reader of curves comes here, so the report, the figures and ``compare`` read either.
    A study that is run again writes ``curves.csv``, which then comes first.
    """
    plain = Path(path)
    packed = plain.with_name(plain.name + ".gz")
    return packed if not plain.is_file() and packed.is_file() else plain


def read_curves(path: str | os.PathLike[str]) -> Curves:
    """Read ``curves.csv`` (or, where only it exists, ``curves.csv.gz``) into :class:`Curves`.

    Raises
    ------
    ResultsFileError
        If the header is not :data:`CURVE_COLUMNS` (or those of a file without the held-out
        columns, or without greedy returns too),
        or a row is short or not numeric.
    """
    return _read(curves_file(path))


@reader("a curves file")
def _read(path: Path) -> Curves:
    # the file read, so that an error names it (curves.csv.gz where that is the one)
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None or not _known_header(header):
            raise ResultsFileError(
                f"'{path}' is not a curves file: expected the columns {', '.join(CURVE_COLUMNS)}."
            )
        rows = list(reader)
    for line, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise ResultsFileError(
                f"'{path}' line {line} has {len(row)} values instead of {len(header)}; "
                "the file is truncated or damaged."
            )
    cols: dict[str, np.ndarray] = {}
    for name in CURVE_COLUMNS:
        if name not in header:
            fill = 0.0 if name == "evaluation_time_s" else np.nan
            cols[name] = np.full(len(rows), fill)
            continue
        j = header.index(name)
        raw = [r[j] for r in rows]
        if name == "agent":
            cols[name] = np.array(raw, dtype=object)
        elif name in _INT_COLUMNS:
            cols[name] = np.array([int(v) if v != "" else -1 for v in raw], dtype=np.int64)
        else:
            empty = "" if name in _OPTIONAL else None  # only a value not measured may be absent
            cols[name] = np.array([np.nan if v == empty else float(v) for v in raw])
    return Curves(cols)
