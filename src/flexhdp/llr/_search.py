"""Exact k-nearest-neighbour search in key space, by brute force ([P] Sec. III.A, III.E).

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

A sample's key is its feature vector divided by the scales, and its distance to a query is the
Euclidean distance of the keys. The search is exact: it scans every stored key, in blocks that
stay in L1, and keeps the ``k`` nearest in a sorted insertion top-k, so it needs nothing rebuilt
after an insertion (the KD-tree of [P] Sec. III.E is rebuilt after each one). Ties keep the lower
index first, so the neighbours, their order and their distances are a function of the stored
keys alone.

The keys are passed column-wise, shape (n_features, slots): one contiguous pass per feature.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)

__all__ = ["KNN_BLOCK", "find_duplicate", "knn"]

#: Samples per block of the neighbour search (the scratch array needs this many entries).
KNN_BLOCK = 256


@numba.njit(cache=True)
def _block_d2(keys_t: np.ndarray, start: int, nb: int, q_key: np.ndarray, d2: np.ndarray) -> None:
    """``d2[:nb]``: squared key distances of samples ``start : start + nb`` to ``q_key``.

    The sum runs over the features in order, ``((u_0^2 + u_1^2) + u_2^2) + ...``. Each pass over
    ``d2`` adds two features, which halves the loads and stores of ``d2`` without changing the
    order of the additions (so the distances, and ties between them, stay the same).
    """
    n_feat = keys_t.shape[0]
    if n_feat == 1:
        q0 = q_key[0]
        row = keys_t[0, start : start + nb]
        for t in range(nb):
            u = row[t] - q0
            d2[t] = u * u
        return
    qa = q_key[0]
    qb = q_key[1]
    ra = keys_t[0, start : start + nb]
    rb = keys_t[1, start : start + nb]
    for t in range(nb):
        u = ra[t] - qa
        v = rb[t] - qb
        d2[t] = u * u + v * v
    j = 2
    while j + 1 < n_feat:
        qa = q_key[j]
        qb = q_key[j + 1]
        ra = keys_t[j, start : start + nb]
        rb = keys_t[j + 1, start : start + nb]
        for t in range(nb):
            u = ra[t] - qa
            v = rb[t] - qb
            d2[t] = (d2[t] + u * u) + v * v
        j += 2
    if j < n_feat:
        qa = q_key[j]
        ra = keys_t[j, start : start + nb]
        for t in range(nb):
            u = ra[t] - qa
            d2[t] += u * u


@numba.njit(cache=True, inline="always")
def _count_below(d2: np.ndarray, nb: int, worst: float) -> int:
    """How many of ``d2[:nb]`` are below ``worst`` (a vectorised count, no branch)."""
    hits = 0
    for t in range(nb):
        hits += d2[t] < worst
    return hits


@numba.njit(cache=True, inline="always")
def _insert_sorted(dist_out: np.ndarray, idx_out: np.ndarray, pos: int, d: float, s: int) -> None:
    """Sample ``s`` at squared distance ``d`` into the sorted top-k, moving up from ``pos``."""
    # strict '>' keeps earlier indices first on ties
    while pos > 0 and dist_out[pos - 1] > d:
        dist_out[pos] = dist_out[pos - 1]
        idx_out[pos] = idx_out[pos - 1]
        pos -= 1
    dist_out[pos] = d
    idx_out[pos] = s


@numba.njit(cache=True)
def knn(
    keys_t: np.ndarray,
    count: int,
    q_key: np.ndarray,
    k: int,
    d2: np.ndarray,
    idx_out: np.ndarray,
    dist_out: np.ndarray,
) -> int:
    """Exact k nearest neighbours of ``q_key`` among the first ``count`` keys.

    The search is exact brute force with an insertion top-k, in blocks of samples.

    Parameters
    ----------
    keys_t : ndarray, shape (n_features, capacity)
        Keys (inputs divided by their scales), one column per sample.
    count : int
        Number of stored samples.
    q_key : ndarray, shape (n_features,)
        The query's key.
    k : int
        Number of neighbours wanted.
    d2 : ndarray, shape (>= min(count, KNN_BLOCK),)
        Scratch space for the squared distances of one block.
    idx_out, dist_out : ndarray, shape (>= k,)
        Receive the neighbour indices and their Euclidean key-space distances, nearest first.
        Equal distances keep the lower index first.

    Returns
    -------
    int
        The number of neighbours found, ``min(k, count)``.
    """
    m = 0
    worst = np.inf
    # Blocks keep the squared distances in L1 and let a vectorised count skip blocks with no
    # candidate; the result is the same as one full pass.
    for start in range(0, count, KNN_BLOCK):
        nb = min(KNN_BLOCK, count - start)
        _block_d2(keys_t, start, nb, q_key, d2)
        # hits bounds the insertions this block can make: once that many are made, the rest of
        # the block is at or beyond the worst (which only decreases) and is skipped
        hits = nb
        if m == k:
            hits = _count_below(d2, nb, worst)
            if hits == 0:
                continue
        for t in range(nb):
            d = d2[t]
            if m < k:
                pos = m
                m += 1
            elif d < worst:
                pos = k - 1
            else:
                continue
            _insert_sorted(dist_out, idx_out, pos, d, start + t)
            if m == k:
                worst = dist_out[k - 1]
            hits -= 1
            if hits == 0:
                break
    for i in range(m):
        dist_out[i] = np.sqrt(dist_out[i])
    return m


@numba.njit(cache=True)
def find_duplicate(keys_t: np.ndarray, count: int, q_key: np.ndarray) -> int:
    """Index of a stored key exactly equal to ``q_key``, or -1."""
    n_feat = keys_t.shape[0]
    q0 = q_key[0]
    row0 = keys_t[0]
    for start in range(0, count, KNN_BLOCK):
        stop = min(start + KNN_BLOCK, count)
        # a vectorised count on the first coordinate rules out almost every block
        hits = 0
        for i in range(start, stop):
            hits += row0[i] == q0
        if hits == 0:
            continue
        for i in range(start, stop):
            if row0[i] != q0:
                continue
            same = True
            for j in range(1, n_feat):
                if keys_t[j, i] != q_key[j]:
                    same = False
                    break
            if same:
                return i
    return -1
