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
pivots), so the same keys always give the same tree; it costs O(N log N).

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

from flexhdp.llr._search import KNN_BLOCK, _block_d2, knn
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

#: Default maximum samples per leaf (chosen by benchmarks/bench_index.py).
LEAF_SIZE = 64

#: Room of the query's stack: a depth-first walk holds at most one entry per level, plus one;
#: 64 levels are far more than any memory (2**63 samples).
_MAX_DEPTH = 64
#: The stack entry that stands for the buffer.
_BUFFER = -1


@numba.njit(cache=True)
def tree_size(n_tree: int, leaf_size: int) -> int:
    """Number of nodes of the tree over ``n_tree`` samples with leaves of ``leaf_size``."""
    levels = 0
    while (n_tree >> levels) > leaf_size:
        levels += 1
    return (1 << (levels + 1)) - 1


@numba.njit(cache=True)
def _select(vals: np.ndarray, perm: np.ndarray, a: int, b: int, nth: int) -> None:
    """Reorder ``vals[a:b]`` (and ``perm`` with it) so that position ``nth`` holds its sorted
    value, smaller-or-equal values before and greater-or-equal after.

    A quickselect with a three-way partition, so that many equal values (keys on a grid) cost
    no more than distinct ones; the pivot is a median of three (deterministic).
    """
    lo = a
    hi = b
    while hi - lo > 1:
        x = vals[lo]
        y = vals[(lo + hi) // 2]
        z = vals[hi - 1]
        pivot = max(min(x, y), min(max(x, y), z))
        lt = lo
        i = lo
        gt = hi
        while i < gt:
            v = vals[i]
            if v < pivot:
                vals[i], vals[lt] = vals[lt], v
                perm[i], perm[lt] = perm[lt], perm[i]
                lt += 1
                i += 1
            elif v > pivot:
                gt -= 1
                vals[i], vals[gt] = vals[gt], v
                perm[i], perm[gt] = perm[gt], perm[i]
            else:
                i += 1
        if nth < lt:
            hi = lt
        elif nth >= gt:
            lo = gt
        else:
            return


@numba.njit(cache=True)
def _box(
    keys_t: np.ndarray, perm: np.ndarray, a: int, b: int, lo: np.ndarray, hi: np.ndarray
) -> None:
    """``lo``, ``hi`` <- the tight bounding box of the keys of samples ``perm[a:b]``."""
    n_feat = keys_t.shape[0]
    for j in range(n_feat):
        lo[j] = np.inf
        hi[j] = -np.inf
    for t in range(a, b):
        s = perm[t]
        for j in range(n_feat):
            v = keys_t[j, s]
            lo[j] = min(lo[j], v)
            hi[j] = max(hi[j], v)


@numba.njit(cache=True)
def _widest(lo: np.ndarray, hi: np.ndarray) -> int:
    """The feature of the box's widest extent (the first of equal ones)."""
    dim = 0
    for j in range(1, lo.shape[0]):
        if hi[j] - lo[j] > hi[dim] - lo[dim]:
            dim = j
    return dim


@numba.njit(cache=True)
def build_tree(keys_t: np.ndarray, n_tree: int, leaf_size: int) -> KDTree:
    """The k-d tree over the keys of samples ``0 : n_tree``.

    Parameters
    ----------
    keys_t : ndarray, shape (n_features, capacity)
        Keys, one column per sample (as :func:`flexhdp.llr._search.knn` takes them).
    n_tree : int
        Number of samples indexed, ``0 <= n_tree <= capacity``.
    leaf_size : int
        Maximum samples per leaf (>= 1).

    Returns
    -------
    KDTree
        The tree; it holds a copy of the keys, so later writes to ``keys_t`` do not reach it.
    """
    n_feat = keys_t.shape[0]
    n_nodes = tree_size(n_tree, leaf_size)
    n_internal = (n_nodes - 1) // 2
    perm = np.arange(n_tree)
    start = np.empty(n_nodes, np.int64)
    stop = np.empty(n_nodes, np.int64)
    lo = np.empty((n_nodes, n_feat))
    hi = np.empty((n_nodes, n_feat))
    vals = np.empty(n_tree)
    start[0] = 0
    stop[0] = n_tree
    # nodes in breadth-first order: a parent is split before its children are boxed
    for node in range(n_nodes):
        a = start[node]
        b = stop[node]
        _box(keys_t, perm, a, b, lo[node], hi[node])
        if node >= n_internal:
            continue
        dim = _widest(lo[node], hi[node])
        for t in range(a, b):
            vals[t] = keys_t[dim, perm[t]]
        mid = (a + b) // 2
        _select(vals, perm, a, b, mid)
        start[2 * node + 1] = a
        stop[2 * node + 1] = mid
        start[2 * node + 2] = mid
        stop[2 * node + 2] = b
    tkeys = np.empty((n_feat, n_tree))
    for j in range(n_feat):
        for t in range(n_tree):
            tkeys[j, t] = keys_t[j, perm[t]]
    return kd_tree(tkeys=tkeys, perm=perm, start=start, stop=stop, lo=lo, hi=hi)


@numba.njit(cache=True)
def index_knn(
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


@numba.njit(cache=True)
def compact_tree(tree: KDTree, keep_idx: np.ndarray) -> KDTree:
    """The tree after the memory kept only the samples ``keep_idx`` (ascending), renumbered.

    A purge removes a few per cent of the samples; rebuilding costs O(N log N), this O(N). The
    tree drops the removed samples from its leaves, renumbers the rest as the compaction does
    (``keep_idx[i]`` becomes ``i``) and keeps its nodes' boxes. A box then may be larger than
    its samples, never smaller, and the pruning of :func:`index_knn` needs only that it holds
    them, so the answers stay exact; a leaf may shrink or empty. Samples of the old buffer that
    survive get the numbers after the tree's, so they stay the buffer.

    Parameters
    ----------
    tree : KDTree
        The tree before the compaction.
    keep_idx : ndarray, shape (n,), int64
        The samples kept, ascending, in the old numbering.

    Returns
    -------
    KDTree
        The tree over the kept samples among the old tree's.
    """
    tkeys = tree[TREE_KEYS]
    perm = tree[TREE_PERM]
    start = tree[TREE_START]
    stop = tree[TREE_STOP]
    lo = tree[TREE_LO]
    hi = tree[TREE_HI]
    n_feat = tkeys.shape[0]
    n_old = perm.shape[0]
    # new number of each old tree sample (-1: removed); the kept ones of the tree come first
    renum = np.full(n_old, -1, np.int64)
    n_tree = 0
    for i in range(keep_idx.shape[0]):
        s = keep_idx[i]
        if s >= n_old:
            break
        renum[s] = i
        n_tree += 1
    # position of each old leaf-order slot in the new leaf order, by a prefix count
    newpos = np.empty(n_old + 1, np.int64)
    new_perm = np.empty(n_tree, np.int64)
    new_keys = np.empty((n_feat, n_tree))
    c = 0
    for t in range(n_old):
        newpos[t] = c
        r = renum[perm[t]]
        if r >= 0:
            new_perm[c] = r
            for j in range(n_feat):
                new_keys[j, c] = tkeys[j, t]
            c += 1
    newpos[n_old] = c
    new_start = np.empty_like(start)
    new_stop = np.empty_like(stop)
    for node in range(start.shape[0]):
        new_start[node] = newpos[start[node]]
        new_stop[node] = newpos[stop[node]]
    return kd_tree(
        tkeys=new_keys,
        perm=new_perm,
        start=new_start,
        stop=new_stop,
        lo=lo.copy(),
        hi=hi.copy(),
    )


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
