"""The tuning history: one JSON line per evaluation, rewritten atomically after each one.

It also holds what a run hands back (:class:`TuningResult`): the history's records and their best,
which the loop, the exports and the fair protocol all read.

The first line is a header that fingerprints everything the evaluated values depend on (the
search space, the evaluated configuration, the objective, the trial count, the seed and the
proposal settings). Starting a tuning run in a directory whose history has a different
fingerprint is an error; starting it with the same settings continues after the last recorded
evaluation, which is how a killed run resumes. The evaluation budget is deliberately not part of
the fingerprint, so a finished run can be extended by asking for more evaluations.

Format (``history.jsonl``)::

    {"kind": "header", "format": 1, "fingerprint": "<sha256>", "settings": {...}}
    {"kind": "evaluation", "index": 0, "source": "start", "params": {...}, "objective": -812.4,
     "trial_scores": [...], "failures": [], "wall_time": 41.2}
    ...

A non-finite objective or trial score (a failed trial) is written as ``null``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp import formats
from flexhdp.results import ResultsFileError, atomic_write_text
from flexhdp.tuning.space import Value

__all__ = ["EvaluationRecord", "TuningHistory", "TuningResult", "fingerprint"]

FORMAT_VERSION = formats.TUNING_HISTORY
SOURCES = ("start", "random", "expected-improvement")


def fingerprint(settings: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``settings``."""
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _from_json_number(value: float | None) -> float:
    return -math.inf if value is None else float(value)


