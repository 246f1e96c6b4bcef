"""The k-d tree of the neighbour index: its build over a memory's keys and its compaction.

The tree is balanced and implicit: node ``i`` has children ``2i + 1`` and ``2i + 2``, every
internal node splits its range of the permutation at the middle, on the feature of widest extent,
and the leaves hold at most ``leaf_size`` samples. Every node keeps the tight bounding box of its
samples, and the tree's keys are copied in leaf order, so a leaf is a contiguous run of columns.
The build is deterministic (no random pivots), so the same keys always give the same tree; it
costs O(N log N). :mod:`flexhdp.llr._index` searches it.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.llr.records import (
    TREE_HI,
    TREE_KEYS,
    TREE_LO,
    TREE_PERM,
    TREE_START,
    TREE_STOP,
    KDTree,
    kd_tree,
)

__all__ = ["LEAF_SIZE", "build_tree", "compact_tree", "tree_size"]

#: Default maximum samples per leaf (chosen by benchmarks/bench_index.py).
LEAF_SIZE = 64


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
