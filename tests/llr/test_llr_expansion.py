"""The five structural changes of [P] Sec. IV and what each preserves."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _llr_oracles import assert_same, filled, snapshot
from hypothesis import given, settings
from hypothesis import strategies as st

from flexhdp.llr import LLR, Rule

SETTINGS = settings(max_examples=20, deadline=None)


def _aged_traced(rng: np.random.Generator, n_in: int, n_out: int, n: int) -> LLR:
    llr = filled(rng, n_in, n_out, n, input_names=[f"s{i}" for i in range(n_in)])
    llr.age(1.0)
    llr.reset_age(np.arange(0, n, 2))
    llr.age(0.25)
    llr.set_traces(np.arange(0, n, 3), 0.5)
    return llr


def test_clone_maps_n_to_n_clones_times_n() -> None:
    rng = np.random.default_rng(0)
    n, n_clones, mean, std = 400, 3, 0.2, 0.106
    llr = _aged_traced(rng, 2, 1, n)
    before = snapshot(llr)
    llr.add_input(
        "theta", scale=2.3, method="clone", mean=mean, std=std, n_clones=n_clones, rng=rng
    )
    assert len(llr) == n_clones * n
    assert llr.input_names == ("s0", "s1", "theta")
    np.testing.assert_array_equal(llr.scales, np.append(before["scales"], 2.3))
    rep = np.repeat
    np.testing.assert_array_equal(llr.inputs[:, :2], rep(before["inputs"], n_clones, axis=0))
    np.testing.assert_array_equal(llr.outputs, rep(before["outputs"], n_clones, axis=0))
    np.testing.assert_array_equal(llr.ages, rep(before["ages"], n_clones))
    np.testing.assert_array_equal(llr.traces, rep(before["traces"], n_clones))
    col = llr.inputs[:, 2]
    m = col.shape[0]
    # 5-sigma bands of the sample mean and standard deviation for m normal draws
    assert abs(col.mean() - mean) < 5 * std / math.sqrt(m)
    assert abs(col.std(ddof=1) - std) < 5 * std / math.sqrt(2 * (m - 1))
    # each copy draws its own value
    assert np.unique(col.reshape(n, n_clones), axis=1).shape == (n, n_clones)
    assert llr.effective_tolerance == pytest.approx(llr.tolerance * math.sqrt(3))
    np.testing.assert_array_equal(llr.keys, llr.features / llr.feature_scales)


def test_nine_fold_expansion_of_the_paper() -> None:
    """Phase 1 -> 2 of the FFA: theta then thetadot cloned x3 each gives 9N samples."""
    rng = np.random.default_rng(1)
    llr = LLR(2, 1, k=5, capacity=1000, scales=[2.7257602, 5.0], input_names=("z", "zdot"))
    for _ in range(100):
        llr.add(rng.normal(size=2), [rng.normal()], rule=Rule.NEW_KEY)
    y = llr.outputs.copy()
    llr.add_input("theta", scale=2.301822, method="clone", std=0.106011, n_clones=3, rng=rng)
    llr.add_input("thetadot", scale=6.357142, method="clone", std=0.761986, n_clones=3, rng=rng)
    assert len(llr) == 900 and llr.input_names == ("z", "zdot", "theta", "thetadot")
    np.testing.assert_array_equal(llr.outputs, np.repeat(y, 9, axis=0))


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    method=st.sampled_from(["clone", "zero", "gauss"]),
    n_in=st.integers(1, 4),
    n=st.integers(0, 60),
    n_clones=st.integers(1, 4),
    data=st.data(),
)
def test_gain_then_lose_input_restores_memory(
    seed: int, method: str, n_in: int, n: int, n_clones: int, data: st.DataObject
) -> None:
    rng = np.random.default_rng(seed)
    llr = _aged_traced(rng, n_in, 2, n)
    before = snapshot(llr)
    index = data.draw(st.integers(0, n_in))
    llr.add_input("new", scale=0.7, method=method, std=0.3, n_clones=n_clones, rng=rng, index=index)
    assert llr.input_names.index("new") == index
    llr.remove_input("new")
    assert_same(before, snapshot(llr))


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n_in=st.integers(1, 4), n_out=st.integers(1, 3))
def test_affine_predictions_unchanged_by_clone_expansion(seed: int, n_in: int, n_out: int) -> None:
    """Outputs affine in the old inputs stay exactly predicted, with zero slope along the new."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n_out, n_in))
    # k > 3 (n_in + 1): the neighbours come from at least n_in + 2 distinct parents
    llr = LLR(n_in, n_out, k=3 * (n_in + 1) + 1, capacity=500, scales=np.ones(n_in))
    for _ in range(60):
        x = rng.uniform(-1, 1, n_in)
        llr.add(x, a @ x, rule=Rule.NEW_KEY)
    llr.add_input("new", scale=1.0, method="clone", std=0.1, n_clones=3, rng=rng)
    for _ in range(5):
        xq = rng.uniform(-1, 1, n_in)
        q = llr.query(np.append(xq, rng.normal() * 0.1))
        np.testing.assert_allclose(q.value, a @ xq, atol=1e-8)
        np.testing.assert_allclose(q.jacobian[:, :n_in], a, atol=1e-8)
        np.testing.assert_allclose(q.jacobian[:, n_in], 0.0, atol=1e-8)


