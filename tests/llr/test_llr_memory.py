"""LLR memory management: insertion rules, output updates, traces, ages and the purge of eq. 15."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _llr_oracles import assert_same, filled, snapshot
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats
from scipy.spatial import cKDTree

from flexhdp.llr import LLR, LLRQuery, Rule

SETTINGS = settings(max_examples=20, deadline=None)


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    n_in=st.integers(1, 4),
    k=st.integers(1, 8),
    tol=st.floats(0.0, 0.5),
    reuse=st.booleans(),
)
def test_add_follows_the_tolerance_rule(
    seed: int, n_in: int, k: int, tol: float, reuse: bool
) -> None:
    """Each add() decision equals the rule of [P] Sec. III.D, evaluated with a KD-tree."""
    rng = np.random.default_rng(seed)
    scales = rng.uniform(0.5, 2, n_in)
    llr = LLR(n_in, 1, k=k, capacity=500, scales=scales, tolerance=tol)
    eps = tol * math.sqrt(n_in)
    stored: list[np.ndarray] = []
    for _ in range(120):
        x = np.round(rng.normal(size=n_in), 1)  # coarse grid: exact duplicates happen
        if stored:
            keys = np.array(stored) / scales
            kk = min(k, len(stored))
            d, _ = cKDTree(keys).query(x / scales, k=kk)
            d = np.atleast_1d(d)
            expect = d.min() > 0 and (d.mean() >= eps or len(stored) < k)
        else:
            expect = True
        q = llr.query(x) if reuse else None
        assert llr.add(x, [0.0], q, rule=Rule.TOLERANCE) == expect
        if expect:
            stored.append(x)
    assert len(llr) == len(stored)
    np.testing.assert_array_equal(llr.inputs, np.array(stored))


def test_tolerance_follows_n_features() -> None:
    llr = LLR(4, 1, k=3, capacity=10, scales=np.ones(4), tolerance=0.01)
    assert llr.effective_tolerance == pytest.approx(0.02)
    llr.tolerance = 0.03
    assert llr.effective_tolerance == pytest.approx(0.06)


def test_settings_changes_apply_to_the_next_insertion() -> None:
    llr = LLR(1, 1, k=1, capacity=10, scales=[1.0])
    assert llr.add([0.0], [0.0], rule=Rule.TOLERANCE)
    assert llr.add([0.5], [0.0], rule=Rule.TOLERANCE)
    llr.tolerance = 1.0
    assert not llr.add([1.2], [0.0], rule=Rule.TOLERANCE)  # nearest distance 0.7 < 1
    llr.k = 5
    assert llr.add([1.2], [0.0], rule=Rule.TOLERANCE)  # N = 2 < k
    assert llr.query([0.0]).indices.shape == (3,)


def test_insert_rejects_only_exact_duplicates() -> None:
    llr = LLR(2, 1, k=3, capacity=10, scales=[1.0, 2.0], tolerance=10.0)
    assert llr.add([0.0, 0.0], [1.0], rule=Rule.NEW_KEY)
    assert llr.add(
        [1e-12, 0.0], [1.0], rule=Rule.NEW_KEY
    )  # far inside the tolerance: still inserted
    assert not llr.add([0.0, 0.0], [5.0], rule=Rule.NEW_KEY)
    q = llr.query([1e-12, 0.0])
    assert not llr.add([1e-12, 0.0], [5.0], q, rule=Rule.NEW_KEY)
    assert llr.add([0.5, 0.5], [2.0], llr.query([0.5, 0.5]), rule=Rule.NEW_KEY)
    assert len(llr) == 3
    np.testing.assert_array_equal(llr.outputs[:, 0], [1.0, 1.0, 2.0])


def test_insert_clips_outputs_and_sets_age_zero() -> None:
    llr = LLR(1, 2, k=1, capacity=4, scales=[1.0], output_bounds=[[-1, 1], [0, 2]])
    llr.age(3.0)
    assert llr.add([0.0], [5.0, -5.0], rule=Rule.NEW_KEY)
    np.testing.assert_array_equal(llr.outputs, [[1.0, 0.0]])
    np.testing.assert_array_equal(llr.ages, [0.0])


def test_memory_grows_past_capacity_and_purge_restores() -> None:
    rng = np.random.default_rng(0)
    llr = LLR(2, 1, k=4, capacity=100, scales=[1.0, 1.0])
    for _ in range(2000):
        llr.add(rng.normal(size=2), [0.0], rule=Rule.NEW_KEY)
    assert len(llr) == 2000
    llr.age(1.0)
    assert llr.purge(rng) == 1900
    assert len(llr) == 100


def test_purge_max_age_then_capacity() -> None:
    rng = np.random.default_rng(1)
    llr = filled(rng, 2, 1, 50, capacity=20)
    llr.age(40.0)
    llr.reset_age(np.arange(10))
    llr.age(5.0)  # ages: first ten 5 s, the rest 45 s
    assert llr.purge(rng, max_age=45.0) == 40
    assert len(llr) == 10
    np.testing.assert_array_equal(llr.ages, 5.0)
    assert llr.purge(rng, max_age=45.0) == 0


def test_purge_removes_with_probability_proportional_to_age() -> None:
    """Remove one sample of N = capacity + 1, many times: removal frequencies follow eq. 15.

    Chi-square goodness-of-fit of the 8 removal counts to age / sum(age); the test fails with
    probability 0.001 for a correct implementation, fixed seed (so deterministic).
    """
    target = np.array([10.0, 8.0, 6.0, 4.0, 3.0, 2.0, 1.0, 0.5])
    n = target.shape[0]
    rng = np.random.default_rng(12345)

    def aged_memory() -> LLR:
        # insert in order of decreasing age, ageing by the differences in between
        llr = LLR(1, 1, k=1, capacity=n - 1, scales=[1.0])
        for i in range(n):
            llr.add([float(i)], [float(i)], rule=Rule.NEW_KEY)
            llr.age(target[i] - (target[i + 1] if i + 1 < n else 0.0))
        return llr

    ages = aged_memory().ages.copy()
    np.testing.assert_allclose(ages, target)
    reps = 4000
    counts = np.zeros(n)
    for _ in range(reps):
        llr = aged_memory()
        assert llr.purge(rng) == 1
        survivors = set(llr.outputs[:, 0].astype(int).tolist())
        (removed,) = set(range(n)) - survivors
        counts[removed] += 1
    expected = reps * ages / ages.sum()
    _, p = stats.chisquare(counts, expected)
    assert p > 0.001
    # and a wrong model (uniform removal) is rejected by the same test
    _, p_uniform = stats.chisquare(counts, np.full(n, reps / n))
    assert p_uniform < 1e-6


def test_purge_all_ages_zero_is_uniform_and_seeded() -> None:
    def run(seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        llr = filled(np.random.default_rng(0), 2, 1, 30, capacity=10)
        assert llr.purge(rng) == 20
        return llr.outputs.copy()

    np.testing.assert_array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


def test_purge_zero_age_samples_go_last() -> None:
    rng = np.random.default_rng(3)
    llr = filled(rng, 1, 1, 20, capacity=15)
    llr.age(1.0)
    llr.reset_age(np.arange(10))  # ten of age 0, ten of age 1
    before = llr.outputs[:, 0].copy()
    assert llr.purge(rng) == 5
    # only samples of age 1 were removed: all age-0 samples survive
    assert set(before[:10].tolist()) <= set(llr.outputs[:, 0].tolist())
    # needing more removals than older samples: all older go, then uniformly among age 0
    llr.age(2.0)
    llr.reset_age(np.arange(12))
    llr.capacity = 5
    survivors_before = llr.outputs[:12, 0].copy()
    assert llr.purge(rng) == 10
    assert set(llr.outputs[:, 0].tolist()) <= set(survivors_before.tolist())


def test_purge_keeps_order_and_rows_consistent() -> None:
    rng = np.random.default_rng(4)
    llr = filled(rng, 3, 2, 200, capacity=50)
    llr.age(1.0)
    llr.reset_age(np.arange(0, 200, 3))
    llr.age(0.5)
    before = snapshot(llr)
    llr.purge(rng)
    rows = {tuple(r) for r in np.hstack([before["inputs"], before["outputs"]])}  # type: ignore[list-item]
    now = np.hstack([llr.inputs, llr.outputs])
    assert all(tuple(r) in rows for r in now)
    pos = [np.flatnonzero((before["inputs"] == r).all(axis=1))[0] for r in llr.inputs]  # type: ignore[operator]
    assert np.all(np.diff(pos) > 0)
    np.testing.assert_array_equal(llr.keys, llr.features / llr.feature_scales)
    q = llr.query(rng.normal(size=3))
    assert q.indices.max() < len(llr)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 300), n_in=st.integers(1, 4))
def test_keep_equals_the_gather_it_replaces(seed: int, n: int, n_in: int) -> None:
    """The compiled in-place compaction of the purge gives numpy's gather ``a[keep]`` of every
    array, bit for bit, for any strictly ascending subset (empty, all, a kept prefix)."""
    rng = np.random.default_rng(seed)
    llr = filled(rng, n_in, 2, n)
    for value in (0.5, 0.25):  # distinct ages and traces, so that each must move with its row
        llr.age(value)
        llr.reset_age(rng.choice(n, size=n // 3, replace=False))
        llr.set_traces(rng.choice(n, size=min(n, 7), replace=False) if n else [], value)
    mem = llr._mem
    keep = np.flatnonzero(rng.random(n) < rng.choice([0.0, 0.5, 0.99, 1.0]))
    if n and rng.random() < 0.3:
        keep = np.arange(rng.integers(0, n + 1))  # a kept prefix: nothing of it moves
    before = snapshot(llr)
    mem.keep(keep)
    assert len(llr) == keep.shape[0]
    for name in ("inputs", "features", "keys", "outputs", "ages", "traces"):
        np.testing.assert_array_equal(getattr(llr, name), before[name][keep])  # type: ignore[index]
    assert not mem.traces[len(llr) :].any()
    np.testing.assert_array_equal(llr.keys, llr.features / llr.feature_scales)


@pytest.mark.parametrize("keep", [[2, 1], [0, 0], [-1, 2], [3, 40], [5, 4, 6]])
def test_keep_refuses_indices_out_of_order_or_range(keep: list[int]) -> None:
    """An in-place compaction is only safe for strictly ascending indices in range: others are
    refused, naming the parameter, and nothing moves."""
    llr = filled(np.random.default_rng(9), 2, 1, 10)
    before = snapshot(llr)
    with pytest.raises(ValueError, match=r"keep_idx must be strictly ascending.*count 10"):
        llr._mem.keep(np.array(keep))
    assert_same(snapshot(llr), before)


def test_update_adds_and_clips() -> None:
    llr = LLR(1, 2, k=1, capacity=5, scales=[1.0], output_bounds=[[-1, 1], [-10, 10]])
    for i in range(3):
        llr.add([float(i)], [0.0, 0.0], rule=Rule.NEW_KEY)
    llr.update([0, 2], [0.5, 1.0])
    llr.update(np.array([2, 2]), [[0.75, 1.0], [0.0, 1.0]])  # repeated index: both apply
    np.testing.assert_array_equal(llr.outputs, [[0.5, 1.0], [0.0, 0.0], [1.0, 3.0]])


def test_traces_sparse_update_equals_dense_formula() -> None:
    rng = np.random.default_rng(5)
    llr = filled(rng, 2, 1, 100, output_bounds=[[-2.0, 2.0]])
    y = llr.outputs[:, 0].copy()
    z = np.zeros(100)
    for _ in range(30):
        idx = rng.choice(100, size=5, replace=False)
        llr.set_traces(idx)
        z[idx] = 1.0
        step = rng.normal() * 0.3
        llr.update_by_traces(step)
        y = np.clip(y + step * z, -2.0, 2.0)
        llr.decay_traces(0.7)
        z *= 0.7
        np.testing.assert_allclose(llr.outputs[:, 0], y, rtol=0, atol=1e-15)
        np.testing.assert_allclose(llr.traces, z, rtol=0, atol=1e-15)
    llr.clear_traces()
    np.testing.assert_array_equal(llr.traces, 0.0)
    llr.update_by_traces(1.0)
    np.testing.assert_allclose(llr.outputs[:, 0], y, atol=1e-15)


def test_traces_survive_growth_and_purge() -> None:
    rng = np.random.default_rng(6)
    llr = filled(rng, 2, 1, 10, capacity=10)
    llr.set_traces([1, 3], 0.5)
    for _ in range(1200):  # forces reallocations
        llr.add(rng.normal(size=2), [0.0], rule=Rule.NEW_KEY)
    llr.set_traces([1100])
    llr.age(1.0)
    llr.reset_age([1, 3, 1100])
    llr.purge(rng)
    assert len(llr) == 10
    t = llr.traces
    assert sorted(t[t > 0].tolist()) == [0.5, 0.5, 1.0]
    before = llr.outputs.copy()
    llr.update_by_traces(2.0)
    np.testing.assert_allclose(llr.outputs[:, 0], before[:, 0] + 2.0 * t)


def test_trace_methods_need_traces() -> None:
    llr = LLR(1, 1, k=1, capacity=2, scales=[1.0])
    with pytest.raises(RuntimeError, match="traces=True"):
        llr.set_traces([0])
    with pytest.raises(RuntimeError, match="traces=True"):
        llr.update_by_traces(1.0)


def test_ages_reset_and_advance() -> None:
    rng = np.random.default_rng(7)
    llr = filled(rng, 2, 1, 5)
    llr.age(0.02)
    llr.age(0.02)
    llr.reset_age([2])
    llr.age(0.5)
    np.testing.assert_allclose(llr.ages, [0.54, 0.54, 0.5, 0.54, 0.54])


def test_clear_keeps_structure() -> None:
    rng = np.random.default_rng(8)
    llr = filled(rng, 3, 2, 40, input_names=("a", "b", "c"))
    llr.clear()
    assert len(llr) == 0 and llr.input_names == ("a", "b", "c")
    assert llr.inputs.shape == (0, 3) and llr.outputs.shape == (0, 2)
    assert llr.add([1.0, 2.0, 3.0], [0.0, 1.0], rule=Rule.NEW_KEY)


def test_views_are_read_only() -> None:
    llr = filled(np.random.default_rng(9), 2, 1, 5)
    for view in (llr.inputs, llr.outputs, llr.ages, llr.traces, llr.keys, llr.features):
        with pytest.raises(ValueError):
            view[0] = 1.0


def test_mismatched_query_rejected_memory_unchanged() -> None:
    rng = np.random.default_rng(10)
    llr = filled(rng, 2, 1, 30, k=5)
    other = llr.query([0.3, 0.3])
    before = snapshot(llr)
    with pytest.raises(ValueError, match=r"'query' parameter of LLR\.add"):
        llr.add([5.0, 5.0], [1.0], other, rule=Rule.TOLERANCE)
    truncated = LLRQuery(other.value, other.jacobian, other.indices[:2], other.distances[:2], True)
    with pytest.raises(ValueError, match=r"'query' parameter of LLR\.add"):
        llr.add([0.3, 0.3], [1.0], truncated, rule=Rule.NEW_KEY)
    assert_same(before, snapshot(llr))


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(0, 120),
    capacity=st.integers(1, 60),
    max_age=st.floats(0.0, 3.0),
)
def test_purge_respects_capacity_and_max_age(
    seed: int, n: int, capacity: int, max_age: float
) -> None:
    rng = np.random.default_rng(seed)
    llr = filled(rng, 2, 1, n, k=1, capacity=capacity)
    for _ in range(4):
        llr.reset_age(rng.choice(max(n, 1), size=min(n, 10), replace=False))
        llr.age(float(rng.uniform(0, 1)))
    rows = {tuple(r) for r in np.hstack([llr.inputs, llr.outputs, llr.ages[:, None]])}
    old = int((llr.ages >= max_age).sum())
    removed = llr.purge(rng, max_age=max_age)
    assert len(llr) == n - removed <= capacity
    assert removed >= old
    assert np.all(llr.ages < max_age)
    assert all(tuple(r) in rows for r in np.hstack([llr.inputs, llr.outputs, llr.ages[:, None]]))


def test_pickle_round_trip() -> None:
    import pickle

    rng = np.random.default_rng(11)
    llr = filled(rng, 3, 2, 50, k=4, output_bounds=[[-1, 1], [-2, 2]])
    llr.add_derived_input("p", of=("x0", "x1"), scale=1.0)
    llr.set_traces([1, 2])
    clone = pickle.loads(pickle.dumps(llr))
    assert_same(snapshot(llr), snapshot(clone))
    xq = rng.normal(size=3)
    for u, v in zip(llr.query(xq), clone.query(xq), strict=True):
        np.testing.assert_array_equal(u, v)


def test_duplicates_found_in_any_block() -> None:
    rng = np.random.default_rng(12)
    llr = LLR(3, 1, k=5, capacity=2000, scales=[1.0, 2.0, 0.5])
    x = rng.normal(size=(1000, 3))
    x[:, 0] = np.round(x[:, 0], 1)  # many keys share the first coordinate
    for xi in x:
        llr.add(xi, [0.0], rule=Rule.NEW_KEY)
    n = len(llr)
    for i in (0, 255, 256, 700, n - 1):
        assert not llr.add(llr.inputs[i].copy(), [1.0], rule=Rule.NEW_KEY)
        assert not llr.add(llr.inputs[i].copy(), [1.0], rule=Rule.TOLERANCE)
        near = llr.inputs[i].copy()
        near[2] = np.nextafter(near[2], np.inf)
        assert llr.add(near, [1.0], rule=Rule.NEW_KEY)
    assert len(llr) == n + 5
