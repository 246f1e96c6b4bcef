"""Numba kernels of the per-step bookkeeping of an LLR memory ([P] Sec. III.B, III.D, eq. 12-13).

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

Every MLAC step updates the outputs of the neighbours of a query (eq. 12) or of every sample by
its eligibility trace (eq. 13), resets the ages of the neighbours, ages every sample and sets and
decays traces. Each is one small loop over the samples concerned. The traces are kept with a list
of the samples whose trace is live, so the decay and the trace update touch those only. A kernel
checks its arguments (finite increments, indices in range) before it changes anything, and says
so in its return value: a bool, a count, or one of the status codes below.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)

__all__ = [
    "BAD_DELTA",
    "BAD_INDEX",
    "UPDATED",
    "add_rows_clip",
    "add_scalar",
    "decay_live",
    "reset_ages",
    "set_live",
    "update_live",
]

# Status codes of add_rows_clip (an output update).
#: Every listed output was updated.
UPDATED = 1
#: An index is out of range (nothing changed).
BAD_INDEX = 0
#: The increment holds a non-finite value (nothing changed).
BAD_DELTA = -1


@numba.njit(cache=True)
def add_rows_clip(
    y: np.ndarray, count: int, idx: np.ndarray, delta: np.ndarray, bounds: np.ndarray
) -> int:
    """``y[idx[r]] += delta[r]`` (delta (len, m), or (1, m) broadcast), then clip to ``bounds``
    (shape (2, m), low then high).

    Returns ``UPDATED``, or, changing nothing, ``BAD_DELTA`` if ``delta`` is not finite and
    ``BAD_INDEX`` if an index is out of range (checked in that order, before anything changes). A
    repeated index gets every one of its increments.
    """
    n = idx.shape[0]
    m = y.shape[1]
    for r in range(delta.shape[0]):
        for j in range(m):
            if not np.isfinite(delta[r, j]):
                return BAD_DELTA
    for r in range(n):
        if idx[r] < 0 or idx[r] >= count:
            return BAD_INDEX
    bcast = delta.shape[0] == 1
    for r in range(n):
        s = idx[r]
        dr = 0 if bcast else r
        for j in range(m):
            y[s, j] = min(max(y[s, j] + delta[dr, j], bounds[0, j]), bounds[1, j])
    return UPDATED


@numba.njit(cache=True)
def decay_live(traces: np.ndarray, live: np.ndarray, n_live: int, factor: float) -> None:
    """``traces[live[:n_live]] *= factor`` (the replacing-trace decay z <- gamma lambda z)."""
    for r in range(n_live):
        s = live[r]
        traces[s] *= factor


@numba.njit(cache=True)
def update_live(
    y: np.ndarray,
    traces: np.ndarray,
    live: np.ndarray,
    n_live: int,
    step: np.ndarray,
    bounds: np.ndarray,
) -> bool:
    """``y[p] += step * trace[p]`` for every sample with a live trace, then clip ([P] eq. 13).

    ``step`` has shape (n_outputs,) or (1,) (one step for every output); ``bounds`` (2, m) holds
    the low then the high bounds. Returns False, changing nothing, if ``step`` is not finite.
    """
    m = y.shape[1]
    for j in range(step.shape[0]):
        if not np.isfinite(step[j]):
            return False
    bcast = step.shape[0] == 1
    for r in range(n_live):
        s = live[r]
        z = traces[s]
        if z == 0.0:
            continue
        for j in range(m):
            y[s, j] = min(max(y[s, j] + step[0 if bcast else j] * z, bounds[0, j]), bounds[1, j])
    return True


@numba.njit(cache=True)
def add_scalar(a: np.ndarray, count: int, value: float) -> None:
    """``a[:count] += value`` (every sample ages by dt)."""
    for i in range(count):
        a[i] += value


@numba.njit(cache=True)
def set_live(
    traces: np.ndarray,
    is_live: np.ndarray,
    live: np.ndarray,
    n_live: int,
    count: int,
    idx: np.ndarray,
    value: float,
) -> int:
    """``traces[idx] = value``, keeping the list of live traces.

    Returns the new ``n_live``, or -1 (nothing changed) if an index is out of range.
    """
    for r in range(idx.shape[0]):
        if idx[r] < 0 or idx[r] >= count:
            return -1
    for r in range(idx.shape[0]):
        s = idx[r]
        traces[s] = value
        if not is_live[s]:
            is_live[s] = True
            live[n_live] = s
            n_live += 1
    return n_live


@numba.njit(cache=True)
def reset_ages(ages: np.ndarray, count: int, idx: np.ndarray) -> bool:
    """``ages[idx] = 0``; False (nothing changed) if an index is out of range."""
    for r in range(idx.shape[0]):
        if idx[r] < 0 or idx[r] >= count:
            return False
    for r in range(idx.shape[0]):
        ages[idx[r]] = 0.0
    return True