def test_smooth_predictions_on_old_subspace_barely_change() -> None:
    rng = np.random.default_rng(2)
    llr = LLR(2, 1, k=12, capacity=5000, scales=[1.0, 1.0])
    for _ in range(800):
        x = rng.uniform(-2, 2, 2)
        llr.add(x, [np.sin(x[0]) * np.cos(x[1])], rule=Rule.NEW_KEY)
    xq = rng.uniform(-1.5, 1.5, (200, 2))
    before = np.array([llr.query(x).value[0] for x in xq])
    llr.add_input("theta", scale=1.0, method="clone", std=0.05, n_clones=3, rng=rng)
    after = np.array([llr.query(np.append(x, 0.0)).value[0] for x in xq])
    truth = np.sin(xq[:, 0]) * np.cos(xq[:, 1])
    err_before = np.abs(before - truth).max()
    assert np.abs(after - before).max() < 0.05
    assert np.abs(after - truth).max() < 2 * err_before + 0.01


def test_gain_input_zero_and_gauss() -> None:
    rng = np.random.default_rng(3)
    llr = _aged_traced(rng, 2, 1, 500)
    before = snapshot(llr)
    llr.add_input("z0", scale=1.0, method="zero", index=0)
    np.testing.assert_array_equal(llr.inputs[:, 0], 0.0)
    np.testing.assert_array_equal(llr.inputs[:, 1:], before["inputs"])
    llr.add_input("g", scale=3.0, method="gauss", mean=1.0, std=2.0, rng=rng)
    col = llr.inputs[:, 3]
    assert len(llr) == 500 and llr.feature_scales[3] == 3.0
    assert abs(col.mean() - 1.0) < 5 * 2.0 / math.sqrt(500)
    assert abs(col.std(ddof=1) - 2.0) < 5 * 2.0 / math.sqrt(2 * 499)
    np.testing.assert_array_equal(llr.outputs, before["outputs"])
    np.testing.assert_array_equal(llr.ages, before["ages"])


def test_lose_input_merges_duplicates() -> None:
    llr = LLR(2, 2, k=1, capacity=10, scales=[1.0, 1.0], traces=True, input_names=("a", "b"))
    rows = [([0.0, 1.0], [1.0, 0.0]), ([0.0, 2.0], [3.0, 1.0]), ([1.0, 0.0], [5.0, 5.0])]
    rows.append(([0.0, 3.0], [5.0, 2.0]))
    for x, y in rows:
        llr.add(x, y, rule=Rule.NEW_KEY)
    llr.age(2.0)
    llr.reset_age([1])
    llr.age(1.0)  # ages 3, 1, 3, 3
    llr.set_traces([0], 0.25)
    llr.set_traces([3], 0.5)
    llr.remove_input("b")
    assert llr.input_names == ("a",) and len(llr) == 2
    np.testing.assert_array_equal(llr.inputs, [[0.0], [1.0]])
    np.testing.assert_allclose(llr.outputs, [[3.0, 1.0], [5.0, 5.0]])  # means of the group
    np.testing.assert_array_equal(llr.ages, [1.0, 3.0])  # most recent use of the group
    np.testing.assert_array_equal(llr.traces, [0.5, 0.0])  # largest trace of the group
    llr.update_by_traces(2.0)
    np.testing.assert_allclose(llr.outputs[:, 0], [4.0, 5.0])


