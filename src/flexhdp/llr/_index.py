"""An exact k-nearest-neighbour index in key space: a k-d tree plus a linearly scanned buffer.

:func:`flexhdp.llr._search.knn` scans every stored key, which costs O(N) per query (about 20 us at
N = 9500, 4 features, k = 30). The index gives the same answer in a fraction of that: a k-d tree
over the samples ``0 : n_tree`` present when it was built, and a linear scan of the samples
``n_tree : count`` inserted since (the buffer), so an insertion needs no rebuild. The caller
rebuilds when the buffer grows past a threshold, and after anything that moves or changes the
stored keys (a purge compacts them, a structural change recomputes them).

The answer is bit for bit the one of :func:`knn`: the ``min(k, count)`` samples smallest in
(squared distance, index), nearest first, with ties on the lower index first, and distances the
square roots of the same squared distances. Three things make it so:

- a candidate's squared distance is computed by ``_block_d2``, the brute-force search's own code,
  from the same key values (the tree holds an exact copy of its keys, in leaf order, so a leaf is
  one block), so every distance is the same double, and so is every tie;
- the top-k orders by (squared distance, index), because the tree visits samples out of index
  order, where the brute-force scan gets that order for free;
- a node is pruned only when the squared distance from the query to its bounding box exceeds the
  current k-th (strictly: a point at exactly that distance with a lower index still gets in).
  The box distance is summed in the order of ``_block_d2`` (feature after feature, left to
  right), from per-feature gaps no larger than the point's own differences; rounding is
  monotone, so the computed box distance is never above the computed distance of a point inside,
  and the pruning is exact in floating point.

The tree is balanced and implicit: node ``i`` has children ``2i + 1`` and ``2i + 2``, every
internal node splits its range of the permutation at the middle, on the feature of widest extent,
and the leaves hold at most ``leaf_size`` samples. Every node keeps the tight bounding box of its
samples (tighter than the one the splits imply, which prunes more), and the tree's keys are copied
in leaf order, so a leaf is a contiguous run of columns. The build is deterministic (no random
pivots), so the same keys always give the same tree; it costs O(N log N). The build and the
compaction are in :mod:`flexhdp.llr._tree` (re-exported here); this module searches.

The tree is a plain tuple (:data:`KDTree`, as the kernels' records of :mod:`flexhdp.llr.records`),
built by :func:`kd_tree` and read by its ``TREE_*`` slots; it never looks at ``keys_t`` after the
build, and the query reads the buffer from ``keys_t``.

The kernels take a :data:`NeighbourIndex` record, the tree packed into two flat arrays by
:func:`neighbour_index` (fewer arrays to unbox on every call), and search through
:func:`search`, which runs :func:`index_knn` when the record holds a tree and the brute-force
:func:`~flexhdp.llr._search.knn` otherwise. Without a tree the record holds two empty arrays of
the same types, so one compiled specialisation of each kernel serves both.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.llr._search import KNN_BLOCK, _block_d2, knn
from flexhdp.llr._tree import LEAF_SIZE, build_tree, compact_tree, tree_size
from flexhdp.llr.records import (
    INDEX_FLOATS,
    INDEX_INTS,
    TREE_HI,
    TREE_KEYS,
    TREE_LO,
    TREE_PERM,
    TREE_START,
    TREE_STOP,
    KDTree,
    NeighbourIndex,
    index_record,
    kd_tree,
)

__all__ = [
    "LEAF_SIZE",
    "NO_INDEX",
    "build_tree",
    "compact_tree",
    "index_knn",
    "neighbour_index",
    "search",
    "tree_size",
]

#: Room of the query's stack: a depth-first walk holds at most one entry per level, plus one;
#: 64 levels are far more than any memory (2**63 samples).
_MAX_DEPTH = 64
#: The stack entry that stands for the buffer.
_BUFFER = -1


# Complexity 20, over the project's 10 on purpose: every split of the descent and the leaf scan
# into functions of their own measured 3-19 % slower per query (numba keeps more reference
# counting across the calls, inlined or not), and this is the step's hottest kernel.
@numba.njit(cache=True)
def index_knn(  # noqa: C901
    tree: KDTree,
    keys_t: np.ndarray,
    count: int,
    q_key: np.ndarray,
    k: int,
    d2: np.ndarray,
    idx_out: np.ndarray,
    dist_out: np.ndarray,
) -> int:
    """Exact k nearest neighbours of ``q_key`` among the first ``count`` keys, with the tree.

    The same result as ``knn(keys_t, count, q_key, k, ...)``, bit for bit: the tree answers for
    its samples ``0 : n_tree`` and the columns ``n_tree : count`` of ``keys_t`` are scanned.

    Parameters
    ----------
    tree : KDTree
        :func:`build_tree` of these keys; samples ``0 : n_tree`` must not have changed since.
    keys_t : ndarray, shape (n_features, capacity)
        Keys, one column per sample.
    count : int
        Number of stored samples, ``>= n_tree``.
    q_key : ndarray, shape (n_features,)
        The query's key.
    k : int
        Number of neighbours wanted.
    d2 : ndarray, shape (>= min(count, KNN_BLOCK),)
        Scratch space for the squared distances of one leaf or block (as for :func:`knn`).
    idx_out, dist_out : ndarray, shape (>= k,)
        Receive the neighbour indices and their Euclidean key-space distances, nearest first.
        Equal distances keep the lower index first.

    Returns
    -------
    int
        The number of neighbours found, ``min(k, count)``.
    """
    tkeys = tree[TREE_KEYS]
    perm = tree[TREE_PERM]
    start = tree[TREE_START]
    stop = tree[TREE_STOP]
    lo = tree[TREE_LO]
    hi = tree[TREE_HI]
    n_tree = perm.shape[0]
    n_nodes = start.shape[0]
    n_internal = (n_nodes - 1) // 2
    if k <= 0:
        return 0
    n_feat = q_key.shape[0]
    m = 0
    # the k-th of the top-k: a candidate enters iff it is smaller in (distance, index). Until
    # the top-k is full, (inf, count) lets every sample in, even one at an overflowed inf.
    worst = np.inf
    worst_s = count
    # Depth-first, nearer child first. Each entry keeps its box distance, checked again when
    # popped, because the k-th distance may have shrunk meanwhile. The buffer is the entry
    # BUFFER at the bottom, with box distance 0: it is scanned last, when the k-th distance is
    # smallest.
    stack = np.empty(_MAX_DEPTH, np.int64)
    stack_d = np.empty(_MAX_DEPTH)
    stack[0] = _BUFFER
    stack_d[0] = 0.0
    top = 1
    if n_tree > 0:
        stack[1] = 0
        stack_d[1] = 0.0
        top = 2
    while top > 0:
        top -= 1
        # strict: a box at exactly the k-th distance may hold a tie with a lower index
        if stack_d[top] > worst:
            continue
        node = stack[top]
        if node >= n_internal or node == _BUFFER:
            buffer = node == _BUFFER
            if buffer:
                a = n_tree
                b = count
            else:
                a = start[node]
                b = stop[node]
            # blocks of the buffer (a leaf is one block): their squared distances by the
            # brute-force search's own code, vectorised, so they are its doubles
            for blk in range(a, b, KNN_BLOCK):
                nb = min(KNN_BLOCK, b - blk)
                if buffer:
                    _block_d2(keys_t, blk, nb, q_key, d2)
                else:
                    _block_d2(tkeys, blk, nb, q_key, d2)
                # a vectorised count skips a block with no candidate, as knn does
                hits = 0
                for t in range(nb):
                    hits += d2[t] <= worst
                if hits == 0:
                    continue
                for t in range(nb):
                    d = d2[t]
                    if d > worst:
                        continue
                    s = blk + t if buffer else perm[blk + t]
                    if d == worst and s > worst_s:
                        continue
                    if m < k:
                        pos = m
                        m += 1
                    else:
                        pos = k - 1
                    while pos > 0 and (
                        dist_out[pos - 1] > d or (dist_out[pos - 1] == d and idx_out[pos - 1] > s)
                    ):
                        dist_out[pos] = dist_out[pos - 1]
                        idx_out[pos] = idx_out[pos - 1]
                        pos -= 1
                    dist_out[pos] = d
                    idx_out[pos] = s
                    if m == k:
                        worst = dist_out[k - 1]
                        worst_s = idx_out[k - 1]
            continue
        left = 2 * node + 1
        right = left + 1
        # the box distances of both children, each summed as _block_d2 sums: every gap is
        # lo - q or q - hi (or 0), at most |p - q| of a point p inside, after rounding too, and
        # squares and sums round monotonically, so a box is never farther than its points
        dl = 0.0
        dr = 0.0
        for j in range(n_feat):
            q = q_key[j]
            # max() rather than branches: the same value (one of the two is <= 0 in a box),
            # without the mispredictions
            g = max(lo[left, j] - q, q - hi[left, j], 0.0)
            dl += g * g
            g = max(lo[right, j] - q, q - hi[right, j], 0.0)
            dr += g * g
        if dl <= dr:
            stack[top] = right
            stack_d[top] = dr
            stack[top + 1] = left
            stack_d[top + 1] = dl
        else:
            stack[top] = left
            stack_d[top] = dl
            stack[top + 1] = right
            stack_d[top + 1] = dr
        top += 2
    for i in range(m):
        dist_out[i] = np.sqrt(dist_out[i])
    return m


def neighbour_index(tree: KDTree | None) -> NeighbourIndex:
    """The kernels' index record: ``tree`` packed into two flat arrays, or none (empty ones).

    Numba unboxes each array argument of a call on its own, about 0.15 us apiece, so the six
    arrays of a tree are packed into one int64 array ``[n_tree, n_nodes | perm | start | stop]``
    and one float64 array ``[tkeys | lo | hi]`` (each flattened in C order); :func:`search`
    takes views of them. Without a tree both arrays are empty.
    """
    if tree is None:
        return NO_INDEX
    tkeys = tree[TREE_KEYS]
    perm = tree[TREE_PERM]
    start = tree[TREE_START]
    stop = tree[TREE_STOP]
    lo = tree[TREE_LO]
    hi = tree[TREE_HI]
    head = np.array([perm.shape[0], start.shape[0]], np.int64)
    ints = np.concatenate((head, perm, start, stop))
    floats = np.concatenate((tkeys.ravel(), lo.ravel(), hi.ravel()))
    return index_record(ints=ints, floats=floats)


#: The record without a tree.
NO_INDEX: NeighbourIndex = index_record(ints=np.empty(0, np.int64), floats=np.empty(0))


@numba.njit(cache=True)
def _unpack(index: NeighbourIndex, n_feat: int) -> KDTree:
    """The tree of a :func:`neighbour_index` record, as views of its two arrays."""
    ints = index[INDEX_INTS]
    floats = index[INDEX_FLOATS]
    n_tree = ints[0]
    n_nodes = ints[1]
    perm = ints[2 : 2 + n_tree]
    start = ints[2 + n_tree : 2 + n_tree + n_nodes]
    stop = ints[2 + n_tree + n_nodes : 2 + n_tree + 2 * n_nodes]
    a = n_feat * n_tree
    b = a + n_nodes * n_feat
    tkeys = floats[:a].reshape((n_feat, n_tree))
    lo = floats[a:b].reshape((n_nodes, n_feat))
    hi = floats[b : b + n_nodes * n_feat].reshape((n_nodes, n_feat))
    return kd_tree(tkeys=tkeys, perm=perm, start=start, stop=stop, lo=lo, hi=hi)


@numba.njit(cache=True)
def search(
    index: NeighbourIndex,
    keys_t: np.ndarray,
    count: int,
    q_key: np.ndarray,
    k: int,
    d2: np.ndarray,
    idx_out: np.ndarray,
    dist_out: np.ndarray,
) -> int:
    """Exact k nearest neighbours, through the tree of ``index`` when it holds one.

    Arguments and result as :func:`flexhdp.llr._search.knn`, which gives the same bits.
    """
    if index[INDEX_INTS].shape[0] > 0:
        tree = _unpack(index, keys_t.shape[0])
        return index_knn(tree, keys_t, count, q_key, k, d2, idx_out, dist_out)
    return knn(keys_t, count, q_key, k, d2, idx_out, dist_out)
