"""The LLR sample store: preallocated arrays of keys, inputs, outputs, ages, traces.

The memory of [P] Sec. III.A and III.D.

A sample is ``p = (key, x, y, age, [trace])`` with ``key = x / scales``. The keys
are kept column-wise, shape (n_features, capacity), because the brute-force neighbour search makes
one contiguous pass per feature; the physical inputs are kept row-wise, shape (capacity,
n_features), because the fit gathers k rows. Keeping both avoids the rounding of ``key * scale``:
the regression sees exactly the inputs that were inserted.

Insertion is O(1) into spare slots; when the slots run out every array doubles (amortised O(1)),
so the store may hold more than the nominal capacity between purges. Removal compacts the arrays;
the end-of-episode purge (eq. 15) draws the samples it removes by age.

The memory keeps its neighbour index current (:class:`~flexhdp.llr.search_index.SearchIndex`,
a part of the LLR given to the memory at construction): it tells the index after every change of
the keys (an insertion, a compaction, a reload), and the index decides whether to buffer,
compact, rebuild or drop its tree.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.llr._search import KNN_BLOCK
from flexhdp.llr._updates import set_live
from flexhdp.llr.records import SampleArrays, sample_arrays
from flexhdp.llr.search_index import INDEX_MODES, SearchIndex, buffer_limit, crossover

__all__ = ["INDEX_MODES", "SampleMemory", "buffer_limit", "crossover"]

_MIN_SLOTS = 16


class SampleMemory:
    """Growable arrays holding the samples of one LLR.

    Parameters
    ----------
    n_features : int
        Number of input features (base inputs and derived terms).
    n_outputs : int
        Number of outputs.
    scales : ndarray, shape (n_features,)
        Key divisors, ``key = x / scales``.
    traces : bool
        Whether samples carry eligibility traces.
    slots : int
        Initial number of preallocated sample slots.
    index : SearchIndex
        The neighbour index the memory keeps current.

    Attributes
    ----------
    keys_t : ndarray, shape (n_features, slots)
    x : ndarray, shape (slots, n_features)
        Physical inputs.
    y : ndarray, shape (slots, n_outputs)
    ages : ndarray, shape (slots,)
        Seconds since the sample was last used as a neighbour.
    traces : ndarray, shape (slots,)
        Eligibility traces (all zero when traces are disabled).
    live : ndarray, shape (slots,), int64
        ``live[:n_live]`` lists the samples whose trace was set since the last clear; only those
        are touched by the trace decay and update.
    is_live : ndarray, shape (slots,), bool
    count : int
        Number of stored samples N; slots ``count:`` are free.
    d2 : ndarray, shape (KNN_BLOCK,)
        Scratch space of the neighbour search.
    arrays : SampleArrays
        ``keys_t, x, y, ages, d2`` as the record the kernels take (rebuilt with the arrays).
    search : SearchIndex
        The neighbour index (its ``record`` is what the kernels take).
    """

    def __init__(
        self,
        n_features: int,
        n_outputs: int,
        scales: np.ndarray,
        traces: bool,
        slots: int,
        index: SearchIndex,
    ) -> None:
        self.scales = np.array(scales, dtype=np.float64)
        self.has_traces = bool(traces)
        self.search = index
        self.count = 0
        self.n_live = 0
        self._allocate(n_features, n_outputs, max(int(slots), _MIN_SLOTS))
        self.refresh_index()

    def refresh_index(self) -> None:
        """Rebuild the index over the stored samples (or drop its tree)."""
        self.search.rebuild(self.keys_t, self.count)

    @property
    def n_tree(self) -> int:
        """Number of samples in the index's tree (0 without one)."""
        return self.search.n_tree

    def _allocate(self, n_features: int, n_outputs: int, slots: int) -> None:
        self.keys_t = np.zeros((n_features, slots))
        self.x = np.zeros((slots, n_features))
        self.y = np.zeros((slots, n_outputs))
        self.ages = np.zeros(slots)
        self.traces = np.zeros(slots)
        self.live = np.zeros(slots, dtype=np.int64)
        self.is_live = np.zeros(slots, dtype=bool)
        self.d2 = np.empty(KNN_BLOCK)
        self.arrays: SampleArrays = sample_arrays(
            keys_t=self.keys_t, x=self.x, y=self.y, ages=self.ages, d2=self.d2
        )

    @property
    def slots(self) -> int:
        """Number of allocated sample slots."""
        return int(self.ages.shape[0])

    @property
    def n_features(self) -> int:
        """Number of input features."""
        return int(self.x.shape[1])

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return int(self.y.shape[1])

    def reserve_one(self) -> None:
        """Make sure slot ``count`` exists, doubling every array when full."""
        if self.count < self.slots:
            return
        n = self.count
        new = max(2 * self.slots, _MIN_SLOTS)
        old = (self.keys_t, self.x, self.y, self.ages, self.traces, self.live, self.is_live)
        self._allocate(self.n_features, self.n_outputs, new)
        self.keys_t[:, :n] = old[0][:, :n]
        self.x[:n] = old[1][:n]
        self.y[:n] = old[2][:n]
        self.ages[:n] = old[3][:n]
        self.traces[:n] = old[4][:n]
        self.live[: self.n_live] = old[5][: self.n_live]
        self.is_live[:n] = old[6][:n]

    def load(
        self,
        x: np.ndarray,
        y: np.ndarray,
        ages: np.ndarray,
        traces: np.ndarray | None,
        scales: np.ndarray,
        min_slots: int,
    ) -> None:
        """Replace the whole content (used by compaction and the structural changes).

        Parameters
        ----------
        x : ndarray, shape (N, n_features)
            Physical inputs; the keys are recomputed as ``x / scales``.
        y : ndarray, shape (N, n_outputs)
        ages : ndarray, shape (N,)
        traces : ndarray, shape (N,) or None
            None means all zero.
        scales : ndarray, shape (n_features,)
        min_slots : int
            Allocate at least this many slots.
        """
        n = int(x.shape[0])
        self.scales = np.array(scales, dtype=np.float64)
        self._allocate(int(x.shape[1]), int(y.shape[1]), max(n + 1, int(min_slots), _MIN_SLOTS))
        self.count = n
        self.x[:n] = x
        self.keys_t[:, :n] = (x / self.scales).T
        self.y[:n] = y
        self.ages[:n] = ages
        if traces is not None and self.has_traces:
            self.traces[:n] = traces
        self._rebuild_live()
        self.refresh_index()

    def keep(self, keep_idx: np.ndarray) -> None:
        """Keep only the samples ``keep_idx`` (strictly ascending, below ``count``), in that
        order; compacts in place."""
        idx = np.ascontiguousarray(keep_idx, dtype=np.int64)
        if not _compact(self.x, self.keys_t, self.y, self.ages, self.traces, self.count, idx):
            raise ValueError(
                f"SampleMemory.keep: keep_idx must be strictly ascending indices below the "
                f"count {self.count}; got {keep_idx!r}"
            )
        n = int(idx.shape[0])
        self.traces[n:] = 0.0
        self.count = n
        self._rebuild_live()
        self.search.after_keep(self.keys_t, self.count, idx)

    def purge(self, capacity: int, max_age: float, rng: np.random.Generator) -> int:
        """The end-of-episode purge of [P] Sec. III.D, eq. 15 (rules in :meth:`LLR.purge
        <flexhdp.llr.LLR.purge>`); returns the number of samples deleted."""
        n = self.count
        ages = self.ages[:n]
        keep = np.flatnonzero(ages < max_age)
        excess = keep.shape[0] - capacity
        if excess > 0:
            w = ages[keep]
            positive = np.flatnonzero(w > 0)
            if positive.shape[0] > excess:
                p = w[positive] / w[positive].sum()
                drop = positive[rng.choice(positive.shape[0], size=excess, replace=False, p=p)]
            else:
                zero = np.flatnonzero(w <= 0)
                rest = excess - positive.shape[0]
                pick = rng.choice(zero.shape[0], size=rest, replace=False)
                drop = np.concatenate([positive, zero[pick]])
            mask = np.ones(keep.shape[0], dtype=bool)
            mask[drop] = False
            keep = keep[mask]
        removed = n - keep.shape[0]
        if removed:
            self.keep(keep)
        return removed

    def _rebuild_live(self) -> None:
        self.is_live[:] = False
        nz = np.flatnonzero(self.traces[: self.count])
        self.n_live = int(nz.shape[0])
        self.live[: self.n_live] = nz
        self.is_live[nz] = True

    def clear_traces(self) -> None:
        """Set every trace to zero and empty the live list."""
        live = self.live[: self.n_live]
        self.traces[live] = 0.0
        self.is_live[live] = False
        self.n_live = 0

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Copies of (x, y, ages, traces) of the stored samples."""
        n = self.count
        return (
            self.x[:n].copy(),
            self.y[:n].copy(),
            self.ages[:n].copy(),
            self.traces[:n].copy(),
        )

    def insert_slots(self, n: int) -> None:
        """Account for the ``n`` samples just written at slots ``count : count + n`` by a kernel
        (they join the index's buffer, which is folded into the tree when full: the search gives
        the same answer wherever the tree ends, so one check after all ``n`` suffices)."""
        self.count += n
        if self.count >= self.search.rebuild_at:
            self.search.rebuild(self.keys_t, self.count)

    def set_traces(self, idx: np.ndarray, value: float) -> bool:
        """``traces[idx] = value``; False (nothing changed) if an index is out of range."""
        n = set_live(self.traces, self.is_live, self.live, self.n_live, self.count, idx, value)
        if n < 0:
            return False
        self.n_live = n
        return True


@numba.njit(cache=True)
def _compact(
    x: np.ndarray,
    keys_t: np.ndarray,
    y: np.ndarray,
    ages: np.ndarray,
    traces: np.ndarray,
    count: int,
    keep_idx: np.ndarray,
) -> bool:
    """Move the samples ``keep_idx`` to slots ``0 : len(keep_idx)``, in place; False (nothing
    moved) unless the indices are strictly ascending and below ``count``.

    Strictly ascending indices make the copy safe in place: a sample only moves down, onto a
    slot that no later index reads. It is a plain copy, so the arrays are those numpy's
    ``a[:n] = a[keep_idx]`` gives, without the gathered temporaries (about half of a memory's
    compaction at the end-of-episode purge before).
    """
    n = keep_idx.shape[0]
    for j in range(n):
        if keep_idx[j] >= count or keep_idx[j] < (keep_idx[j - 1] + 1 if j > 0 else 0):
            return False
    for j in range(n):
        src = keep_idx[j]
        if src == j:
            continue
        for c in range(x.shape[1]):
            x[j, c] = x[src, c]
        for c in range(y.shape[1]):
            y[j, c] = y[src, c]
        ages[j] = ages[src]
        traces[j] = traces[src]
    for f in range(keys_t.shape[0]):
        row = keys_t[f]
        for j in range(n):
            row[j] = row[keep_idx[j]]
    return True
