"""The kernels' records: every field of every record reaches the kernel that takes it.

Each record is built by its keyword-only factory (:mod:`flexhdp.llr.records`). For every field,
the record is built again with that one field changed, and the kernel's output must change; a
field that a kernel dropped, or read from another field's slot, fails here. Where a field's
effect is known exactly (bounds, the fewer-than-k rule, the nearest-neighbour mode, the
insertion threshold), the test checks that effect, not just a change.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from flexhdp.llr import LLR, LLRQuery, Rule, records
from flexhdp.llr._index import NO_INDEX, build_tree, index_knn, neighbour_index, search
from flexhdp.llr.kernels import ADDED, FEWER_THAN_K, REJECTED, knn_query, try_insert
from flexhdp.llr.query import llr_query
from flexhdp.llr.records import (
    LINEAR,
    NEAREST,
    TRICUBE,
    UNIFORM,
    feature_map,
    fit_settings,
    insert_settings,
    sample_arrays,
)

N = 60
#: A query inside the samples' cloud and one outside the neighbours' box.
INSIDE = np.array([0.1, -0.2])
OUTSIDE = np.array([4.0, 4.0])


def _memory() -> LLR:
    # a product term, so that the feature map's derived table matters
    rng = np.random.default_rng(3)
    llr = LLR(2, 2, k=8, capacity=200, scales=[1.0, 0.5], index="brute")
    for _ in range(N):
        x = rng.normal(size=2)
        y = [x[0] - 2.0 * x[1] + rng.normal(0, 0.3), x[0] * x[1] + rng.normal(0, 0.3)]
        assert llr.add(x, y, rule=Rule.NEW_KEY)
    llr.add_derived_input("x0x1", of=("x0", "x1"), scale=1.0)
    return llr


def _samples(llr: LLR, **changes: np.ndarray) -> dict[str, np.ndarray]:
    # copies of the memory's arrays (a kernel may write them), with some replaced
    mem = llr._mem
    fields = {"keys_t": mem.keys_t, "x": mem.x, "y": mem.y, "ages": mem.ages, "d2": mem.d2}
    fields = {name: a.copy() for name, a in fields.items()}
    fields.update(changes)
    return fields


def _fmap(llr: LLR, **changes: np.ndarray) -> dict[str, np.ndarray]:
    fields = {"scales": llr._mem.scales.copy(), "derived": llr._variables.derived_table()}
    fields.update(changes)
    return fields


def _fit(llr: LLR, **changes: Any) -> dict[str, Any]:
    fields = {
        "k": 8,
        "fit_fewer": False,
        "ridge": 0.0,
        "bounds": np.array([[-np.inf, -np.inf], [np.inf, np.inf]]),
        "weighting": UNIFORM,
        "extrapolation": LINEAR,
        "max_condition": math.inf,
    }
    fields.update(changes)
    return fields


def _query(
    samples: dict[str, np.ndarray],
    fmap: dict[str, np.ndarray],
    fit: dict[str, Any],
    x: np.ndarray = INSIDE,
    count: int = N,
    reset_age: bool = False,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    kk = min(fit["k"], count)
    value, jac = np.empty(2), np.empty((2, 2))
    idx, dist = np.empty(kk, np.int64), np.empty(kk)
    status = knn_query(
        sample_arrays(**samples),
        NO_INDEX,
        count,
        feature_map(**fmap),
        fit_settings(**fit),
        x,
        value,
        jac,
        idx,
        dist,
        reset_age,
    )
    return status, value, jac, idx, dist


def _differ(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    return any(not np.array_equal(u, v) for u, v in zip(a, b, strict=True))


@pytest.fixture(scope="module")
def llr() -> LLR:
    return _memory()


def test_the_records_as_the_llr_builds_them(llr: LLR) -> None:
    # the test's base records are the LLR's own: its query is the kernel's on them
    base = _query(_samples(llr), _fmap(llr), _fit(llr))
    q = llr.query(INSIDE)
    np.testing.assert_array_equal(base[1], q.value)
    np.testing.assert_array_equal(base[3], q.indices)


@pytest.mark.parametrize(
    ("field", "other"),
    [
        ("k", 5),
        ("ridge", 50.0),
        ("weighting", TRICUBE),
        ("max_condition", 1.05),
    ],
)
def test_each_fit_setting_reaches_the_query(llr: LLR, field: str, other: Any) -> None:
    base = _query(_samples(llr), _fmap(llr), _fit(llr))
    changed = _query(_samples(llr), _fmap(llr), _fit(llr, **{field: other}))
    assert _differ(base, changed)


def test_the_bounds_clip_the_prediction(llr: LLR) -> None:
    _, value, *_ = _query(_samples(llr), _fmap(llr), _fit(llr))
    bounds = np.array([[value[0] + 1.0, -np.inf], [np.inf, value[1] - 1.0]])
    _, clipped, *_ = _query(_samples(llr), _fmap(llr), _fit(llr, bounds=bounds))
    np.testing.assert_array_equal(clipped, [value[0] + 1.0, value[1] - 1.0])


def test_fit_fewer_fits_below_k(llr: LLR) -> None:
    # 5 samples, k = 8: "zero" returns 0, "fit" fits the five
    status, zero, *_ = _query(_samples(llr), _fmap(llr), _fit(llr), count=5)
    assert status == FEWER_THAN_K
    np.testing.assert_array_equal(zero, [0.0, 0.0])
    _, fitted, *_ = _query(_samples(llr), _fmap(llr), _fit(llr, fit_fewer=True), count=5)
    assert not np.array_equal(fitted, zero)


def test_nearest_extrapolation_outside_the_box(llr: LLR) -> None:
    samples = _samples(llr)
    base = _query(samples, _fmap(llr), _fit(llr), x=OUTSIDE)
    _, value, jac, idx, _ = _query(samples, _fmap(llr), _fit(llr, extrapolation=NEAREST), x=OUTSIDE)
    np.testing.assert_array_equal(value, samples["y"][idx[0]])
    np.testing.assert_array_equal(jac, 0.0)
    assert not np.array_equal(base[1], value)


def test_each_feature_map_field_reaches_the_query(llr: LLR) -> None:
    base = _query(_samples(llr), _fmap(llr), _fit(llr))
    scales = llr._mem.scales * np.array([1.0, 3.0, 1.0])
    assert _differ(base, _query(_samples(llr), _fmap(llr, scales=scales), _fit(llr)))
    square = np.array([[0], [-1], [2]], dtype=np.int64)  # x0 ** 2 in place of x0 * x1
    assert _differ(base, _query(_samples(llr), _fmap(llr, derived=square), _fit(llr)))


def test_each_sample_array_reaches_the_query(llr: LLR) -> None:
    base = _query(_samples(llr), _fmap(llr), _fit(llr))
    keys_t = llr._mem.keys_t[:, ::-1].copy()  # the keys of other samples under each index
    x = llr._mem.x * 1.5
    y = llr._mem.y + np.array([1.0, -1.0])
    for field, other in (("keys_t", keys_t), ("x", x), ("y", y)):
        changed = _query(_samples(llr, **{field: other}), _fmap(llr), _fit(llr))
        assert _differ(base, changed), field
    # the ages and the search's scratch are written, each in the array given
    ages = np.ones_like(llr._mem.ages)
    d2 = np.full_like(llr._mem.d2, np.nan)
    _, _, _, idx, _ = _query(_samples(llr, ages=ages, d2=d2), _fmap(llr), _fit(llr), reset_age=True)
    assert (ages[idx] == 0.0).all() and (ages[N:] == 1.0).all()
    assert np.isfinite(d2[:N]).all()


def _insert(
    llr: LLR, settings: dict[str, Any], y: np.ndarray, tolerance_rule: bool = True
) -> tuple[int, np.ndarray]:
    samples = _samples(llr)
    status = try_insert(
        sample_arrays(**samples),
        NO_INDEX,
        N,
        feature_map(**_fmap(llr)),
        insert_settings(**settings),
        INSIDE + 0.01,
        y,
        tolerance_rule,
        False,
        np.empty(0, np.int64),
        np.empty(0),
    )
    return status, samples["y"][N].copy()


def test_each_insert_setting_reaches_the_insertion(llr: LLR) -> None:
    unbounded = np.array([[-np.inf, -np.inf], [np.inf, np.inf]])
    y = np.array([5.0, -5.0])
    base = {"k": 8, "eps_eff": 0.0, "bounds": unbounded}
    status, stored = _insert(llr, base, y)
    assert status == ADDED
    np.testing.assert_array_equal(stored, y)
    # the threshold: no sample is that far from its neighbours
    assert _insert(llr, {**base, "eps_eff": 1e6}, y)[0] == REJECTED
    # k: with more neighbours wanted than samples stored, the rule adds anyway (N < k)
    assert _insert(llr, {**base, "eps_eff": 1e6, "k": N + 1}, y)[0] == ADDED
    # the bounds clip the stored outputs
    bounds = np.array([[-1.0, -2.0], [1.0, 2.0]])
    _, clipped = _insert(llr, {**base, "bounds": bounds}, y)
    np.testing.assert_array_equal(clipped, [1.0, -2.0])


def test_the_switch_codes_cannot_be_swapped(llr: LLR) -> None:
    fields = _fit(llr)
    with pytest.raises(ValueError, match="'weighting' parameter of fit_settings"):
        fit_settings(**{**fields, "weighting": LINEAR, "extrapolation": UNIFORM})
    with pytest.raises(ValueError, match="'extrapolation' parameter of fit_settings"):
        fit_settings(**{**fields, "extrapolation": TRICUBE})
    with pytest.raises(TypeError):
        fit_settings(8, False, 0.0, fields["bounds"], UNIFORM, LINEAR, math.inf)  # type: ignore[misc]


def test_a_query_result_by_name() -> None:
    parts = {name: object() for name in LLRQuery._fields}
    q = llr_query(**parts)
    assert all(getattr(q, name) is part for name, part in parts.items())


def test_the_tree_records_by_slot(llr: LLR) -> None:
    # every field of kd_tree and index_record lands at the slot its constant names
    fields = {name: np.empty(i + 1) for i, name in enumerate(("tkeys", "perm", "start", "stop"))}
    fields |= {"lo": np.empty(5), "hi": np.empty(6)}
    tree = records.kd_tree(**fields)
    slots = {"tkeys": records.TREE_KEYS, "perm": records.TREE_PERM, "start": records.TREE_START}
    slots |= {"stop": records.TREE_STOP, "lo": records.TREE_LO, "hi": records.TREE_HI}
    assert all(tree[slots[name]] is a for name, a in fields.items())
    ints, floats = np.empty(1, np.int64), np.empty(2)
    index = records.index_record(ints=ints, floats=floats)
    assert index[records.INDEX_INTS] is ints and index[records.INDEX_FLOATS] is floats


def test_the_packed_tree_searches_as_the_tree(llr: LLR) -> None:
    # the index record unpacked in the kernel is the tree it packed: the same neighbours
    mem = llr._mem
    tree = build_tree(mem.keys_t, N, 4)
    key = mem.keys_t[:, 7] + 0.01
    got = (np.empty(8, np.int64), np.empty(8))
    want = (np.empty(8, np.int64), np.empty(8))
    search(neighbour_index(tree), mem.keys_t, N, key, 8, mem.d2.copy(), *got)
    index_knn(tree, mem.keys_t, N, key, 8, mem.d2.copy(), *want)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])


def test_add_names_its_rule() -> None:
    llr = LLR(1, 1, k=2, capacity=10, scales=[1.0])
    with pytest.raises(TypeError, match=r"'rule' parameter of LLR\.add"):
        llr.add([0.0], [0.0], rule="tolerance")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        llr.add([0.0], [0.0])  # type: ignore[call-arg]
    assert len(llr) == 0
