"""The neighbour index of an LLR's memory: when the k-d tree is built, compacted or dropped.

The kernels search a memory's keys through a :data:`~flexhdp.llr._index.NeighbourIndex`
record (:mod:`flexhdp.llr._index`): a k-d tree over the samples present at its build and a
scanned buffer of those inserted since, or no tree at all. :class:`SearchIndex` is the part of
an :class:`~flexhdp.llr.LLR` that keeps that record and decides its upkeep. An insertion only
appends to the buffer; the tree is rebuilt when the buffer passes :func:`buffer_limit` (a
rebuild costs O(N log N), a buffered sample about 1.5 ns per query), compacted after a purge,
and built again after anything that recomputes the keys. Below :func:`crossover` samples the
brute-force scan is faster than the tree, and the index keeps none. The memory
(:class:`~flexhdp.llr.memory.SampleMemory`), which moves the keys, tells the index when it did;
the index changes the speed of a search, never its result.
"""

from __future__ import annotations

import numpy as np

from flexhdp.llr._index import NO_INDEX, neighbour_index
from flexhdp.llr._tree import LEAF_SIZE, build_tree, compact_tree
from flexhdp.llr.records import TREE_PERM, KDTree, NeighbourIndex

__all__ = ["INDEX_MODES", "SearchIndex", "buffer_limit", "crossover"]

#: The neighbour index choices: a tree above the crossover, always a tree, never a tree.
INDEX_MODES = ("auto", "kdtree", "brute")
#: A memory with no tree rebuilds at this count, which it never reaches.
_NEVER = 1 << 62
#: Parameters of :func:`crossover`.
CROSSOVER_BASE = 100.0
CROSSOVER_GROWTH = 1.5
#: Smallest buffer limit of :func:`buffer_limit`, and the fraction of the tree's size above it.
BUFFER_MIN = 1024
BUFFER_FRACTION = 8


def crossover(n_features: int) -> int:
    """The sample count from which the tree answers an ``LLR.query`` faster than brute force.

    Measured through ``LLR.query`` (``benchmarks/bench_llr.py --crossover``, k = 27): about 200
    samples with 2 features, 500 with 4, 700 with 6 and 2,000 or more with 8. It grows
    geometrically with the dimension, as the tree's pruning weakens, so ``100 * 1.5**d``.
    """
    return int(CROSSOVER_BASE * CROSSOVER_GROWTH**n_features)


def buffer_limit(n_tree: int) -> int:
    """The buffer size past which the tree over ``n_tree`` samples is rebuilt.

    A rebuild over N samples costs about 2 ms at N = 10,000 (4 features); a buffered sample
    about 1.5 ns per query. In ``benchmarks/bench_training.py`` (memories of 9,500 / 9,500 /
    6,500, about one insertion per memory per step) max(1024, N / 8) gave a mean step of 241 us
    and a purge of 4.6 ms, max(512, N / 16) 247 us and 6.4 ms, max(2048, N / 4) 238 us but a
    slower query (a longer buffer) and a 1 ms rebuild step.
    """
    return max(BUFFER_MIN, n_tree // BUFFER_FRACTION)


class SearchIndex:
    """The neighbour index of one memory, and the rules of its upkeep.

    Parameters
    ----------
    mode : {"auto", "kdtree", "brute"}
        A tree from :func:`crossover` samples on, always, or never.

    Attributes
    ----------
    mode : str
    record : NeighbourIndex
        The record the kernels take: the tree over samples ``0 : n_tree``, or none.
    tree : KDTree or None
        The tree itself (what a compaction starts from).
    n_tree : int
        Number of samples in the tree (0 without one).
    rebuild_at : int
        The sample count at which the buffer is full and the tree is rebuilt.
    """

    def __init__(self, mode: str) -> None:
        self.mode = mode
        self.record: NeighbourIndex = NO_INDEX
        self.tree: KDTree | None = None
        self.n_tree = 0
        self.rebuild_at = _NEVER
        self._built = 0

    def rebuild(self, keys_t: np.ndarray, count: int) -> None:
        """Build the tree over keys ``0 : count``, or drop it where brute force is faster.

        Called whenever those keys may have changed, and when the buffer is full.
        """
        self.record = NO_INDEX
        self.tree = None
        self.n_tree = 0
        n_features = keys_t.shape[0]
        if self.mode == "brute":
            self.rebuild_at = _NEVER
        elif self.mode == "auto" and count < crossover(n_features):
            self.rebuild_at = crossover(n_features)
        else:
            self._use_tree(build_tree(keys_t, count, LEAF_SIZE))
            self._built = count

    def _use_tree(self, tree: KDTree) -> None:
        self.tree = tree
        self.record = neighbour_index(tree)
        self.n_tree = n = int(tree[TREE_PERM].shape[0])
        self.rebuild_at = n + buffer_limit(n) + 1

    def after_keep(self, keys_t: np.ndarray, count: int, keep_idx: np.ndarray) -> None:
        """The index after the memory kept only the samples ``keep_idx`` (now ``0 : count``).

        The tree without the removed samples, while it keeps at least 3/4 of the samples it
        was built over (a purge removes a few per cent) and the buffer is under half its
        limit; otherwise a rebuild, or no tree below the crossover. Folding a half-full buffer
        here, at the end-of-episode purge, rather than when it is full, moves most rebuilds out
        of the training steps.
        """
        tree = self.tree
        if tree is None or (self.mode == "auto" and count < crossover(keys_t.shape[0])):
            self.rebuild(keys_t, count)
            return
        compacted = compact_tree(tree, keep_idx)
        n_tree = int(compacted[TREE_PERM].shape[0])
        if 4 * n_tree < 3 * self._built or 2 * (count - n_tree) > buffer_limit(n_tree):
            self.rebuild(keys_t, count)
        else:
            self._use_tree(compacted)
