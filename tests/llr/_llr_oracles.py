"""Independent oracles for the LLR tests: numpy/scipy versions of the paper's formulas."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from flexhdp.llr import LLR, Rule


def pinv_fit(x_nb: np.ndarray, y_nb: np.ndarray, ridge: float = 0.0) -> np.ndarray:
    """[P] eq. 10 literally: beta = Y X^T pinv(X X^T) (or inv(X X^T + ridge I))."""
    a = np.vstack([x_nb.T, np.ones(x_nb.shape[0])])
    g = a @ a.T
    inv = np.linalg.inv(g + ridge * np.eye(g.shape[0])) if ridge > 0 else np.linalg.pinv(g)
    return y_nb.T @ a.T @ inv


def reference_query(
    x_all: np.ndarray, y_all: np.ndarray, scales: np.ndarray, xq: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """kNN with a KD-tree on the keys, then the pinv fit; returns value, jacobian, idx, dist."""
    keys = x_all / scales
    tree = cKDTree(keys)
    dist, idx = tree.query(xq / scales, k=k)
    idx = np.atleast_1d(idx)
    dist = np.atleast_1d(dist)
    beta = pinv_fit(x_all[idx], y_all[idx])
    value = beta @ np.append(xq, 1.0)
    return value, beta[:, :-1], idx, dist


def snapshot(llr: LLR) -> dict[str, object]:
    """Everything observable about a memory, copied."""
    return {
        "len": len(llr),
        "inputs": llr.inputs.copy(),
        "features": llr.features.copy(),
        "keys": llr.keys.copy(),
        "outputs": llr.outputs.copy(),
        "ages": llr.ages.copy(),
        "traces": llr.traces.copy(),
        "input_names": llr.input_names,
        "feature_names": llr.feature_names,
        "output_names": llr.output_names,
        "scales": llr.feature_scales,
        "bounds": llr.output_bounds,
        "k": llr.k,
        "capacity": llr.capacity,
        "tolerance": llr.tolerance,
        "eps": llr.effective_tolerance,
    }


def assert_same(a: dict[str, object], b: dict[str, object]) -> None:
    """Two snapshots are identical (arrays bit for bit)."""
    assert a.keys() == b.keys()
    for key in a:
        va, vb = a[key], b[key]
        if isinstance(va, np.ndarray) or isinstance(vb, np.ndarray):
            assert va is not None and vb is not None, key
            np.testing.assert_array_equal(va, vb, err_msg=key)
        else:
            assert va == vb, key


def filled(
    rng: np.random.Generator,
    n_in: int,
    n_out: int,
    n: int,
    *,
    k: int = 5,
    capacity: int | None = None,
    traces: bool = True,
    **kwargs: object,
) -> LLR:
    """An LLR holding ``n`` random samples (distinct keys with probability 1)."""
    llr = LLR(
        n_in,
        n_out,
        k=k,
        capacity=capacity if capacity is not None else max(n, k),
        scales=rng.uniform(0.5, 2.0, n_in),
        traces=traces,
        **kwargs,  # type: ignore[arg-type]
    )
    for _ in range(n):
        assert llr.add(rng.normal(size=n_in), rng.normal(size=n_out), rule=Rule.NEW_KEY)
    return llr
