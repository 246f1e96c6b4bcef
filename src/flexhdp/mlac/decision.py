"""One decision of the automatic curriculum, as a frozen record.

:class:`~flexhdp.mlac.auto_curriculum.AutoCurriculum` logs a :class:`Decision` at every start,
stall, try, keep, revert or addition; a trial returns them (``TrialResult.decisions``), and
:mod:`flexhdp.results.decisions` writes them as the rows of ``decisions.csv``, its columns the
fields of the record, in order (:data:`DECISION_FIELDS`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

__all__ = ["DECISION_FIELDS", "Decision", "active_label", "active_names"]

_NAN = float("nan")


def active_label(states: Sequence[str], actions: Sequence[str]) -> str:
    """The active variables as one field: ``"z,zdot|a1"``."""
    return f"{','.join(states)}|{','.join(actions)}"


def active_names(label: str) -> list[str]:
    """The variables of an :func:`active_label`, states first: ``["z", "zdot", "a1"]``."""
    return [name for name in label.replace("|", ",").split(",") if name]


@dataclass(frozen=True, slots=True)
class Decision:
    """What the automatic curriculum decided before ``episode``, and on what evidence.

    Attributes
    ----------
    episode : int
        The 1-based episode from which it holds.
    event : str
        "start", "stall", "try", "tried", "keep", "revert", "add" or "none".
    candidate : str
        "+a2+theta+thetadot" adds, "-x-xdot" removes, "control" the unchanged copy; "" none.
    relevance : float
        The candidate's TD-error relevance (NaN without a candidate).
    score : float
        A try's mean return over its last ``score_episodes`` (NaN: none).
    baseline : float
        At a stall the mean of the last ``score_episodes`` returns, after a try the control's
        score (NaN: none).
    tau, p_value : float
        The stall test's Kendall tau and p-value (NaN but at a stall).
    active : str
        The active variables from that episode on (:func:`active_label`).
    """

    episode: int
    event: str
    candidate: str = ""
    relevance: float = _NAN
    score: float = _NAN
    baseline: float = _NAN
    tau: float = _NAN
    p_value: float = _NAN
    active: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The fields by name, in order (a trial file's and a saved curriculum's JSON)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Decision:
        """The decision of :meth:`to_dict`'s fields (a missing or empty number: NaN)."""
        floats = {
            name: _float(values.get(name, _NAN))
            for name in ("relevance", "score", "baseline", "tau", "p_value")
        }
        return cls(
            episode=int(values["episode"]),
            event=str(values["event"]),
            candidate=str(values.get("candidate", "")),
            active=str(values.get("active", "")),
            **floats,
        )


def _float(value: Any) -> float:
    return _NAN if value is None or value == "" else float(value)


DECISION_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Decision))
"""The fields of a :class:`Decision`, in order: the columns of ``decisions.csv`` after
``agent`` and ``trial``."""
