"""Structural changes of an LLR memory as pure maps over sample arrays ([P] Section IV).

[P] Sec. IV lists five changes of a flexible function approximator: gain an input, gain an output,
lose an input, lose an output, and change the order (add or remove a higher-order term). For an LLR
each is a map of the stored samples between spaces of different dimension; these functions compute
that map and nothing else (the :class:`~flexhdp.llr.LLR` validates and applies them).

Arrays: ``x`` (N, n_features) physical inputs, ``y`` (N, n_outputs), ``ages`` (N,) [s],
``traces`` (N,).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "derived_column",
    "gain_input",
    "gain_output",
    "lose_column",
    "merge_duplicate_keys",
]


def _new_column(
    n: int, method: str, mean: float, std: float, rng: np.random.Generator | None
) -> np.ndarray:
    """The values of a new variable for ``n`` samples: zeros, or ``N(mean, std^2)`` draws."""
    if method == "zero":
        return np.zeros(n)
    assert rng is not None
    return np.asarray(rng.normal(mean, std, size=n), dtype=np.float64)


def gain_input(
    x: np.ndarray,
    y: np.ndarray,
    ages: np.ndarray,
    traces: np.ndarray,
    *,
    method: str,
    mean: float,
    std: float,
    n_clones: int,
    rng: np.random.Generator | None,
    index: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Map samples from R^n to R^(n+1) ([P] Sec. IV, Fig. 4).

    Parameters
    ----------
    x, y, ages, traces : ndarray
        The stored samples (shapes in the module docstring).
    method : {"zero", "gauss", "clone"}
        ``"zero"``: every sample lies on the zero subspace, ``x_new = 0``.
        ``"gauss"``: ``x_new ~ N(mean, std^2)`` drawn per sample.
        ``"clone"``: each sample becomes ``n_clones`` copies (sample-major order: the copies of
        sample 0, then those of sample 1, ...) that keep key, outputs, age and trace; each copy
        draws its own ``x_new ~ N(mean, std^2)`` (clone first, then draw, as the reference code).
    mean, std : float
        Parameters of the Gaussian, in the new input's physical unit.
    n_clones : int
        Copies per sample (``"clone"`` only).
    rng : numpy.random.Generator or None
        Source of the draws (unused by ``"zero"``).
    index : int
        Column position of the new input.

    Returns
    -------
    x, y, ages, traces : ndarray
        The mapped samples; ``x`` has ``n_features + 1`` columns.
    """
    if method == "clone":
        x = np.repeat(x, n_clones, axis=0)
        y = np.repeat(y, n_clones, axis=0)
        ages = np.repeat(ages, n_clones)
        traces = np.repeat(traces, n_clones)
    col = _new_column(x.shape[0], method, mean, std, rng)
    return np.insert(x, index, col, axis=1), y.copy(), ages.copy(), traces.copy()


def gain_output(
    y: np.ndarray,
    *,
    method: str,
    mean: float,
    std: float,
    low: float,
    high: float,
    rng: np.random.Generator | None,
    index: int,
) -> np.ndarray:
    """Add an output column: zeros or ``N(mean, std^2)`` draws, clipped to ``[low, high]``.

    Returns
    -------
    ndarray, shape (N, n_outputs + 1)
    """
    col = _new_column(y.shape[0], method, mean, std, rng)
    return np.insert(y, index, np.clip(col, low, high), axis=1)


def lose_column(a: np.ndarray, index: int) -> np.ndarray:
    """Drop column ``index`` of a 2-D array (projection onto the remaining variables)."""
    return np.delete(a, index, axis=1)


def derived_column(x_base: np.ndarray, i: int, j: int, power: int) -> np.ndarray:
    """Higher-order term of existing inputs.

    ``x[:, i] * x[:, j]`` if ``j >= 0``, else ``x[:, i] ** power``.

    Computed exactly as the query computes it, so stored and queried features agree bit for bit.
    """
    if j >= 0:
        return x_base[:, i] * x_base[:, j]
    return x_base[:, i] ** power


def merge_duplicate_keys(
    x: np.ndarray,
    keys: np.ndarray,
    y: np.ndarray,
    ages: np.ndarray,
    traces: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Merge samples whose keys are identical (after an input was projected out).

    Each group of equal keys becomes one sample at the position of its first member, with the
    first member's input, the mean of the group's outputs, the group's minimum age (the most
    recently used member) and its maximum trace. The mean is ``y_0 + sum(y_i - y_0) / c``, so a
    group of identical outputs (clones) keeps them bit for bit.

    Parameters
    ----------
    x : ndarray, shape (N, n)
    keys : ndarray, shape (N, n)
        ``x / scales``; equality is decided on the keys, as for the duplicate rule of insertion.
    y, ages, traces : ndarray
        Shapes (N, m), (N,), (N,).

    Returns
    -------
    x, y, ages, traces : ndarray
        With N' <= N rows, in the order of first occurrence.
    """
    n = x.shape[0]
    if n == 0:
        return x.copy(), y.copy(), ages.copy(), traces.copy()
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    if first.shape[0] == n:
        return x.copy(), y.copy(), ages.copy(), traces.copy()
    # renumber groups by first occurrence so the surviving samples keep their relative order
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.shape[0])
    group = rank[inverse]
    first = first[order]
    g = first.shape[0]
    counts = np.bincount(group, minlength=g).astype(np.float64)
    y0 = y[first]
    dev = np.zeros_like(y0)
    np.add.at(dev, group, y - y0[group])
    y_new = y0 + dev / counts[:, None]
    age_new = np.full(g, np.inf)
    np.minimum.at(age_new, group, ages)
    tr_new = np.full(g, -np.inf)
    np.maximum.at(tr_new, group, traces)
    return x[first].copy(), y_new, age_new, tr_new
