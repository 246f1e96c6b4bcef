"""LLR queries: affine recovery, the pinv fit of eq. 10, kNN against a KD-tree, fewer than k."""

from __future__ import annotations

import numpy as np
import pytest
from _llr_oracles import filled, pinv_fit, reference_query
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from flexhdp.llr import LLR, Rule
from flexhdp.llr._linalg import affine_fit

SETTINGS = settings(max_examples=25, deadline=None)


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    n_in=st.integers(1, 6),
    n_out=st.integers(1, 3),
    extra=st.integers(0, 20),
)
def test_affine_map_and_jacobian_recovered_exactly(
    seed: int, n_in: int, n_out: int, extra: int
) -> None:
    rng = np.random.default_rng(seed)
    k = n_in + 1 + extra
    a = rng.normal(size=(n_out, n_in)) * 3
    b = rng.normal(size=n_out)
    llr = LLR(n_in, n_out, k=k, capacity=200, scales=rng.uniform(0.2, 5, n_in))
    for _ in range(k + 20):
        x = rng.uniform(-5, 5, n_in)
        assert llr.add(x, a @ x + b, rule=Rule.NEW_KEY)
    for _ in range(5):
        xq = rng.uniform(-6, 6, n_in)
        q = llr.query(xq)
        assert q.fitted
        np.testing.assert_allclose(q.value, a @ xq + b, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(q.jacobian, a, rtol=1e-9, atol=1e-9)


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    k=st.integers(1, 30),
    n=st.integers(1, 6),
    m=st.integers(1, 3),
    defect=st.sampled_from(["none", "zero", "constant", "copy", "scaled_copy"]),
    ridge=st.sampled_from([0.0, 1e-6, 1e-2]),
)
def test_fit_equals_numpy_pinv_formula(
    seed: int, k: int, n: int, m: int, defect: str, ridge: float
) -> None:
    """beta = Y X^T pinv(X X^T) (eq. 10), rank-deficient neighbour sets included."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(k, n)) * rng.uniform(0.1, 10, n) + rng.normal(size=n) * 3
    if n > 1:
        if defect == "zero":  # e.g. a2 = 0 for every sample after an action expansion
            x[:, -1] = 0.0
        elif defect == "constant":  # e.g. an action saturated at its bound
            x[:, -1] = 0.3
        elif defect == "copy":
            x[:, -1] = x[:, 0]
        elif defect == "scaled_copy":
            x[:, -1] = 2.0 * x[:, 0]
    y = rng.normal(size=(k, m))
    got = affine_fit(x, y, ridge, np.ones(x.shape[0]))
    want = pinv_fit(x, y, ridge)
    scale = max(1.0, np.abs(want).max())
    if ridge == 0.0:
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-8 * scale)
    else:
        # a small ridge on a rank-deficient set has condition ~ sigma_max^2 / ridge (up to 1e13
        # here): any two stable methods agree only to ~1e-7 relative, as numpy's inv does
        # with a least-squares solution of the augmented system
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5 * scale)


def test_rank_deficient_query_matches_numpy() -> None:
    """All stored actions equal (a2 = 0): the query's beta is numpy's pinv solution."""
    rng = np.random.default_rng(3)
    llr = LLR(3, 2, k=10, capacity=50, scales=[1.0, 1.0, 0.76])
    x = np.column_stack([rng.normal(size=40), rng.normal(size=40), np.zeros(40)])
    y = rng.normal(size=(40, 2))
    for xi, yi in zip(x, y, strict=True):
        llr.add(xi, yi, rule=Rule.NEW_KEY)
    xq = np.array([0.1, -0.2, 0.0])
    q = llr.query(xq)
    beta = pinv_fit(x[q.indices], y[q.indices])
    np.testing.assert_allclose(q.jacobian, beta[:, :3], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(q.value, beta @ np.append(xq, 1.0), rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(q.jacobian[:, 2], 0.0)


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    n_in=st.integers(1, 6),
    n=st.integers(1, 300),
    k=st.integers(1, 40),
)
def test_neighbours_equal_kdtree(seed: int, n_in: int, n: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    scales = rng.uniform(0.1, 10, n_in)
    llr = LLR(n_in, 1, k=k, capacity=max(k, n), scales=scales, fewer_than_k="fit")
    x = rng.normal(size=(n, n_in)) * scales
    for xi in x:
        assert llr.add(xi, [1.0], rule=Rule.NEW_KEY)
    xq = rng.normal(size=n_in) * scales
    q = llr.query(xq)
    kk = min(k, n)
    dist, idx = cKDTree(x / scales).query(xq / scales, k=kk)
    assert set(np.atleast_1d(idx).tolist()) == set(q.indices.tolist())
    np.testing.assert_allclose(q.distances, np.atleast_1d(dist), rtol=1e-12, atol=1e-14)
    assert np.all(np.diff(q.distances) >= 0)
    assert q.indices.dtype == np.int64


def test_query_matches_reference_implementation() -> None:
    rng = np.random.default_rng(11)
    llr = filled(rng, 4, 2, 500, k=30)
    x_all, y_all = llr.inputs.copy(), llr.outputs.copy()
    for _ in range(20):
        xq = rng.normal(size=4)
        q = llr.query(xq)
        value, jac, idx, _ = reference_query(x_all, y_all, llr.scales, xq, 30)
        assert set(idx.tolist()) == set(q.indices.tolist())
        np.testing.assert_allclose(q.value, value, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(q.jacobian, jac, rtol=1e-9, atol=1e-10)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(5, 80))
def test_results_independent_of_insertion_order(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3))
    y = np.sin(x).sum(axis=1, keepdims=True)
    perm = rng.permutation(n)
    kw = {"k": 5, "capacity": n, "scales": [1.0, 0.5, 2.0]}
    one, two = LLR(3, 1, **kw), LLR(3, 1, **kw)  # type: ignore[arg-type]
    for i in range(n):
        one.add(x[i], y[i], rule=Rule.NEW_KEY)
        two.add(x[perm[i]], y[perm[i]], rule=Rule.NEW_KEY)
    for _ in range(5):
        xq = rng.normal(size=3)
        q1, q2 = one.query(xq), two.query(xq)
        np.testing.assert_allclose(q1.value, q2.value, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(q1.jacobian, q2.jacobian, rtol=1e-8, atol=1e-8)
        assert set(perm[q2.indices].tolist()) == set(q1.indices.tolist())


def test_fewer_than_k_zero_and_fit() -> None:
    zero = LLR(2, 1, k=5, capacity=10, scales=[1.0, 1.0])
    fit = LLR(2, 1, k=5, capacity=10, scales=[1.0, 1.0], fewer_than_k="fit")
    for llr in (zero, fit):
        q = llr.query([0.0, 0.0])  # N = 0
        assert not q.fitted and q.indices.shape == (0,) and q.distances.shape == (0,)
        np.testing.assert_array_equal(q.value, [0.0])
        np.testing.assert_array_equal(q.jacobian, [[0.0, 0.0]])
    pts = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
    for p in pts:
        zero.add(p, [2 * p[0] - p[1] + 1], rule=Rule.NEW_KEY)
        fit.add(p, [2 * p[0] - p[1] + 1], rule=Rule.NEW_KEY)
    qz, qf = zero.query([0.5, 0.5]), fit.query([0.5, 0.5])
    assert not qz.fitted and not qf.fitted
    assert qz.indices.shape == (4,) and qf.indices.shape == (4,)
    np.testing.assert_array_equal(qz.value, [0.0])
    np.testing.assert_array_equal(qz.jacobian, [[0.0, 0.0]])
    np.testing.assert_allclose(qf.value, [1.5])
    np.testing.assert_allclose(qf.jacobian, [[2.0, -1.0]], atol=1e-12)
    zero.add([2.0, 2.0], [3.0], rule=Rule.NEW_KEY)
    assert zero.query([0.5, 0.5]).fitted


def test_single_sample_fit_is_constant() -> None:
    llr = LLR(2, 1, k=3, capacity=10, scales=[1.0, 1.0], fewer_than_k="fit")
    llr.add([1.0, 2.0], [4.0], rule=Rule.NEW_KEY)
    q = llr.query([3.0, -1.0])
    beta = pinv_fit(np.array([[1.0, 2.0]]), np.array([[4.0]]))
    np.testing.assert_allclose(q.value, beta @ [3.0, -1.0, 1.0])
    np.testing.assert_allclose(q.jacobian, beta[:, :2])


def test_value_saturated_jacobian_not() -> None:
    llr = LLR(1, 2, k=3, capacity=10, scales=[1.0], output_bounds=[[-1.0, 1.0], [-np.inf, 0.5]])
    for x in (0.0, 0.25, 0.5, 1.0):  # stored outputs inside the bounds
        llr.add([x], [0.5 * x, 0.4 * x], rule=Rule.NEW_KEY)
    q = llr.query([10.0])
    np.testing.assert_allclose(q.value, [1.0, 0.5])
    np.testing.assert_allclose(q.jacobian, [[0.5], [0.4]], atol=1e-12)
    q = llr.query([-10.0])
    np.testing.assert_allclose(q.value, [-1.0, -4.0], atol=1e-12)


def test_zero_mode_value_respects_bounds() -> None:
    llr = LLR(1, 1, k=3, capacity=10, scales=[1.0], output_bounds=[[0.5, 1.0]])
    np.testing.assert_array_equal(llr.query([0.0]).value, [0.5])


def test_query_unchecked_equals_query() -> None:
    rng = np.random.default_rng(2)
    llr = filled(rng, 3, 2, 100, k=8)
    xq = rng.normal(size=3)
    a, b = llr.query(xq), llr.query_unchecked(xq)
    for u, v in zip(a, b, strict=True):
        np.testing.assert_array_equal(u, v)
    with pytest.raises(ValueError, match=r"'x' parameter of LLR\.query must be finite"):
        llr.query_unchecked(np.array([np.inf, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        llr.query_unchecked(np.zeros(4))


def test_neighbours_method_equals_query() -> None:
    rng = np.random.default_rng(4)
    llr = filled(rng, 2, 1, 60, k=7)
    xq = rng.normal(size=2)
    idx, dist = llr.neighbours(xq)
    q = llr.query(xq)
    np.testing.assert_array_equal(idx, q.indices)
    np.testing.assert_array_equal(dist, q.distances)


def test_ties_keep_lower_index_first() -> None:
    llr = LLR(1, 1, k=2, capacity=10, scales=[1.0])
    for x in (1.0, -1.0, 2.0):
        llr.add([x], [0.0], rule=Rule.NEW_KEY)
    q = llr.query([0.0])
    np.testing.assert_array_equal(q.indices, [0, 1])


def test_ridge_fit_equals_formula() -> None:
    rng = np.random.default_rng(5)
    llr = LLR(2, 1, k=6, capacity=50, scales=[1.0, 1.0], ridge=1e-3)
    x = rng.normal(size=(30, 2))
    y = rng.normal(size=(30, 1))
    for xi, yi in zip(x, y, strict=True):
        llr.add(xi, yi, rule=Rule.NEW_KEY)
    xq = np.array([0.2, 0.1])
    q = llr.query(xq)
    beta = pinv_fit(x[q.indices], y[q.indices], ridge=1e-3)
    np.testing.assert_allclose(q.jacobian, beta[:, :2], rtol=1e-9)
    np.testing.assert_allclose(q.value, beta @ np.append(xq, 1.0), rtol=1e-9)


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    n_in=st.integers(1, 6),
    n=st.integers(1, 700),
    k=st.integers(1, 40),
    grid=st.booleans(),
)
def test_search_equals_lexicographic_oracle_bit_for_bit(
    seed: int, n_in: int, n: int, k: int, grid: bool
) -> None:
    # The k smallest (squared distance, index) pairs, nearest first, with the squared distance
    # summed over the features in order: exactly what the kernel must return, rounding included.
    # A grid of integer keys makes many exact ties; n crosses several search blocks.
    rng = np.random.default_rng(seed)
    scales = rng.uniform(0.5, 4.0, n_in)
    keys = rng.integers(-2, 3, size=(n, n_in)).astype(float) if grid else rng.normal(size=(n, n_in))
    llr = LLR(n_in, 1, k=k, capacity=max(k, n), scales=scales, fewer_than_k="fit")
    for key in keys:
        llr.add(key * scales, [0.0], rule=Rule.NEW_KEY)
    stored = llr.keys
    xq = (stored[rng.integers(len(llr))] + (0.0 if grid else rng.normal(0.0, 0.1, n_in))) * scales
    q_key = xq / scales  # as the LLR computes it
    d2 = (stored[:, 0] - q_key[0]) ** 2
    for j in range(1, n_in):
        d2 = d2 + (stored[:, j] - q_key[j]) ** 2
    order = np.lexsort((np.arange(len(llr)), d2))[: min(k, len(llr))]
    idx, dist = llr.neighbours(xq)
    np.testing.assert_array_equal(idx, order)
    np.testing.assert_array_equal(dist, np.sqrt(d2[order]))