def test_gain_and_lose_output() -> None:
    rng = np.random.default_rng(4)
    llr = _aged_traced(rng, 2, 1, 300)
    before = snapshot(llr)
    llr.add_output("a2", method="gauss", std=1 / 30, bounds=(-0.3, 0.3), rng=rng)
    assert llr.output_names == ("y0", "a2")
    col = llr.outputs[:, 1]
    assert abs(col.mean()) < 5 / 30 / math.sqrt(300)
    assert abs(col.std(ddof=1) - 1 / 30) < 5 / 30 / math.sqrt(2 * 299)
    np.testing.assert_array_equal(llr.output_bounds, [[-np.inf, np.inf], [-0.3, 0.3]])
    llr.add_output("c", method="zero", bounds=(0.5, 1.0), index=0)
    np.testing.assert_array_equal(llr.outputs[:, 0], 0.5)  # zero, clipped to the bounds
    assert llr.output_names == ("c", "y0", "a2")
    q = llr.query(rng.normal(size=2))
    assert q.value.shape == (3,) and q.jacobian.shape == (3, 2)
    llr.remove_output("c")
    llr.remove_output("a2")
    assert_same(before, snapshot(llr))


def test_clipped_gauss_output() -> None:
    rng = np.random.default_rng(5)
    llr = filled(rng, 1, 1, 200)
    llr.add_output("u", method="gauss", std=1.0, bounds=(-0.1, 0.1), rng=rng)
    assert llr.outputs[:, 1].min() >= -0.1 and llr.outputs[:, 1].max() <= 0.1


def test_order_change_product_and_square() -> None:
    """Derived terms make a quadratic function exactly representable; queries use base inputs."""
    rng = np.random.default_rng(6)
    llr = LLR(2, 1, k=12, capacity=200, scales=[1.0, 1.0], input_names=("u", "v"))

    def f(x: np.ndarray) -> float:
        return 1.5 * x[0] ** 2 - 2.0 * x[0] * x[1] + 0.5 * x[1] + 1.0

    for _ in range(80):
        x = rng.uniform(-1, 1, 2)
        llr.add(x, [f(x)], rule=Rule.NEW_KEY)
    before = snapshot(llr)
    llr.add_derived_input("u2", of=("u",), scale=1.0)
    llr.add_derived_input("uv", of=("u", "v"), scale=2.0)
    assert llr.feature_names == ("u", "v", "u2", "uv") and llr.n_inputs == 2
    assert llr.n_features == 4
    np.testing.assert_array_equal(llr.features[:, 2], llr.inputs[:, 0] ** 2)
    np.testing.assert_array_equal(llr.features[:, 3], llr.inputs[:, 0] * llr.inputs[:, 1])
    assert llr.effective_tolerance == pytest.approx(llr.tolerance * 2.0)
    xq = np.array([0.3, -0.4])
    q = llr.query(xq)
    grad = [3.0 * xq[0] - 2.0 * xq[1], -2.0 * xq[0] + 0.5]
    np.testing.assert_allclose(q.value, [f(xq)], atol=1e-9)
    np.testing.assert_allclose(q.jacobian, [grad], atol=1e-8)
    assert llr.add([0.123, 0.456], [0.0], rule=Rule.TOLERANCE)
    np.testing.assert_array_equal(llr.features[-1, 2:], [0.123**2, 0.123 * 0.456])
    llr.remove_derived_input("uv")
    llr.remove_derived_input("u2")
    assert llr.feature_names == ("u", "v")
    now = snapshot(llr)
    for key in ("inputs", "outputs", "keys"):
        np.testing.assert_array_equal(now[key][:-1], before[key])  # type: ignore[index]


