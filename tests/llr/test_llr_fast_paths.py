"""The per-step fast paths of the LLR give the checked paths' results, bit for bit.

An agent calls ``query_unchecked(x, reset_age=True)``, ``add_unchecked`` and ``insert_unchecked``
with arrays right by construction, and ``age``, ``decay_traces`` and ``set_traces`` with plain
floats, which skip the conversions. Each is run here against the checked calls on a twin memory
(same samples, same calls otherwise), comparing every stored array; the checked API still raises.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.llr import LLR, LLRQuery, Rule


def _twins(traces: bool = True, n: int = 400) -> tuple[LLR, LLR]:
    rng = np.random.default_rng(3)
    pair = []
    for _ in range(2):
        llr = LLR(
            3,
            2,
            k=7,
            capacity=n,
            scales=[1.0, 2.0, 0.5],
            tolerance=0.01,
            output_bounds=[[-1.0, 1.0], [-np.inf, np.inf]],
            traces=traces,
        )
        pair.append(llr)
    for _ in range(n):
        x, y = rng.normal(size=3), rng.normal(size=2)
        for llr in pair:
            llr.add(x, y, rule=Rule.TOLERANCE)
    return pair[0], pair[1]


def _same_state(a: LLR, b: LLR) -> None:
    assert len(a) == len(b)
    for name in ("features", "keys", "outputs", "ages", "traces"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def _same_query(qa: LLRQuery, qb: LLRQuery) -> None:
    for fa, fb in zip(qa, qb, strict=True):
        np.testing.assert_array_equal(fa, fb)


def test_query_with_reset_is_query_then_reset_age() -> None:
    fast, checked = _twins()
    fast.age(1.5)
    checked.age(1.5)
    rng = np.random.default_rng(4)
    for _ in range(50):
        x = rng.normal(size=3)
        qf = fast.query_unchecked(x, True)
        qc = checked.query(x)
        checked.reset_age(qc.indices)
        _same_query(qf, qc)
        _same_state(fast, checked)
        fast.age(0.02)
        checked.age(0.02)
    # without the flag no age changes
    ages = fast.ages.copy()
    fast.query_unchecked(rng.normal(size=3))
    np.testing.assert_array_equal(fast.ages, ages)


@pytest.mark.parametrize("rule", [Rule.TOLERANCE, Rule.NEW_KEY])
def test_unchecked_insertion_is_the_checked_one(rule: Rule) -> None:
    fast, checked = _twins(n=60)
    rng = np.random.default_rng(5)
    for i in range(300):
        # every third sample repeats a stored input: the duplicate rule rejects it
        x = fast.inputs[i % len(fast)].copy() if i % 3 == 0 else rng.normal(size=3) * 0.3
        y = rng.normal(size=2) * 2.0
        qf, qc = fast.query_unchecked(x), checked.query(x)
        got = fast.add(x, y, qf, rule=rule, validate=False)
        want = checked.add(x, y, query=qc, rule=rule)
        assert got == want
        _same_state(fast, checked)


def test_unchecked_insertion_still_rejects_bad_input() -> None:
    llr, _ = _twins(n=30)
    x = np.array([0.1, 0.2, 0.3])
    q = llr.query(x)
    with pytest.raises(ValueError, match=r"'query' parameter of LLR\.add"):
        llr.add(
            x + 1.0, np.zeros(2), q, rule=Rule.TOLERANCE, validate=False
        )  # the query of another input
    with pytest.raises(ValueError, match=r"'y' parameter of LLR\.add"):
        llr.add(x, np.array([np.nan, 0.0]), q, rule=Rule.NEW_KEY, validate=False)
    with pytest.raises(ValueError, match=r"'x' parameter of LLR\.add"):
        llr.add(
            np.array([0.1, 0.2]), np.zeros(2), q, rule=Rule.TOLERANCE, validate=False
        )  # a wrong shape: checked path
    with pytest.raises(ValueError, match=r"'y' parameter of LLR\.add"):
        llr.add(x, np.zeros(3), q, rule=Rule.TOLERANCE, validate=False)
    assert len(llr) == 30


def test_float_fast_paths_keep_the_checks() -> None:
    fast, checked = _twins()
    idx = fast.query([0.0, 0.0, 0.0]).indices
    fast.set_traces(idx, 1.0)
    checked.set_traces(list(idx), np.float64(1.0))
    fast.decay_traces(0.9)
    checked.decay_traces(np.float64(0.9))
    fast.age(0.02)
    checked.age(np.float64(0.02))
    fast.update(idx, np.array([0.1, -0.2]))
    checked.update(list(idx), [0.1, -0.2])
    _same_state(fast, checked)
    for bad in (np.nan, np.inf, -1.0, True):
        with pytest.raises((ValueError, TypeError), match=r"'dt' parameter of LLR\.age"):
            fast.age(bad)
        with pytest.raises((ValueError, TypeError), match=r"'factor' parameter of LLR\.decay"):
            fast.decay_traces(bad)
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match=r"'value' parameter of LLR\.set_traces"):
            fast.set_traces(idx, bad)
    strided = np.array([0.1, 0.0, -0.2])[::2]  # not contiguous: converted, same result
    fast.update(idx, strided)
    checked.update(idx, [0.1, -0.2])
    _same_state(fast, checked)
    with pytest.raises(ValueError, match=r"'delta' parameter of LLR\.update"):
        fast.update(idx, np.zeros(3))
