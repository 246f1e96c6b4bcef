"""Bad input: a clear error naming the parameter and the value; the memory is unchanged."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from _llr_oracles import assert_same, filled, snapshot

from flexhdp.llr import LLR, Rule

GOOD: dict[str, Any] = {"k": 3, "capacity": 10, "scales": [1.0, 2.0]}


@pytest.mark.parametrize(
    ("change", "exc", "message"),
    [
        ({"k": 0}, ValueError, "The 'k' parameter of LLR must be an int >= 1. Got 0 instead."),
        ({"k": 2.5}, TypeError, "'k' parameter of LLR must be an int >= 1. Got 2.5"),
        ({"k": True}, TypeError, "'k' parameter"),
        ({"capacity": 2}, ValueError, "'capacity' parameter of LLR must be an int >= k = 3"),
        (
            {"scales": [1.0, 0.0]},
            ValueError,
            r"'scales' parameter of LLR must be a real array of shape \(2,\) with entries > 0",
        ),
        ({"scales": [1.0, -1.0]}, ValueError, "entries > 0"),
        ({"scales": [1.0, np.nan]}, ValueError, "'scales'.*finite"),
        ({"scales": [1.0]}, ValueError, r"'scales'.*shape \(2,\). Got shape \(1,\) instead"),
        ({"tolerance": -1.0}, ValueError, "'tolerance' parameter of LLR must be a finite real"),
        ({"tolerance": np.inf}, ValueError, "'tolerance'"),
        ({"ridge": -1e-6}, ValueError, "'ridge'"),
        ({"fewer_than_k": "random"}, ValueError, "'fewer_than_k'.*one of"),
        ({"output_bounds": [[1.0, 0.0]]}, ValueError, "'output_bounds'.*low <= high"),
        ({"output_bounds": [1.0, 0.0]}, ValueError, "'output_bounds'.*shape"),
        ({"output_bounds": [[np.nan, 0.0]]}, ValueError, "'output_bounds'"),
        ({"input_names": ["a", "a"]}, ValueError, "'input_names'"),
        ({"input_names": "ab"}, TypeError, "'input_names'"),
        ({"output_names": ["a", "b"]}, ValueError, "'output_names'"),
        ({"traces": 1}, TypeError, "'traces'"),
    ],
)
def test_constructor_rejects(change: dict[str, Any], exc: type[Exception], message: str) -> None:
    with pytest.raises(exc, match=message):
        LLR(2, 1, **{**GOOD, **change})


@pytest.mark.parametrize(("n_in", "n_out"), [(0, 1), (1, 0)])
def test_constructor_rejects_sizes(n_in: int, n_out: int) -> None:
    with pytest.raises(ValueError, match="'n_"):
        LLR(n_in, n_out, k=1, capacity=1, scales=np.ones(max(n_in, 1)))


def test_bounds_infinite_allowed() -> None:
    llr = LLR(2, 2, **GOOD, output_bounds=[[-np.inf, 0.0], [-1.0, np.inf]])
    np.testing.assert_array_equal(llr.output_bounds, [[-np.inf, 0.0], [-1.0, np.inf]])
    assert LLR(2, 1, **GOOD).output_bounds is None


def test_settable_parameters_validated() -> None:
    llr = LLR(2, 1, **GOOD)
    with pytest.raises(ValueError, match="'k' parameter of LLR must be an int in"):
        llr.k = 11
    with pytest.raises(ValueError, match="'capacity' parameter of LLR must be an int >= k = 3"):
        llr.capacity = 2
    with pytest.raises(ValueError, match="'tolerance'"):
        llr.tolerance = -0.1
    llr.k, llr.capacity, llr.tolerance = 5, 8, 0.2
    assert (llr.k, llr.capacity, llr.tolerance) == (5, 8, 0.2)


def _method_cases(llr: LLR) -> list[tuple[type[Exception], str, Any]]:
    n = len(llr)
    return [
        (
            ValueError,
            r"'x' parameter of LLR.query must be an array of shape \(2,\)",
            lambda: llr.query([1.0]),
        ),
        (ValueError, "'x' parameter of LLR.query must be finite", lambda: llr.query([np.nan, 0])),
        (ValueError, "'x' parameter of LLR.query", lambda: llr.query([[0.0, 0.0]])),
        (
            ValueError,
            "'x' parameter of LLR.add must be finite",
            lambda: llr.add([np.inf, 0], [0], rule=Rule.TOLERANCE),
        ),
        (
            ValueError,
            "'y' parameter of LLR.add must be finite",
            lambda: llr.add([9, 9], [np.nan], rule=Rule.TOLERANCE),
        ),
        (
            ValueError,
            "'y' parameter of LLR.add",
            lambda: llr.add([9, 9], [1.0, 2.0], rule=Rule.NEW_KEY),
        ),
        (
            TypeError,
            "'query' parameter of LLR.add",
            lambda: llr.add([9, 9], [1.0], (1, 2), rule=Rule.TOLERANCE),
        ),
        (
            ValueError,
            "'x' parameter of LLR.add",
            lambda: llr.add([9, 9, 9], [1.0], rule=Rule.NEW_KEY),
        ),
        (ValueError, "'indices' parameter of LLR.update", lambda: llr.update([n], [1.0])),
        (ValueError, "'indices'", lambda: llr.update([0, -1], [1.0])),
        (TypeError, "'indices'", lambda: llr.update([0.5], [1.0])),
        (ValueError, "'delta' parameter of LLR.update", lambda: llr.update([0, 1], [[1.0]])),
        (ValueError, "'delta'", lambda: llr.update([0], [np.nan])),
        (ValueError, "'indices' parameter of LLR.reset_age", lambda: llr.reset_age([n + 3])),
        (ValueError, "'indices' parameter of LLR.set_traces", lambda: llr.set_traces([n])),
        (ValueError, "'value'", lambda: llr.set_traces([0], np.nan)),
        (ValueError, "'factor'", lambda: llr.decay_traces(-0.5)),
        (ValueError, "'step'", lambda: llr.update_by_traces([1.0, 2.0])),
        (ValueError, "'step'", lambda: llr.update_by_traces(np.nan)),
        (ValueError, "'dt' parameter of LLR.age", lambda: llr.age(-0.02)),
        (ValueError, "'dt'", lambda: llr.age(np.nan)),
        (TypeError, "'rng' parameter of LLR.purge", lambda: llr.purge(np.random.RandomState(0))),
        (TypeError, "'rng'", lambda: llr.purge(0)),
        (ValueError, "'max_age'", lambda: llr.purge(np.random.default_rng(0), max_age=np.nan)),
    ]


def test_methods_reject_bad_input_and_leave_memory_unchanged() -> None:
    llr = filled(np.random.default_rng(0), 2, 1, 8, k=3)
    llr.set_traces([1, 2], 0.5)
    llr.age(1.0)
    for exc, match, call in _method_cases(llr):
        before = snapshot(llr)
        with pytest.raises(exc, match=match):
            call()
        assert_same(before, snapshot(llr))


def _array_cases(llr: LLR) -> list[tuple[type[Exception], str, Any]]:
    # the argument types of a training step (C-contiguous float64 / int64 arrays, numpy
    # scalars), which take the shortest validation path
    n = len(llr)
    idx = np.array([0, 1], dtype=np.int64)
    f64 = np.float64
    return [
        (
            ValueError,
            "'x' parameter of LLR.query must be finite",
            lambda: llr.query(np.array([np.nan, 0.0])),
        ),
        (
            ValueError,
            r"'x' parameter of LLR.query must be an array of shape \(2,\)",
            lambda: llr.query(np.zeros(3)),
        ),
        (
            ValueError,
            "'y' parameter of LLR.add must be finite",
            lambda: llr.add(np.array([9.0, 9.0]), np.array([np.inf]), rule=Rule.TOLERANCE),
        ),
        (
            ValueError,
            "'y' parameter of LLR.add must be an array",
            lambda: llr.add(np.array([9.0, 9.0]), np.zeros(2), rule=Rule.TOLERANCE),
        ),
        (
            ValueError,
            "'indices' parameter of LLR.update",
            lambda: llr.update(np.array([0, n], dtype=np.int64), np.ones(1)),
        ),
        # a non-finite delta is reported before a bad index
        (
            ValueError,
            "'delta' parameter of LLR.update must be finite",
            lambda: llr.update(np.array([n], dtype=np.int64), np.array([np.nan])),
        ),
        (ValueError, "'delta'", lambda: llr.update(idx, np.array([[1.0], [np.inf]]))),
        (
            ValueError,
            "'indices' parameter of LLR.reset_age",
            lambda: llr.reset_age(np.array([-1], dtype=np.int64)),
        ),
        (
            ValueError,
            "'indices' parameter of LLR.set_traces",
            lambda: llr.set_traces(np.array([n], dtype=np.int64), 1.0),
        ),
        (ValueError, "'value'", lambda: llr.set_traces(idx, f64(np.inf))),
        (TypeError, "'value'", lambda: llr.set_traces(idx, True)),
        (ValueError, "'factor'", lambda: llr.decay_traces(f64(np.nan))),
        (
            ValueError,
            "'step' parameter of LLR.update_by_traces",
            lambda: llr.update_by_traces(f64(np.nan)),
        ),
        (ValueError, "'step'", lambda: llr.update_by_traces(np.inf)),
        (ValueError, "'step'", lambda: llr.update_by_traces(np.array([np.nan]))),
        (ValueError, "'dt' parameter of LLR.age", lambda: llr.age(f64(-1.0))),
        (ValueError, "'dt'", lambda: llr.age(np.inf)),
        (TypeError, "'dt'", lambda: llr.age(True)),
    ]


def test_step_argument_types_rejected_and_memory_unchanged() -> None:
    llr = filled(np.random.default_rng(1), 2, 1, 8, k=3)
    llr.set_traces([1, 2], 0.5)
    llr.age(1.0)
    for exc, match, call in _array_cases(llr):
        before = snapshot(llr)
        with pytest.raises(exc, match=match):
            call()
        assert_same(before, snapshot(llr))


def test_scalar_and_vector_steps_agree_bit_for_bit() -> None:
    bounds = [[-0.5, 0.5], [-np.inf, np.inf], [0.0, 2.0]]
    a = filled(np.random.default_rng(2), 2, 3, 12, k=3, output_bounds=bounds)
    b = filled(np.random.default_rng(2), 2, 3, 12, k=3, output_bounds=bounds)
    for llr in (a, b):
        llr.set_traces(np.array([0, 3, 5], dtype=np.int64), 1.0)
        llr.decay_traces(0.37)
        llr.set_traces([7], 0.9)
    before = a.outputs.copy()
    step = np.float64(0.1234567)
    a.update_by_traces(step)
    b.update_by_traces(np.full(3, step))
    np.testing.assert_array_equal(a.outputs, b.outputs)
    changed = np.flatnonzero((a.outputs != before).any(axis=1))
    assert set(changed.tolist()) <= {0, 3, 5, 7} and changed.size >= 3