def test_derived_cube_and_input_added_before_derived() -> None:
    llr = LLR(1, 1, k=3, capacity=20, scales=[1.0], input_names=("a",))
    for x in (-1.0, -0.5, 0.5, 1.0, 2.0):
        llr.add([x], [x**3], rule=Rule.NEW_KEY)
    llr.add_derived_input("a3", of=("a",), power=3, scale=8.0)
    np.testing.assert_array_equal(llr.features[:, 1], llr.inputs[:, 0] ** 3)
    llr.add_input("b", scale=1.0, method="zero")
    assert llr.feature_names == ("a", "b", "a3")
    q = llr.query([0.7, 0.0])
    np.testing.assert_allclose(q.value, [0.7**3], atol=1e-9)
    np.testing.assert_allclose(q.jacobian, [[3 * 0.7**2, 0.0]], atol=1e-8)


def _reject(llr: LLR, exc: type[Exception], match: str, call: object) -> None:
    before = snapshot(llr)
    with pytest.raises(exc, match=match):
        call()  # type: ignore[operator]
    assert_same(before, snapshot(llr))


def test_rejected_structural_changes_leave_memory_unchanged() -> None:
    rng = np.random.default_rng(7)
    llr = _aged_traced(rng, 2, 2, 30)
    llr.add_derived_input("s0sq", of=("s0",), scale=1.0)
    r = rng
    cases: list[tuple[type[Exception], str, object]] = [
        (ValueError, "'name' parameter of LLR.add_input", lambda: llr.add_input("s0", scale=1.0)),
        (ValueError, "'name'", lambda: llr.add_input("s0sq", scale=1.0, method="zero")),
        (ValueError, "'scale'", lambda: llr.add_input("n", scale=0.0, method="zero")),
        (ValueError, "'method'", lambda: llr.add_input("n", scale=1.0, method="copy")),
        (TypeError, "'rng'", lambda: llr.add_input("n", scale=1.0)),
        (ValueError, "'std'", lambda: llr.add_input("n", scale=1.0, std=0.0, rng=r)),
        (ValueError, "'n_clones'", lambda: llr.add_input("n", scale=1.0, n_clones=0, rng=r)),
        (ValueError, "'index'", lambda: llr.add_input("n", scale=1, method="zero", index=3)),
        (ValueError, "'index'", lambda: llr.add_input("n", scale=1, method="zero", index=-1)),
        (ValueError, "'name' parameter of LLR.remove_input", lambda: llr.remove_input("zz")),
        (ValueError, "remove_derived_input", lambda: llr.remove_input("s0sq")),
        (ValueError, "derived inputs", lambda: llr.remove_input("s0")),
        (ValueError, "'name' parameter of LLR.add_output", lambda: llr.add_output("y0")),
        (ValueError, "'bounds'", lambda: llr.add_output("n", bounds=(1.0, 0.0))),
        (TypeError, "'rng'", lambda: llr.add_output("n", method="gauss")),
        (ValueError, "'name' parameter of LLR.remove_output", lambda: llr.remove_output("s0")),
        (ValueError, "'of'", lambda: llr.add_derived_input("d", of=("s0", "zz"), scale=1.0)),
        (TypeError, "'of'", lambda: llr.add_derived_input("d", of="s0", scale=1.0)),
        (ValueError, "'power'", lambda: llr.add_derived_input("d", of=("s0",), scale=1, power=1)),
        (ValueError, "'name'", lambda: llr.add_derived_input("s1", of=("s0",), scale=1.0)),
        (ValueError, "'name'", lambda: llr.remove_derived_input("s1")),
    ]
    for exc, match, call in cases:
        _reject(llr, exc, match, call)


def test_cannot_remove_last_input_or_output() -> None:
    llr = filled(np.random.default_rng(8), 1, 1, 5)
    _reject(llr, ValueError, "more than one input", lambda: llr.remove_input("x0"))
    _reject(llr, ValueError, "more than one output", lambda: llr.remove_output("y0"))
