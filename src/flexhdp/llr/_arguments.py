"""The LLR's argument conversions: the per-step fast paths and the checks built on them.

The calls of a training step pass C-contiguous float64 and int64 arrays, which these functions
return at once; anything else is converted, or rejected in the format of
:mod:`flexhdp._validation` naming the argument and the method ("The 'x' parameter of LLR.query
must be ..."). The checks that need the state of an LLR (an index in range, a name not taken)
stay with the LLR.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flexhdp._validation import check_array, fail

__all__ = [
    "as_bounds",
    "as_delta",
    "as_float64",
    "as_indices",
    "as_int64",
    "as_names",
    "as_step",
    "as_vector",
]

_F64 = np.dtype(np.float64)
_I64 = np.dtype(np.int64)


def as_float64(value: Any) -> np.ndarray:
    """``np.ascontiguousarray(value, dtype=float64)``, returning the usual argument (a
    C-contiguous float64 array) at once: the per-step calls of an agent pass those."""
    if type(value) is np.ndarray and value.dtype is _F64 and value.flags.c_contiguous:
        return value
    return np.ascontiguousarray(value, dtype=np.float64)


def as_int64(value: Any) -> np.ndarray:
    """``np.ascontiguousarray(value, dtype=int64)``; a C-contiguous int64 array comes back as is."""
    if type(value) is np.ndarray and value.dtype is _I64 and value.flags.c_contiguous:
        return value
    return np.ascontiguousarray(value, dtype=np.int64)


def as_vector(value: Any, param: str, size: int, owner: str) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of shape ``(size,)`` (its finiteness is left to
    the kernel that takes it)."""
    arr = as_float64(value)
    if arr.shape != (size,):
        fail(param, owner, f"an array of shape ({size},)", f"shape {arr.shape}")
    return arr


def as_indices(value: Any, owner: str) -> np.ndarray:
    """Sample indices as a C-contiguous 1-D int64 array (a scalar becomes one index); the range
    is checked by the kernel that takes them."""
    # the usual argument, the indices of a query as returned, is taken as it is
    if (
        type(value) is np.ndarray
        and value.dtype is _I64
        and value.ndim == 1
        and value.flags.c_contiguous
    ):
        return value
    idx = np.asarray(value)
    if idx.ndim == 0:
        idx = idx.reshape(1)
    if idx.ndim != 1 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
        fail("indices", owner, "a 1-D array of int", value, TypeError)
    return np.ascontiguousarray(idx, dtype=np.int64)


def as_delta(value: Any, n: int, m: int, owner: str) -> np.ndarray:
    """An output increment as the C-contiguous (1, m) or (n, m) float64 array the kernel takes:
    one row for every one of ``n`` samples, or a row per sample (finiteness left to the kernel)."""
    if (
        type(value) is np.ndarray
        and value.shape == (m,)
        and value.dtype == np.float64
        and value.flags.c_contiguous
    ):
        return value.reshape(1, m)  # the per-step increment: a view, nothing converted
    d = np.asarray(value, dtype=np.float64)  # keeps a scalar 0-d, so that it is rejected
    if d.shape == (m,):
        d = d.reshape(1, m)
    elif d.shape != (n, m):
        fail("delta", owner, f"an array of shape ({m},) or ({n}, {m})", d)
    return np.ascontiguousarray(d)


def as_step(value: Any, m: int, owner: str) -> np.ndarray:
    """A trace-update step as the C-contiguous (1,) (one step for every output) or (m,) float64
    array the kernel takes (finiteness left to the kernel)."""
    s = np.asarray(value, dtype=np.float64)
    if s.shape == ():
        s = np.full(1, float(s))
    elif s.shape != (m,):
        fail("step", owner, f"a finite scalar or shape ({m},)", value)
    return np.ascontiguousarray(s)


def as_names(value: Any, param: str, n: int, prefix: str, owner: str) -> tuple[str, ...]:
    """``n`` distinct non-empty names; None gives ``prefix0, prefix1, ...``."""
    if value is None:
        return tuple(f"{prefix}{i}" for i in range(n))
    if isinstance(value, str) or not isinstance(value, Sequence):
        fail(param, owner, f"a sequence of {n} distinct non-empty str", value, TypeError)
    out = tuple(value)
    if len(out) != n or not all(isinstance(s, str) and s for s in out) or len(set(out)) != n:
        fail(param, owner, f"a sequence of {n} distinct non-empty str", value)
    return out


def as_bounds(value: Any, n_out: int, owner: str) -> np.ndarray:
    """``[low, high]`` per output (``+-inf`` allowed; None: unbounded) as the (2, n_out) array
    of low then high bounds that the kernels take."""
    if value is None:
        return np.stack([np.full(n_out, -np.inf), np.full(n_out, np.inf)])
    b = check_array(value, "output_bounds", owner, (n_out, 2), allow_inf=True)
    if not (b[:, 0] <= b[:, 1]).all():
        fail("output_bounds", owner, f"an array of shape ({n_out}, 2) with low <= high", b)
    return b.T.copy()
