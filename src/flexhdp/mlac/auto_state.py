"""The automatic curriculum's position as plain data, and back.

Between two episodes an :class:`~flexhdp.mlac.auto_curriculum.AutoCurriculum` holds more than
the agent in use: the copy kept aside at a stall and every agent of the round of tries so far
(each a lineage: the agent with its returns, its additions and its phase), the steps' TD errors
and states the relevance is computed from, the rejected candidates, a stall waiting to be acted
on, the try in progress and the decision log. :func:`auto_state` takes all of it apart into JSON
values and arrays, each distinct agent once (:func:`flexhdp.mlac.state.agent_state`, its arrays
under ``lineage<i>/``); :func:`restore_auto_state` puts it back into a curriculum built from the
same configuration and task, so that it decides as the saved one would have.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from flexhdp.config import AgentConfig
from flexhdp.mlac.auto_curriculum import AutoCurriculum, _Candidate, _Lineage
from flexhdp.mlac.decision import Decision
from flexhdp.mlac.state import agent_state, restore_agent, split_arrays
from flexhdp.mlac.task import TaskSpec

__all__ = ["auto_state", "restore_auto_state"]

Arrays = dict[str, np.ndarray]


def _candidate(c: _Candidate | None) -> Any:
    return (
        None
        if c is None
        else {"variables": list(c.variables), "add": c.add, "relevance": c.relevance}
    )


def _from_candidate(d: Any) -> _Candidate | None:
    if d is None:
        return None
    return _Candidate(tuple(d["variables"]), add=bool(d["add"]), relevance=float(d["relevance"]))


def _lineages(cur: AutoCurriculum) -> list[_Lineage]:
    """Every distinct lineage the curriculum holds: in use, kept aside, and tried."""
    found: list[_Lineage] = []
    for lineage in (cur._lineage, cur._snapshot, *(entry[2] for entry in cur._round)):
        if lineage is not None and all(lineage is not seen for seen in found):
            found.append(lineage)
    return found


def _index(lineages: list[_Lineage], lineage: _Lineage | None) -> int | None:
    if lineage is None:
        return None
    return next(i for i, seen in enumerate(lineages) if seen is lineage)


def auto_state(cur: AutoCurriculum) -> tuple[dict[str, Any], Arrays]:
    """``(meta, arrays)`` of ``cur`` between two episodes (the module docstring)."""
    lineages = _lineages(cur)
    arrays: Arrays = {}
    described = []
    for i, lineage in enumerate(lineages):
        a_meta, a_arrays = agent_state(lineage.agent)
        arrays.update({f"lineage{i}/{k}": v for k, v in a_arrays.items()})
        arrays[f"lineage{i}/returns"] = np.array(lineage.returns, dtype=np.float64)
        described.append(
            {
                "agent": a_meta,
                "added": [list(u) for u in lineage.added],
                "exploration_interval": lineage.exploration_interval,
                "phase": lineage.phase,
                "since_change": lineage.since_change,
            }
        )
    for i, (deltas, states) in enumerate(cur._steps):
        arrays[f"steps/{i}/td_errors"] = np.asarray(deltas, dtype=np.float64)
        arrays[f"steps/{i}/states"] = np.asarray(states, dtype=np.float64)
    arrays["try_returns"] = np.array(cur._try_returns, dtype=np.float64)
    meta = {
        "lineages": described,
        "lineage": _index(lineages, cur._lineage),
        "snapshot": _index(lineages, cur._snapshot),
        "round": [[_candidate(c), score, _index(lineages, lin)] for c, score, lin in cur._round],
        "steps": len(cur._steps),
        "rejected": sorted((_candidate(c) for c in cur._rejected), key=repr),
        "stalled": cur._stalled,
        "exhausted": cur._exhausted,
        "queue": [_candidate(c) for c in cur._queue],
        "trying": _candidate(cur._trying),
        "try_left": cur._try_left,
        "hold_until": cur._hold_until,
        "decisions": [d.to_dict() for d in cur._decisions],
    }
    return meta, arrays


def restore_auto_state(
    cur: AutoCurriculum,
    meta: dict[str, Any],
    arrays: Arrays,
    task: TaskSpec,
    config: AgentConfig,
) -> None:
    """Put the position :func:`auto_state` took apart into ``cur``, a new curriculum built from
    the same configuration and ``task``."""
    lineages = []
    for i, d in enumerate(meta["lineages"]):
        own = split_arrays(arrays, f"lineage{i}")
        agent = restore_agent(d["agent"], own, task, config)
        lineages.append(
            _Lineage(
                agent,
                returns=[float(r) for r in own["returns"]],
                added=[tuple(u) for u in d["added"]],
                exploration_interval=int(d["exploration_interval"]),
                phase=int(d["phase"]),
                since_change=int(d["since_change"]),
            )
        )

    def lineage(i: int | None) -> _Lineage | None:
        return None if i is None else lineages[i]

    cur._lineage = lineage(meta["lineage"])
    cur._snapshot = lineage(meta["snapshot"])
    cur._round = []
    for c, score, i in meta["round"]:
        candidate, kept = _from_candidate(c), lineage(i)
        assert candidate is not None and kept is not None
        cur._round.append((candidate, float(score), kept))
    cur._steps = deque(
        (
            (arrays[f"steps/{i}/td_errors"].copy(), arrays[f"steps/{i}/states"].copy())
            for i in range(int(meta["steps"]))
        ),
        maxlen=cur.auto.window,
    )
    cur._rejected = {c for c in map(_from_candidate, meta["rejected"]) if c is not None}
    cur._stalled = None if meta["stalled"] is None else dict(meta["stalled"])
    cur._exhausted = bool(meta["exhausted"])
    cur._queue = [c for c in map(_from_candidate, meta["queue"]) if c is not None]
    cur._trying = _from_candidate(meta["trying"])
    cur._try_left = int(meta["try_left"])
    cur._try_returns = [float(r) for r in arrays["try_returns"]]
    cur._hold_until = int(meta["hold_until"])
    cur._decisions = [Decision.from_dict(d) for d in meta["decisions"]]
