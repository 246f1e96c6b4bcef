"""The LLR seen by a compiled caller: one record of what its kernel takes, and what it hands back.

A learner that runs a whole part of its step in one compiled call (the MLAC critic's and actor's
updates, :mod:`flexhdp.mlac.step_kernels`) queries, inserts, updates outputs, sets traces and
ages the memory inside that call, with the LLR's own kernels. Before the call it takes the
memory's :data:`~flexhdp.llr.records.MemoryView` with :func:`kernel_view`; after it, it reports
with :func:`settle` how many samples it wrote at the free slots and how long the live-trace list
has become, so that the memory's count and its neighbour index follow, as after
:meth:`LLR.add <flexhdp.llr.LLR.add>`. Both are methods of :class:`~flexhdp.llr.LLR` (its class
body names them).
"""

from __future__ import annotations

from flexhdp.llr.parts import LLRParts
from flexhdp.llr.records import MemoryView, memory_view

__all__ = ["kernel_view", "settle"]


def kernel_view(self: LLRParts) -> MemoryView:
    """The memory's :data:`~flexhdp.llr.records.MemoryView`, with a free slot at its count.

    Valid until :func:`settle`: the arrays may be reallocated by the next insertion or
    structural change.
    """
    mem = self._mem
    if mem.count >= mem.ages.shape[0]:  # no free slot
        mem.reserve_one()
    return memory_view(
        samples=mem.arrays,
        index=self._index.record,
        count=mem.count,
        fmap=self._feature_map,
        fit=self._fit_settings,
        insert=self._insert_settings,
        bounds=self._bounds,
        traces=mem.traces,
        is_live=mem.is_live,
        live=mem.live,
        n_live=mem.n_live,
    )


def settle(self: LLRParts, added: int, n_live: int) -> None:
    """After a kernel on :func:`kernel_view`: account for the ``added`` samples it wrote at the
    free slots (a bool for one at most; the index takes them into its buffer, or rebuilds) and
    for the new length of the live-trace list."""
    mem = self._mem
    mem.n_live = n_live
    if added:
        mem.insert_slots(int(added))
