"""The ``index`` switch of the LLR changes the speed, never a result.

An LLR that always searches its k-d tree (``index="kdtree"``), one that uses it above a
(lowered) crossover (``"auto"``) and the brute-force oracle (``"brute"``) go through the same
random sequence of insertions, queries, age resets, purges, clears, settings and structural
changes; every query's neighbours, distances, value and Jacobian, and every stored sample, must
be the same bits. The buffer limit and the crossover are lowered so that small memories go
through every state of the index: no tree, a tree with a buffer, rebuilds on insertion, after a
purge and after a structural change.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from _llr_oracles import assert_same, snapshot
from hypothesis import given, settings
from hypothesis import strategies as st

import flexhdp.llr.search_index as search_index
from flexhdp.llr import LLR, Rule

MODES = ("brute", "kdtree", "auto")
OPS = (
    "add",
    "add_reuse",
    "insert",
    "batch",
    "query",
    "neighbours",
    "reset_age",
    "purge",
    "clear",
    "k",
    "add_input",
    "remove_input",
    "add_output",
    "remove_output",
    "add_derived",
    "remove_derived",
)


def _x(rng: np.random.Generator, n_in: int) -> np.ndarray:
    # half the points on a coarse grid, so that equal distances (ties) and duplicates occur
    x = rng.normal(size=n_in) * 2.0
    return np.round(x) if rng.random() < 0.5 else x


def _same_query(llrs: list[LLR], x: np.ndarray) -> None:
    qs = [llr.query(x) for llr in llrs]
    for q in qs[1:]:
        for a, b in zip(qs[0], q, strict=True):
            np.testing.assert_array_equal(a, b)
    nbs = [llr.neighbours(x) for llr in llrs]
    for nb in nbs[1:]:
        np.testing.assert_array_equal(nbs[0][0], nb[0])
        np.testing.assert_array_equal(nbs[0][1], nb[1])


def _add(op: str, llr: LLR, rng: np.random.Generator, n_in: int) -> None:
    x, y = _x(rng, n_in), rng.normal(size=llr.n_outputs)
    q = llr.query(x) if op == "add_reuse" else None
    llr.add(x, y, q, rule=Rule.NEW_KEY if op == "insert" else Rule.TOLERANCE)


def _batch(llr: LLR, rng: np.random.Generator, n_in: int) -> None:
    for _ in range(int(rng.integers(20, 120))):
        llr.add(_x(rng, n_in), rng.normal(size=llr.n_outputs), rule=Rule.NEW_KEY)


def _reset_age(llr: LLR, rng: np.random.Generator, n_in: int) -> None:
    llr.age(float(rng.uniform(0.0, 2.0)))
    llr.reset_age(llr.query(_x(rng, n_in)).indices)


def _clear(llr: LLR, rng: np.random.Generator) -> None:
    if rng.random() < 0.3:
        llr.clear()


def _add_input(llr: LLR, rng: np.random.Generator, n_in: int, name: str) -> None:
    if n_in < 4:
        method = ("zero", "gauss", "clone")[int(rng.integers(3))]
        llr.add_input(
            f"in{name}", scale=float(rng.uniform(0.5, 2.0)), method=method,
            std=0.3, n_clones=2, rng=rng,
        )  # fmt: skip


def _remove_input(llr: LLR, rng: np.random.Generator, n_in: int, base: list[str]) -> None:
    if len(base) > 1 and n_in > 1:
        llr.remove_input(base[int(rng.integers(len(base)))])


def _add_output(llr: LLR, rng: np.random.Generator, name: str) -> None:
    if llr.n_outputs < 3:
        llr.add_output(f"out{name}", method="gauss", rng=rng)


def _remove_output(llr: LLR, rng: np.random.Generator) -> None:
    if llr.n_outputs > 1:
        llr.remove_output(llr.output_names[int(rng.integers(llr.n_outputs))])


def _add_derived(llr: LLR, rng: np.random.Generator, n_in: int, name: str) -> None:
    if len(llr.derived_names) < 2:
        of = tuple(llr.input_names[int(i)] for i in rng.integers(n_in, size=2))
        llr.add_derived_input(f"d{name}", of=of, scale=float(rng.uniform(1.0, 3.0)))


def _remove_derived(llr: LLR) -> None:
    if llr.derived_names:
        llr.remove_derived_input(llr.derived_names[0])


#: Each operation on one LLR, given (op, llr, rng, n_in, base inputs, name suffix).
_OPS: dict[str, Callable[[str, LLR, np.random.Generator, int, list[str], str], None]] = {
    "add": lambda op, llr, rng, n_in, base, name: _add(op, llr, rng, n_in),
    "add_reuse": lambda op, llr, rng, n_in, base, name: _add(op, llr, rng, n_in),
    "insert": lambda op, llr, rng, n_in, base, name: _add(op, llr, rng, n_in),
    "batch": lambda op, llr, rng, n_in, base, name: _batch(llr, rng, n_in),
    # every step ends with a compared query
    "query": lambda op, llr, rng, n_in, base, name: None,
    "neighbours": lambda op, llr, rng, n_in, base, name: llr.neighbours(_x(rng, n_in)),
    "reset_age": lambda op, llr, rng, n_in, base, name: _reset_age(llr, rng, n_in),
    "purge": lambda op, llr, rng, n_in, base, name: llr.purge(
        rng, max_age=float(rng.uniform(0.5, 5.0))
    ),
    "clear": lambda op, llr, rng, n_in, base, name: _clear(llr, rng),
    "k": lambda op, llr, rng, n_in, base, name: setattr(
        llr, "k", int(rng.integers(1, llr.capacity + 1))
    ),
    "add_input": lambda op, llr, rng, n_in, base, name: _add_input(llr, rng, n_in, name),
    "remove_input": lambda op, llr, rng, n_in, base, name: _remove_input(llr, rng, n_in, base),
    "add_output": lambda op, llr, rng, n_in, base, name: _add_output(llr, rng, name),
    "remove_output": lambda op, llr, rng, n_in, base, name: _remove_output(llr, rng),
    "add_derived": lambda op, llr, rng, n_in, base, name: _add_derived(llr, rng, n_in, name),
    "remove_derived": lambda op, llr, rng, n_in, base, name: _remove_derived(llr),
}


def _apply(op: str, llrs: list[LLR], seed: int, names: list[int]) -> None:
    """One operation, the same on every LLR (each gets its own rng of the same seed)."""
    ref = llrs[0]
    n_in = ref.n_inputs
    base = [n for n in ref.input_names if not any(n in d for d in _derived_of(ref))]
    for llr in llrs:
        _OPS[op](op, llr, np.random.default_rng(seed), n_in, base, str(names[0]))
    names[0] += 1


def _derived_of(llr: LLR) -> list[tuple[str, ...]]:
    return [d.of for d in llr._variables.derived]


@settings(max_examples=100, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_in=st.integers(1, 3),
    k=st.integers(1, 12),
    n0=st.integers(0, 150),
    ops=st.lists(st.tuples(st.sampled_from(OPS), st.integers(0, 2**32 - 1)), max_size=25),
)
def test_kdtree_and_auto_equal_brute_force(
    seed: int, n_in: int, k: int, n0: int, ops: list[tuple[str, int]]
) -> None:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(search_index, "BUFFER_MIN", 8)
        mp.setattr(search_index, "CROSSOVER_BASE", 10.0)
        rng = np.random.default_rng(seed)
        scales = rng.uniform(0.5, 2.0, n_in)
        tol = float(rng.uniform(0.0, 0.3))
        llrs = [
            LLR(n_in, 2, k=k, capacity=max(k, 60), scales=scales, tolerance=tol, traces=True,
                index=mode)
            for mode in MODES
        ]  # fmt: skip
        for _ in range(n0):
            x, y = _x(rng, n_in), rng.normal(size=2)
            for llr in llrs:
                llr.add(x, y, rule=Rule.NEW_KEY)
        names = [0]
        for op, op_seed in ops:
            _apply(op, llrs, op_seed, names)
            for llr in llrs[1:]:
                assert_same(snapshot(llrs[0]), snapshot(llr))
            _same_query(llrs, _x(np.random.default_rng(op_seed + 1), llrs[0].n_inputs))
        n_tree = llrs[1]._mem.n_tree
        assert 0 <= len(llrs[1]) - n_tree <= search_index.buffer_limit(n_tree)


def test_index_choice_is_checked_and_reported() -> None:
    llr = LLR(2, 1, k=3, capacity=10, scales=[1.0, 1.0], index="kdtree")
    assert llr.index == "kdtree"
    assert LLR(2, 1, k=3, capacity=10, scales=[1.0, 1.0]).index == "auto"
    with pytest.raises(ValueError, match="'index' parameter of LLR"):
        LLR(2, 1, k=3, capacity=10, scales=[1.0, 1.0], index="tree")


def test_index_states() -> None:
    """Where the memory keeps a tree: above the crossover (auto), always (kdtree), never."""
    rng = np.random.default_rng(0)
    llrs = {m: LLR(2, 1, k=5, capacity=5000, scales=[1.0, 1.0], index=m) for m in MODES}
    cross = search_index.crossover(2)
    for i in range(cross + 600):
        x = rng.normal(size=2)
        for llr in llrs.values():
            llr.add(x, [0.0], rule=Rule.NEW_KEY)
        mems = {m: llr._mem for m, llr in llrs.items()}
        assert mems["brute"].n_tree == 0
        assert (mems["auto"].n_tree > 0) == (i + 1 >= cross)
        buffered = mems["kdtree"].count - mems["kdtree"].n_tree
        assert 0 <= buffered <= search_index.buffer_limit(mems["kdtree"].n_tree)
    llrs["auto"].purge(rng)  # nothing to purge: the tree stays
    assert llrs["auto"]._mem.n_tree > 0
    llrs["auto"].capacity = cross - 1
    llrs["auto"].purge(rng)  # below the crossover: brute force again
    assert llrs["auto"]._mem.n_tree == 0
    llrs["kdtree"].clear()
    assert llrs["kdtree"]._mem.n_tree == 0 and len(llrs["kdtree"]) == 0
