"""The k-d tree index gives the brute-force search's neighbours, order and distances, bit for bit.

The oracle is :func:`flexhdp.llr._search.knn` itself: same count, same indices in the same order,
same distance doubles. The keys favour the hard cases of an exact tree search: duplicates, points
on a grid (many equal distances, so ties at the k-th distance that a pruning by ``>=`` would get
wrong), clusters, distances that overflow, and a buffer of samples appended after the build.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flexhdp.llr._index import LEAF_SIZE, build_tree, index_knn, tree_size
from flexhdp.llr._search import KNN_BLOCK, knn

SETTINGS = settings(max_examples=60, deadline=None)

KINDS = ("grid", "duplicates", "normal", "clusters", "huge")


def _keys(kind: str, rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """``n`` keys, shape (n, d), of the given kind."""
    if kind == "grid":
        return rng.integers(-3, 4, (n, d)).astype(float)
    if kind == "duplicates":
        pool = rng.normal(size=(max(1, n // 8), d))
        return pool[rng.integers(0, pool.shape[0], n)]
    if kind == "clusters":
        centres = rng.normal(size=(3, d)) * 5
        return centres[rng.integers(0, 3, n)] + 0.01 * np.round(rng.normal(size=(n, d)), 1)
    if kind == "huge":  # squared distances overflow to inf: ties at infinity
        return rng.choice([-1e200, 0.0, 1e200, 3e199], (n, d))
    return rng.normal(size=(n, d))


def _queries(kind: str, rng: np.random.Generator, keys: np.ndarray, n_q: int) -> np.ndarray:
    """Queries on stored keys, on the half grid between them, and elsewhere."""
    d = keys.shape[1]
    out = [_keys(kind, rng, n_q, d), rng.integers(-7, 8, (n_q, d)) / 2.0]
    if keys.shape[0]:
        out.append(keys[rng.integers(0, keys.shape[0], n_q)])
    return np.vstack(out)


def _slots(keys: np.ndarray, spare: int) -> np.ndarray:
    """Column-wise keys with ``spare`` unused slots of NaN after them (never to be read)."""
    n, d = keys.shape
    keys_t = np.full((d, n + spare), np.nan)
    keys_t[:, :n] = keys.T
    return keys_t


def _assert_same(tree: tuple, keys_t: np.ndarray, count: int, q: np.ndarray, k: int) -> None:
    d2 = np.empty(KNN_BLOCK)
    i1, i2 = np.full(k, -7, np.int64), np.full(k, -9, np.int64)
    r1, r2 = np.full(k, -7.0), np.full(k, -9.0)
    m1 = knn(keys_t, count, q, k, d2, i1, r1)
    m2 = index_knn(tree, keys_t, count, q, k, d2, i2, r2)
    assert m1 == m2 == min(k, count)
    np.testing.assert_array_equal(i2[:m2], i1[:m1])
    assert r2[:m2].tobytes() == r1[:m1].tobytes()


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    kind=st.sampled_from(KINDS),
    d=st.integers(1, 8),
    count=st.integers(0, 400),
    tree_share=st.floats(0.0, 1.0),
    leaf=st.integers(1, 70),
    k_extra=st.integers(0, 40),
)
def test_tree_plus_buffer_equals_brute_force(
    seed: int, kind: str, d: int, count: int, tree_share: float, leaf: int, k_extra: int
) -> None:
    """Any split into tree and buffer, any leaf size, k from 1 to past the count."""
    rng = np.random.default_rng(seed)
    keys = _keys(kind, rng, count, d)
    keys_t = _slots(keys, 5)
    n_tree = round(tree_share * count)
    tree = build_tree(keys_t, n_tree, leaf)
    for q in _queries(kind, rng, keys, 4):
        for k in {1, min(30, count + 1), 1 + k_extra, count + 2}:
            _assert_same(tree, keys_t, count, q, k)


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    kind=st.sampled_from(KINDS),
    d=st.integers(1, 8),
    k=st.integers(1, 35),
    steps=st.lists(st.tuples(st.integers(0, 120), st.booleans()), min_size=1, max_size=6),
)
def test_appends_and_rebuilds(
    seed: int, kind: str, d: int, k: int, steps: list[tuple[int, bool]]
) -> None:
    """A memory's life: batches appended at ``count``, a rebuild now and then, queries between."""
    rng = np.random.default_rng(seed)
    total = sum(n for n, _ in steps)
    keys = _keys(kind, rng, total, d)
    keys_t = _slots(keys, 3)
    keys_t[:, :] = np.nan
    count = 0
    tree = build_tree(keys_t, 0, LEAF_SIZE)
    for n_new, rebuild in steps:
        keys_t[:, count : count + n_new] = keys[count : count + n_new].T  # the inserts
        count += n_new
        if rebuild:
            tree = build_tree(keys_t, count, 1 + int(rng.integers(0, 40)))
        for q in _queries(kind, rng, keys[:count], 3):
            _assert_same(tree, keys_t, count, q, k)


def test_large_grid_with_ties() -> None:
    """Thousands of grid points, deep trees: every query has ties at the k-th distance."""
    rng = np.random.default_rng(7)
    for d, n in ((2, 6000), (4, 5000), (8, 3000)):
        keys = rng.integers(-4, 5, (n, d)).astype(float)
        keys_t = _slots(keys, 0)
        n_tree = n - 700
        tree = build_tree(keys_t, n_tree, 16)
        for q in _queries("grid", rng, keys, 40):
            for k in (1, 9, 30, 200):
                _assert_same(tree, keys_t, n, q, k)


def test_tree_is_a_partition_with_tight_boxes() -> None:
    """Every sample once, leaves within the size, boxes tight around their samples, a copy of
    the keys, and the same tree from the same keys."""
    rng = np.random.default_rng(3)
    n, d, leaf = 1000, 3, 20
    keys = np.round(rng.normal(size=(n, d)), 1)
    keys_t = _slots(keys, 10)
    tree = build_tree(keys_t, n, leaf)
    tkeys, perm, start, stop, lo, hi = tree
    np.testing.assert_array_equal(np.sort(perm), np.arange(n))
    np.testing.assert_array_equal(tkeys, keys_t[:, perm])
    n_nodes = tree_size(n, leaf)
    assert start.shape[0] == n_nodes
    n_internal = (n_nodes - 1) // 2
    for node in range(n_nodes):
        pts = tkeys[:, start[node] : stop[node]]
        np.testing.assert_array_equal(lo[node], pts.min(axis=1))
        np.testing.assert_array_equal(hi[node], pts.max(axis=1))
        if node < n_internal:
            assert start[2 * node + 1] == start[node] and stop[2 * node + 2] == stop[node]
            assert stop[2 * node + 1] == start[2 * node + 2]
        else:
            assert 1 <= stop[node] - start[node] <= leaf
    again = build_tree(keys_t.copy(), n, leaf)
    for a, b in zip(tree, again, strict=True):
        np.testing.assert_array_equal(a, b)
    keys_t[:, :] = 0.0  # the tree holds its own copy
    np.testing.assert_array_equal(tkeys, keys[perm].T)
