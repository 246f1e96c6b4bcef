"""Parameter checks in one error format.

Example: "The 'k' parameter of LLR must be an int >= 1. Got 0 instead."
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "check_array",
    "check_choice",
    "check_generator",
    "check_int",
    "check_name",
    "check_real",
    "fail",
]

# Exact types accepted by check_real without the numbers.Real lookup (bool is not among them).
_FAST_REALS = (float, int, np.float64)


def fail(
    param: str, owner: str, expected: str, got: Any, exc: type[Exception] = ValueError
) -> None:
    """Raise ``exc`` in the project's format."""
    raise exc(f"The {param!r} parameter of {owner} must be {expected}. Got {got!r} instead.")


def _describe(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        if value.size <= 8:
            return value
        return f"array of shape {value.shape}"
    return value


def check_int(value: Any, param: str, owner: str, minimum: int) -> int:
    """An int (not bool) >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        fail(param, owner, f"an int >= {minimum}", value, TypeError)
    if int(value) < minimum:
        fail(param, owner, f"an int >= {minimum}", value)
    return int(value)


def check_real(
    value: Any,
    param: str,
    owner: str,
    *,
    minimum: float | None = None,
    strict: bool = False,
    allow_inf: bool = False,
) -> float:
    """A real number, finite unless ``allow_inf``, ``>= minimum`` (``> minimum`` if ``strict``)."""
    # This runs on every per-step call of an LLR, so the common types skip the ABC check and the
    # message is only built on failure.
    if type(value) not in _FAST_REALS and (
        isinstance(value, bool) or not isinstance(value, numbers.Real)
    ):
        _fail_real(param, owner, minimum, strict, allow_inf, value, TypeError)
    v = float(value)
    if math.isnan(v) or (not allow_inf and math.isinf(v)):
        _fail_real(param, owner, minimum, strict, allow_inf, value, ValueError)
    if minimum is not None and (v < minimum or (strict and v == minimum)):
        _fail_real(param, owner, minimum, strict, allow_inf, value, ValueError)
    return v


def _fail_real(
    param: str,
    owner: str,
    minimum: float | None,
    strict: bool,
    allow_inf: bool,
    value: Any,
    exc: type[Exception],
) -> None:
    bound = ""
    if minimum is not None:
        bound = f" {'>' if strict else '>='} {minimum}"
    fail(param, owner, f"a {'' if allow_inf else 'finite '}real number{bound}", value, exc)


def check_array(
    value: Any,
    param: str,
    owner: str,
    shape: tuple[int, ...],
    *,
    allow_inf: bool = False,
    broadcast_rows: bool = False,
) -> np.ndarray:
    """A float64 array of ``shape`` (``-1`` matches any length) with no NaN (and no inf)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        fail(param, owner, f"a real array of shape {shape}", value, TypeError)
    ok = arr.ndim == len(shape) and all(s in (-1, a) for s, a in zip(shape, arr.shape, strict=True))
    if not ok:
        fail(param, owner, f"an array of shape {shape}", f"shape {arr.shape}")
    bad = np.isnan(arr).any() if allow_inf else not np.isfinite(arr).all()
    if bad:
        what = "without NaN" if allow_inf else "finite (no NaN or inf)"
        fail(param, owner, f"an array of shape {shape}, {what}", _describe(arr))
    return arr


def check_choice(value: Any, param: str, owner: str, choices: Sequence[str]) -> str:
    """One of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        opts = ", ".join(repr(c) for c in choices)
        fail(param, owner, f"one of {{{opts}}}", value)
    return str(value)


def check_name(value: Any, param: str, owner: str) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value:
        fail(param, owner, "a non-empty str", value, TypeError)
    return str(value)


def check_generator(value: Any, param: str, owner: str) -> np.random.Generator:
    """A ``numpy.random.Generator``."""
    if not isinstance(value, np.random.Generator):
        fail(param, owner, "a numpy.random.Generator", value, TypeError)
    return value
