"""The parameter checks of every layer, in one error format.

Every message reads "The '<param>' parameter of <owner> must be <expected>. Got <value> instead.",
so a user finds the offending argument without reading the source. ``owner`` names what was being
built or called: a class ("LLR"), a function ("run_study"), or a place in a config file
("[agent] of paper-ffa.toml").

A wrong type raises ``TypeError``; a value of the right type outside its range raises
``ValueError``. Each check returns the value converted to its plain Python (or float64 array) type,
so a caller can write ``self.k = check_int(k, "k", "LLR", low=1)``.
"""

from __future__ import annotations

import numbers
from collections.abc import Collection, Iterable, Mapping
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "check_array",
    "check_bool",
    "check_choice",
    "check_generator",
    "check_instance",
    "check_int",
    "check_name",
    "check_real",
    "check_vector",
    "describe",
    "fail",
    "reject_unknown",
    "type_name",
]

# Exact types that check_real accepts without the numbers.Real lookup (bool is not among them):
# it runs on every per-step call of an LLR, so the common types take the short path.
_FAST_REALS = (float, int, np.float64)


def fail(
    param: str, owner: str, expected: str, got: Any, exc: type[Exception] = ValueError
) -> NoReturn:
    """Raise ``exc`` in the project's format; ``got`` is shown with ``repr`` unless a ``str``
    description is passed through :func:`describe`."""
    shown = got.text if isinstance(got, _Described) else repr(got)
    raise exc(f"The {param!r} parameter of {owner} must be {expected}. Got {shown} instead.")


class _Described:
    """A value shown as given text rather than its repr (a long array, a shape)."""

    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text


def describe(value: Any) -> Any:
    """What a message shows of ``value``: small arrays in full, large ones by their shape."""
    if isinstance(value, np.ndarray) and value.size > 8:
        return _Described(f"an array of shape {value.shape}")
    return value


def _bounds(
    low: float | None, high: float | None, low_inclusive: bool, high_inclusive: bool
) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>=' if low_inclusive else '>'} {low:g}")
    if high is not None:
        parts.append(f"{'<=' if high_inclusive else '<'} {high:g}")
    return (" " + " and ".join(parts)) if parts else ""


def check_int(
    value: Any, param: str, owner: str, *, low: int | None = None, high: int | None = None
) -> int:
    """An int (not a bool) with ``low <= value <= high``."""
    expected = "an int" + _bounds(low, high, True, True)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        fail(param, owner, expected, value, TypeError)
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        fail(param, owner, expected, value)
    return v


def check_real(
    value: Any,
    param: str,
    owner: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    allow_inf: bool = False,
) -> float:
    """A real number (not a bool), finite unless ``allow_inf``, inside the given interval."""
    # Separate tests, each raising at once: this is the per-step path of the LLR, and the message
    # is only built on failure. v - v is 0.0 for a finite v and NaN otherwise.
    if type(value) not in _FAST_REALS and (
        isinstance(value, bool) or not isinstance(value, numbers.Real)
    ):
        _fail_real(
            TypeError, value, param, owner, low, high, low_inclusive, high_inclusive, allow_inf
        )
    v = float(value)
    if v - v != 0.0 and (not allow_inf or v != v):
        _fail_real(
            ValueError, value, param, owner, low, high, low_inclusive, high_inclusive, allow_inf
        )
    if low is not None and (v < low or (v == low and not low_inclusive)):
        _fail_real(
            ValueError, value, param, owner, low, high, low_inclusive, high_inclusive, allow_inf
        )
    if high is not None and (v > high or (v == high and not high_inclusive)):
        _fail_real(
            ValueError, value, param, owner, low, high, low_inclusive, high_inclusive, allow_inf
        )
    return v