@dataclass(frozen=True)
class EvaluationRecord:
    """One evaluated candidate.

    Parameters
    ----------
    index : int
        0-based evaluation number.
    source : {"start", "random", "expected-improvement"}
        How the candidate was proposed.
    params : dict
        The assignment ``{parameter name: value}``.
    objective : float
        Maximised objective, ``-inf`` for a failed evaluation.
    trial_scores : tuple of float
        Per-trial scores, ``-inf`` for failed trials.
    failures : tuple of str
        Messages of the failed trials.
    wall_time : float
        Wall-clock time of the evaluation [s].
    """

    index: int
    source: str
    params: dict[str, Value]
    objective: float
    trial_scores: tuple[float, ...] = ()
    failures: tuple[str, ...] = ()
    wall_time: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The JSON object written to the history file."""
        return {
            "kind": "evaluation",
            "index": self.index,
            "source": self.source,
            "params": dict(self.params),
            "objective": _finite_or_none(self.objective),
            "trial_scores": [_finite_or_none(v) for v in self.trial_scores],
            "failures": list(self.failures),
            "wall_time": self.wall_time,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> EvaluationRecord:
        """Inverse of :meth:`to_json`."""
        return cls(
            index=int(data["index"]),
            source=str(data["source"]),
            params=dict(data["params"]),
            objective=_from_json_number(data["objective"]),
            trial_scores=tuple(_from_json_number(v) for v in data.get("trial_scores", ())),
            failures=tuple(str(f) for f in data.get("failures", ())),
            wall_time=float(data.get("wall_time", 0.0)),
        )


@dataclass(frozen=True)
class TuningResult:
    """What a tuning run produced.

    Parameters
    ----------
    records : tuple of EvaluationRecord
        All evaluations in the history, old and new.
    best : EvaluationRecord or None
        The best finite evaluation.
    new_evaluations : int
        Evaluations run by this call (0 when the history was already complete).
    out_dir : Path or None
        The output directory, when the run wrote one.
    """

    records: tuple[EvaluationRecord, ...]
    best: EvaluationRecord | None
    new_evaluations: int
    out_dir: Path | None = None

    @property
    def best_curve(self) -> np.ndarray:
        """Best objective so far after each evaluation, shape (n_evaluations,)."""
        values = np.array([r.objective for r in self.records], dtype=np.float64)
        return np.maximum.accumulate(values) if values.size else values


class TuningHistory:
    """The history file of one tuning run (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``history.jsonl`` file; created with its directory if missing.
    settings : dict
        JSON-serialisable description of everything the objective values depend on.

    Raises
    ------
    ValueError
        If the file exists with a different fingerprint.
    flexhdp.results.ResultsFileError
        If the file is empty, truncated, damaged or not a tuning history.
    """

    def __init__(self, path: str | Path, settings: Mapping[str, Any]) -> None:
        self.path = Path(path)
        self.settings = json.loads(json.dumps(settings, allow_nan=False))
        self.fingerprint = fingerprint(self.settings)
        self._records: list[EvaluationRecord] = []
        if self.path.exists():
            self._load()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._write()

    @staticmethod
    def check(path: str | Path, settings: Mapping[str, Any]) -> None:
        """Raise the mismatch error of the constructor without creating or changing a file."""
        p = Path(path)
        if p.exists():
            TuningHistory(p, settings)

    @property
    def records(self) -> tuple[EvaluationRecord, ...]:
        """The evaluations so far, in order."""
        return tuple(self._records)

    def __len__(self) -> int:
        return len(self._records)

    def append(self, record: EvaluationRecord) -> None:
        """Add the next evaluation and rewrite the file atomically."""
        if record.index != len(self._records):
            raise ValueError(
                f"The next evaluation of {self.path} must have index {len(self._records)}. "
                f"Got {record.index} instead."
            )
        if record.source not in SOURCES:
            raise ValueError(
                f"The 'source' of an evaluation must be one of {list(SOURCES)}. "
                f"Got {record.source!r} instead."
            )
        self._records.append(record)
        self._write()

    def best(self) -> EvaluationRecord | None:
        """The evaluation with the largest finite objective (the first one on ties)."""
        finite = [r for r in self._records if math.isfinite(r.objective)]
        if not finite:
            return None
        return max(finite, key=lambda r: (r.objective, -r.index))

    # -- file handling ---------------------------------------------------------------------

    def _lines(self) -> list[str]:
        header = {
            "kind": "header",
            "format": FORMAT_VERSION,
            "fingerprint": self.fingerprint,
            "settings": self.settings,
        }
        lines = [json.dumps(header, sort_keys=True, allow_nan=False)]
        lines += [json.dumps(r.to_json(), allow_nan=False) for r in self._records]
        return lines

    def _write(self) -> None:
        # A kill at any moment leaves either the old or the new complete file.
        atomic_write_text(self.path, "\n".join(self._lines()) + "\n")

    def _load(self) -> None:
        header, rows = self._read()
        if header.get("fingerprint") != self.fingerprint:
            differing = _differences(header.get("settings", {}), self.settings)
            raise ValueError(
                f"The directory {self.path.parent} holds a tuning run with different settings "
                f"({', '.join(differing) or 'fingerprint'} differ). Use another --out directory, "
                "or the same space, configuration, objective, trials and seed to resume it."
            )
        self._records.extend(rows)

    def _read(self) -> tuple[dict[str, Any], list[EvaluationRecord]]:
        """The header and the records of the file; a damaged file is a ResultsFileError that
        names it (a file error, not bad input: the settings may be right)."""
        where = f"The tuning history '{self.path}'"
        lines = [ln for ln in self.path.read_text(encoding="utf-8").splitlines() if ln.strip()]
        if not lines:
            raise ResultsFileError(f"{where} is empty; remove it to start anew.")
        try:
            header = json.loads(lines[0])
            if not isinstance(header, dict) or header.get("kind") != "header":
                raise ResultsFileError(f"{where} is not a flexhdp tuning history (no header).")
            if header.get("format") != FORMAT_VERSION:
                raise ResultsFileError(
                    f"{where} has format {header.get('format')!r}; this version reads format "
                    f"{FORMAT_VERSION}."
                )
            rows = []
            for i, line in enumerate(lines[1:]):
                record = EvaluationRecord.from_json(json.loads(line))
                if record.index != i:
                    raise ResultsFileError(
                        f"{where} is out of order at line {i + 2}: expected evaluation {i}, "
                        f"got {record.index}."
                    )
                rows.append(record)
        except ResultsFileError:
            raise
        except (ValueError, KeyError, TypeError, AttributeError) as exc:  # JSONDecodeError too
            raise ResultsFileError(
                f"{where} is truncated or damaged ({type(exc).__name__}: {exc}); remove it, or "
                "the lines after the last complete evaluation, to resume."
            ) from exc
        return header, rows


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted names of the settings that differ between two nested dicts."""
    if isinstance(old, dict) and isinstance(new, dict):
        out: list[str] = []
        for key in sorted(set(old) | set(new)):
            out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [prefix.rstrip(".")] if old != new else []
