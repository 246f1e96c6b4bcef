"""The insertion rules of an LLR ([P] Sec. III.D), named.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

:meth:`LLR.add <flexhdp.llr.LLR.add>` is the one way a sample enters a memory; its ``rule``
says which test the sample must pass, one of :class:`Rule`. Both rules turn down a sample whose
key is an exact duplicate of a stored one; the kernel that applies them is
:func:`flexhdp.llr.kernels.try_insert`. :func:`add` is that method (the LLR's class body names
it), written here with the rules it applies.
"""

from __future__ import annotations

from typing import Any, ClassVar, final

import numpy as np

from flexhdp._validation import fail
from flexhdp.llr._arguments import as_float64, as_int64, as_vector
from flexhdp.llr.kernels import ADDED, BAD_X, BAD_Y, REJECTED, try_insert
from flexhdp.llr.parts import LLRParts
from flexhdp.llr.query import LLRQuery

__all__ = ["Rule", "add"]


@final
class Rule:
    """Which samples :meth:`LLR.add <flexhdp.llr.LLR.add>` keeps: one of the two rules below.

    Two named instances, compared by identity; not an :class:`enum.Enum`, whose member lookup
    (``Rule.TOLERANCE``) costs about 0.2 us in Python 3.11, and an agent names a rule at every
    insertion, three times a step.
    """

    __slots__ = ("name",)

    #: The actor's and critic's rule of [P] Sec. III.D: the sample is added iff its key is no
    #: exact duplicate (minimum neighbour distance > 0) and its mean key distance to the
    #: ``min(k, N)`` nearest samples is ``>= tolerance * sqrt(n_features)``, or ``N < k``.
    TOLERANCE: ClassVar[Rule]
    #: Every sample whose key is no exact duplicate of a stored key: the plant model's rule,
    #: after the caller's own prediction-error test.
    NEW_KEY: ClassVar[Rule]

    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return f"Rule.{self.name}"

    def __reduce__(self) -> tuple[Any, tuple[Any, str]]:
        # unpickled as the same instance, so that identity still tells the rules apart
        return (getattr, (Rule, self.name))


Rule.TOLERANCE = Rule("TOLERANCE")
Rule.NEW_KEY = Rule("NEW_KEY")

_TOLERANCE = Rule.TOLERANCE
_NEW_KEY = Rule.NEW_KEY
# Placeholders passed to the insertion kernel when no query is reused (never written).
_NO_INDICES = np.empty(0, dtype=np.int64)
_NO_DISTANCES = np.empty(0)


def add(
    self: LLRParts,
    x: Any,
    y: Any,
    query: LLRQuery | None = None,
    *,
    rule: Rule,
    validate: bool = True,
) -> bool:
    """Add the sample ``[x | y]`` if it passes ``rule`` ([P] Sec. III.D).

    The one way a sample enters the memory. :attr:`Rule.TOLERANCE
    <flexhdp.llr.Rule.TOLERANCE>` (the actor and the critic) adds it iff its minimum
    neighbour distance is > 0 (no exact duplicate key) and its mean distance to the
    ``min(k, N)`` nearest samples is ``>= tolerance * sqrt(n_features)``, or ``N < k``.
    :attr:`Rule.NEW_KEY <flexhdp.llr.Rule.NEW_KEY>` (the plant model, after the caller's
    prediction-error rule) adds it unless its key is an exact duplicate. The new sample has
    age 0, trace 0 and outputs clipped to the bounds; it is stored at index
    ``len(self) - 1``.

    Parameters
    ----------
    x : array_like, shape (n_inputs,)
    y : array_like, shape (n_outputs,)
    query : LLRQuery, optional
        The result of ``query(x)`` (or ``query_unchecked(x)``) on this memory in its current
        state; its neighbours are reused instead of a second search. The kernel checks it
        against ``x`` either way.
    rule : Rule
        Which samples are kept, as above.
    validate : bool, default True
        True converts and checks every argument. False, for hot loops with a ``query``:
        ``x`` and ``y`` must be C-contiguous float64 arrays, and only their shapes are
        compared (the kernel reads them by those, and still rejects non-finite values);
        without a query, or with other shapes, the arguments are validated anyway.

    Returns
    -------
    bool
        Whether the sample was added.
    """
    if rule is _TOLERANCE:
        tolerance_rule = True
    elif rule is _NEW_KEY:
        tolerance_rule = False
    else:
        fail("rule", "LLR.add", "Rule.TOLERANCE or Rule.NEW_KEY", rule, TypeError)
    mem = self._mem
    if (
        validate
        or query is None
        or x.shape != (len(self._variables.inputs),)
        or y.shape != (mem.y.shape[1],)
    ):
        return _add_validated(self, x, y, query, tolerance_rule)
    if mem.count >= mem.ages.shape[0]:  # no free slot
        mem.reserve_one()
    return _insert(self, x, y, tolerance_rule, True, query.indices, query.distances, query)


def _add_validated(
    self: LLRParts, x: Any, y: Any, query: LLRQuery | None, tolerance_rule: bool
) -> bool:
    xq = as_vector(x, "x", len(self._variables.inputs), "LLR.add")
    yq = as_vector(y, "y", len(self._variables.outputs), "LLR.add")
    mem = self._mem
    if mem.count >= mem.ages.shape[0]:  # no free slot
        mem.reserve_one()
    if query is None:
        return _insert(self, xq, yq, tolerance_rule, False, _NO_INDICES, _NO_DISTANCES, None)
    if not isinstance(query, LLRQuery):
        fail("query", "LLR.add", "an LLRQuery or None", query, TypeError)
    q_idx = as_int64(query.indices)
    q_dist = as_float64(query.distances)
    return _insert(self, xq, yq, tolerance_rule, True, q_idx, q_dist, query)


def _insert(
    self: LLRParts,
    x: np.ndarray,
    y: np.ndarray,
    tolerance_rule: bool,
    have_query: bool,
    q_idx: np.ndarray,
    q_dist: np.ndarray,
    query: LLRQuery | None,
) -> bool:
    # one insertion kernel call; the caller made sure of a free slot at mem.count
    mem = self._mem
    status = try_insert(
        mem.arrays,
        self._index.record,
        mem.count,
        self._feature_map,
        self._insert_settings,
        x,
        y,
        tolerance_rule,
        have_query,
        q_idx,
        q_dist,
    )
    if status == ADDED:
        mem.insert_slots(1)
        return True
    if status == REJECTED:
        return False
    if status == BAD_X:
        fail("x", "LLR.add", "finite", x)
    if status == BAD_Y:
        fail("y", "LLR.add", "finite", y)
    fail(
        "query",
        "LLR.add",
        f"the LLRQuery of this x on this memory ({min(self.k, mem.count)} neighbours "
        "with matching distances)",
        query,
    )