def _fail_real(
    exc: type[Exception],
    value: Any,
    param: str,
    owner: str,
    low: float | None,
    high: float | None,
    low_inclusive: bool,
    high_inclusive: bool,
    allow_inf: bool,
) -> NoReturn:
    bounds = _bounds(low, high, low_inclusive, high_inclusive)
    expected = f"a real number{bounds} (not NaN)" if allow_inf else f"a finite real number{bounds}"
    fail(param, owner, expected, value, exc)


def check_bool(value: Any, param: str, owner: str) -> bool:
    """A bool (numpy's included)."""
    if not isinstance(value, bool | np.bool_):
        fail(param, owner, "a bool", value, TypeError)
    return bool(value)


def check_choice(value: Any, param: str, owner: str, choices: Iterable[str]) -> str:
    """One of the strings ``choices``."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        fail(param, owner, "one of " + ", ".join(repr(c) for c in options), value)
    return str(value)


def check_name(value: Any, param: str, owner: str) -> str:
    """A non-empty str."""
    if not isinstance(value, str) or not value:
        fail(param, owner, "a non-empty str", value, TypeError)
    return str(value)


def check_instance(value: Any, param: str, owner: str, types: type | tuple[type, ...]) -> Any:
    """An instance of ``types``."""
    if not isinstance(value, types):
        names = types if isinstance(types, tuple) else (types,)
        first = names[0].__name__
        article = "an" if first[0].lower() in "aeiou" else "a"
        fail(param, owner, f"{article} " + " or ".join(t.__name__ for t in names), value, TypeError)
    return value


def check_generator(value: Any, param: str, owner: str) -> np.random.Generator:
    """A ``numpy.random.Generator``."""
    if not isinstance(value, np.random.Generator):
        fail(param, owner, "a numpy.random.Generator", value, TypeError)
    return value


def check_array(
    value: Any,
    param: str,
    owner: str,
    shape: tuple[int, ...],
    *,
    allow_inf: bool = False,
    nonnegative: bool = False,
) -> NDArray[np.float64]:
    """A float64 array of ``shape`` (``-1`` matches any length) with no NaN (and no inf).

    The result may share memory with ``value``; copy it before keeping it if the caller may change
    its own array.
    """
    dims = ", ".join("n" if s == -1 else str(s) for s in shape)
    expected = f"a real array of shape ({dims}{',' if len(shape) == 1 else ''})"
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        fail(param, owner, expected, describe(value), TypeError)
    if arr.ndim != len(shape) or any(
        s not in (-1, a) for s, a in zip(shape, arr.shape, strict=True)
    ):
        fail(param, owner, expected, _Described(f"shape {arr.shape}"))
    bad = np.isnan(arr).any() if allow_inf else not np.isfinite(arr).all()
    if bad:
        what = "without NaN" if allow_inf else "with finite entries"
        fail(param, owner, f"{expected} {what}", describe(arr))
    if nonnegative and (arr < 0.0).any():
        fail(param, owner, f"{expected} with entries >= 0", describe(arr))
    return arr


def check_vector(
    value: Any,
    param: str,
    owner: str,
    *,
    size: int | None = None,
    nonnegative: bool = False,
) -> NDArray[np.float64]:
    """A new finite float64 array of shape ``(size,)``; ``size=None`` takes any non-empty one."""
    arr = check_array(value, param, owner, (-1 if size is None else size,), nonnegative=nonnegative)
    if arr.size == 0:
        fail(param, owner, "a non-empty real array of shape (n,)", value)
    return np.array(arr, dtype=np.float64)


def reject_unknown(kwargs: Mapping[str, Any], owner: str, known: Collection[str]) -> None:
    """Raise ``TypeError`` naming the first unknown keyword argument and listing the known ones."""
    valid = sorted(known)
    for key in kwargs:
        if key not in known:
            raise TypeError(
                f"{owner} got an unexpected keyword argument {key!r}. "
                f"Valid arguments are: {', '.join(valid)}."
            )


def type_name(value: Any) -> Any:
    """What a message shows of a value whose contents would not help: the name of its type."""
    return _Described(type(value).__name__)
