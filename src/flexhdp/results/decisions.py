"""``decisions.csv``: every decision of the automatic curriculum, one row per decision.

Written by the study runner when an agent's curriculum is automatic
(:mod:`flexhdp.mlac.auto_curriculum`); its columns are ``agent`` and ``trial`` followed by the
fields of a :class:`~flexhdp.mlac.decision.Decision`, in order (:data:`DECISION_COLUMNS`). Each
row holds from its ``episode`` on, so the active variables of an episode are the ``active``
field of the trial's last row at or before it (:func:`active_at`).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from flexhdp.mlac.decision import DECISION_FIELDS, active_label, active_names
from flexhdp.results.files import ResultsFileError, atomic_write, reader
from flexhdp.results.trials import TrialRecord

__all__ = [
    "DECISION_COLUMNS",
    "active_at",
    "active_label",
    "active_names",
    "read_decisions",
    "write_decisions",
]

DECISION_COLUMNS: tuple[str, ...] = ("agent", "trial", *DECISION_FIELDS)
_FLOATS = ("relevance", "score", "baseline", "tau", "p_value")


def write_decisions(path: str | os.PathLike[str], records: Iterable[TrialRecord]) -> bool:
    """Write the decisions of ``records`` (atomically); False, writing nothing, if none has any."""
    rows = [(r, d) for r in records for d in r.result.decisions]
    if not rows:
        return False
    with atomic_write(path, "w") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(DECISION_COLUMNS)
        for rec, d in rows:
            cells: list[Any] = [rec.agent, rec.trial]
            for name in DECISION_FIELDS:
                v = getattr(d, name)
                if name in _FLOATS:
                    v = "" if not np.isfinite(float(v)) else repr(float(v))
                cells.append(v)
            writer.writerow(cells)
    return True


@reader("a decisions file")
def read_decisions(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of ``decisions.csv``: ints for trial and episode, NaN for an empty number.

    Raises
    ------
    ResultsFileError
        If the header is not :data:`DECISION_COLUMNS` or a row is short.
    """
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(rows[0]) != DECISION_COLUMNS:
        expected = ", ".join(DECISION_COLUMNS)
        raise ResultsFileError(
            f"'{path}' is not a decisions file: expected the columns {expected}."
        )
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(DECISION_COLUMNS):
            raise ResultsFileError(f"'{path}' line {line} is truncated or damaged.")
        d: dict[str, Any] = dict(zip(DECISION_COLUMNS, row, strict=True))
        d["trial"], d["episode"] = int(d["trial"]), int(d["episode"])
        for name in _FLOATS:
            d[name] = float(d[name]) if d[name] != "" else float("nan")
        out.append(d)
    return out


def active_at(decisions: Sequence[dict[str, Any]], episodes: int) -> list[str]:
    """The ``active`` field in force at each of ``episodes`` episodes of one trial's rows."""
    out, current, i = [], "", 0
    rows = sorted(decisions, key=lambda d: d["episode"])  # stable: same-episode rows in order
    for episode in range(1, episodes + 1):
        while i < len(rows) and rows[i]["episode"] <= episode:
            current = rows[i]["active"]
            i += 1
        out.append(current)
    return out
