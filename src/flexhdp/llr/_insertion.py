"""The insertions of an LLR: the sample rule of [P] Sec. III.D, checked and unchecked.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

:class:`Insertion` is the part of :class:`~flexhdp.llr.LLR` that adds samples:
:meth:`~Insertion.add` (the actor/critic tolerance rule) and :meth:`~Insertion.insert` (the
plant model's, after the caller's prediction-error rule), one call of
:func:`flexhdp.llr.kernels.try_insert` each. The checked methods convert and check every
argument. An agent inserts once per memory per step, with arrays that are right by construction
and the query it has just made, so :meth:`~Insertion.add_unchecked` and
:meth:`~Insertion.insert_unchecked` compare only the shapes (the kernel reads the arrays by them)
and leave the rest to the kernel, which still checks the query against the input and rejects
non-finite values.
"""

from __future__ import annotations

from typing import Any, NoReturn

import numpy as np

from flexhdp._validation import fail
from flexhdp.llr._arguments import as_float64, as_int64, as_vector
from flexhdp.llr.kernels import ADDED, BAD_X, BAD_Y, REJECTED, try_insert
from flexhdp.llr.query import LLRQuery
from flexhdp.llr.structure import Structure

__all__ = ["Insertion"]

# Placeholders passed to the insertion kernel when no query is reused (never written).
_NO_INDICES = np.empty(0, dtype=np.int64)
_NO_DISTANCES = np.empty(0)


class Insertion(Structure):
    """The insertions of an :class:`~flexhdp.llr.LLR` ([P] Sec. III.D)."""

    # ------------------------------------------------------------------ insertion
    def _insert(
        self, x: Any, y: Any, query: LLRQuery | None, tolerance_rule: bool, owner: str
    ) -> bool:
        xq = as_vector(x, "x", len(self._input_names), owner)
        yq = as_vector(y, "y", len(self._output_names), owner)
        mem = self._mem
        if mem.count >= mem.ages.shape[0]:  # no free slot
            mem.reserve_one()
        if query is None:
            have = False
            q_idx = _NO_INDICES
            q_dist = _NO_DISTANCES
        else:
            if not isinstance(query, LLRQuery):
                fail("query", owner, "an LLRQuery or None", query, TypeError)
            have = True
            q_idx = as_int64(query.indices)
            q_dist = as_float64(query.distances)
        status = try_insert(
            mem.arrays,
            mem.index,
            mem.count,
            self._feature_map,
            self._insert_settings,
            xq,
            yq,
            tolerance_rule,
            have,
            q_idx,
            q_dist,
        )
        if status == ADDED:
            mem.insert_slot()
            return True
        if status == REJECTED:
            return False
        self._insert_failed(status, xq, yq, query, owner)

    def _insert_unchecked(
        self, x: np.ndarray, y: np.ndarray, query: LLRQuery, tolerance_rule: bool, owner: str
    ) -> bool:
        # the agent's insertion: x, y and the query's arrays as the LLR made them, so only the
        # shapes are compared (the kernel reads x and y by them); anything else takes _insert
        mem = self._mem
        if x.shape != (len(self._input_names),) or y.shape != (mem.y.shape[1],):
            return self._insert(x, y, query, tolerance_rule, owner)
        count = mem.count
        if count >= mem.ages.shape[0]:  # no free slot
            mem.reserve_one()
        status = try_insert(
            mem.arrays,
            mem.index,
            count,
            self._feature_map,
            self._insert_settings,
            x,
            y,
            tolerance_rule,
            True,
            query[2],  # indices
            query[3],  # distances
        )
        if status == ADDED:
            mem.insert_slot()
            return True
        if status == REJECTED:
            return False
        self._insert_failed(status, x, y, query, owner)

    def _insert_failed(
        self, status: int, xq: np.ndarray, yq: np.ndarray, query: LLRQuery | None, owner: str
    ) -> NoReturn:
        if status == BAD_X:
            fail("x", owner, "finite", xq)
        if status == BAD_Y:
            fail("y", owner, "finite", yq)
        fail(
            "query",
            owner,
            f"the LLRQuery of this x on this memory ({min(self._k, self._mem.count)} neighbours "
            "with matching distances)",
            query,
        )

    def add(self, x: Any, y: Any, query: LLRQuery | None = None) -> bool:
        """Insert ``[x | y]`` by the actor/critic rule of [P] Sec. III.D.

        The sample is added iff its minimum neighbour distance is > 0 (no exact duplicate key)
        and its mean distance to the ``min(k, N)`` nearest samples is
        ``>= tolerance * sqrt(n_features)`` or ``N < k``. The new sample has age 0, trace 0 and
        outputs clipped to the bounds; it is stored at index ``len(self) - 1``.

        Parameters
        ----------
        x : array_like, shape (n_inputs,)
        y : array_like, shape (n_outputs,)
        query : LLRQuery, optional
            The result of ``query(x)`` on this memory in its current state; its neighbours are
            reused instead of a second search (checked for consistency).

        Returns
        -------
        bool
            Whether the sample was added.
        """
        return self._insert(x, y, query, True, "LLR.add")

    def insert(self, x: Any, y: Any, query: LLRQuery | None = None) -> bool:
        """Insert ``[x | y]`` unless its key is an exact duplicate ([P] Sec. III.D).

        The caller applies the prediction-error rule first. Parameters and result as :meth:`add`.
        """
        return self._insert(x, y, query, False, "LLR.insert")

    def add_unchecked(self, x: np.ndarray, y: np.ndarray, query: LLRQuery) -> bool:
        """:meth:`add` reusing ``query``, without the conversions, for hot loops.

        ``x`` and ``y`` must be C-contiguous float64 arrays and ``query`` the result of
        ``query(x)`` or ``query_unchecked(x)`` on this memory in its current state (the kernel
        still checks it against ``x``, and non-finite values); other shapes take :meth:`add`.
        """
        return self._insert_unchecked(x, y, query, True, "LLR.add")

    def insert_unchecked(self, x: np.ndarray, y: np.ndarray, query: LLRQuery) -> bool:
        """:meth:`insert` reusing ``query``, without the conversions (as :meth:`add_unchecked`)."""
        return self._insert_unchecked(x, y, query, False, "LLR.insert")
