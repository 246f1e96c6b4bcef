"""Parameter and input checks shared by the environments.

Every message follows one format, "The '<name>' parameter of <owner> must be <expected>. Got <value>
instead.", so that a user can find the offending argument without reading the source.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    _Params = TypeVar("_Params", bound=DataclassInstance)

__all__ = [
    "as_finite",
    "check_bool",
    "check_choice",
    "check_int",
    "check_real",
    "check_render_mode",
    "check_reset_options",
    "check_vector",
    "raise_nonfinite",
    "raise_shape",
    "reject_unknown",
    "resolve_params",
]


def _fail(name: str, owner: str, expected: str, value: Any) -> str:
    return f"The '{name}' parameter of {owner} must be {expected}. Got {value!r} instead."


def check_real(
    value: Any,
    name: str,
    owner: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = False,
    high_inclusive: bool = True,
) -> float:
    """Return ``value`` as a finite float inside the given open/closed interval, or raise."""
    bounds = []
    if low is not None:
        bounds.append(f"{'>=' if low_inclusive else '>'} {low:g}")
    if high is not None:
        bounds.append(f"{'<=' if high_inclusive else '<'} {high:g}")
    expected = "a finite float" + (" " + " and ".join(bounds) if bounds else "")
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(_fail(name, owner, expected, value))
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(_fail(name, owner, expected, value))
    if low is not None and (x < low or (x == low and not low_inclusive)):
        raise ValueError(_fail(name, owner, expected, value))
    if high is not None and (x > high or (x == high and not high_inclusive)):
        raise ValueError(_fail(name, owner, expected, value))
    return x


def check_int(value: Any, name: str, owner: str, *, low: int) -> int:
    """Return ``value`` as an int >= ``low``, or raise."""
    expected = f"an int >= {low}"
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(_fail(name, owner, expected, value))
    if value < low:
        raise ValueError(_fail(name, owner, expected, value))
    return int(value)


def check_bool(value: Any, name: str, owner: str) -> bool:
    """Return ``value`` if it is a bool, or raise ``TypeError``."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(_fail(name, owner, "a bool", value))
    return bool(value)


def check_choice(value: Any, name: str, owner: str, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``, or raise ``ValueError``."""
    options = tuple(choices)
    expected = "one of " + ", ".join(repr(c) for c in options)
    if not isinstance(value, str) or value not in options:
        raise ValueError(_fail(name, owner, expected, value))
    return value


def check_vector(
    value: Any,
    name: str,
    owner: str,
    *,
    size: int | None = None,
    nonnegative: bool = False,
) -> NDArray[np.float64]:
    """Return ``value`` as a new finite float64 array of shape ``(size,)``, or raise.

    ``size=None`` accepts any non-empty 1-D array.
    """
    shape = f"({size},)" if size is not None else "(n,) with n >= 1"
    expected = f"a finite float array of shape {shape}" + (
        " with entries >= 0" if nonnegative else ""
    )
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(_fail(name, owner, expected, value)) from None
    bad_shape = arr.ndim != 1 or arr.size == 0 or (size is not None and arr.shape != (size,))
    if bad_shape or not np.all(np.isfinite(arr)):
        raise ValueError(_fail(name, owner, expected, value))
    if nonnegative and np.any(arr < 0.0):
        raise ValueError(_fail(name, owner, expected, value))
    return arr


def reject_unknown(kwargs: dict[str, Any], owner: str, known: Iterable[str]) -> None:
    """Raise ``TypeError`` naming the first unknown keyword argument and listing the known ones."""
    valid = sorted(known)
    for key in kwargs:
        if key not in valid:
            raise TypeError(
                f"{owner} got an unexpected keyword argument '{key}'. "
                f"Valid arguments are: {', '.join(valid)}."
            )


def as_finite(x: ArrayLike, name: str, size: int) -> NDArray[np.float64]:
    """Return ``x`` as a finite float64 array of shape ``(size,)``, or raise ``ValueError``.

    The check of the public pure functions (dynamics, step), which have no owner to name.
    """
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(
            f"The '{name}' parameter must be a float array of shape ({size},). "
            f"Got shape {arr.shape} instead."
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(
            f"The '{name}' parameter must contain only finite values. Got {arr.tolist()} instead."
        )
    return arr


def resolve_params(
    params: Any,
    overrides: dict[str, Any],
    owner: str,
    params_type: type[_Params],
    env_args: Iterable[str],
) -> _Params:
    """The plant parameters of an environment constructor: ``params`` with ``overrides`` applied.

    ``overrides`` are the constructor's extra keywords; each must be a field of ``params_type``
    (``env_args`` and ``render_mode`` are accepted too, as the constructor's own arguments).
    ``params=None`` builds ``params_type(**overrides)``.
    """
    fields = tuple(f.name for f in dataclasses.fields(params_type))
    reject_unknown(overrides, owner, (*env_args, *fields, "render_mode"))
    if params is None:
        return params_type(**overrides)
    if not isinstance(params, params_type):
        raise TypeError(
            f"The 'params' parameter of {owner} must be a {params_type.__name__} or None. "
            f"Got {params!r} instead."
        )
    if overrides:
        return dataclasses.replace(params, **overrides)
    return params


def check_reset_options(
    options: Any, owner: str, known: Iterable[str] = ("state",)
) -> Mapping[str, Any]:
    """Return the ``options`` of ``reset`` as a mapping ({} for None), or raise.

    ``TypeError`` if ``options`` is neither None nor a dict, ``ValueError`` naming the first key
    that is not one of ``known``.
    """
    keys = tuple(known)
    expected = "None or a dict with no key other than " + ", ".join(repr(k) for k in keys)
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(_fail("options", owner, expected, options))
    unknown = [k for k in options if k not in keys]
    if unknown:
        raise ValueError(
            f"The 'options' parameter of {owner} must be {expected}. Got the unknown key "
            f"{unknown[0]!r} in {dict(options)!r} instead."
        )
    return options


def check_render_mode(render_mode: Any, owner: str) -> None:
    """Raise ``ValueError`` unless ``render_mode`` is None (the environments do not render)."""
    if render_mode is not None:
        raise ValueError(
            f"The 'render_mode' parameter of {owner} must be None (no rendering). "
            f"Got {render_mode!r} instead."
        )


def raise_shape(
    owner: str, s: NDArray[np.float64], a: NDArray[np.float64], n_s: int, n_a: int
) -> NoReturn:
    """Raise ``ValueError`` for the state ``s`` if it is not of shape (n_s,), else the action."""
    if s.shape != (n_s,):
        raise ValueError(
            f"The 's' parameter of {owner} must be a float array of shape ({n_s},). "
            f"Got shape {s.shape} instead."
        )
    raise ValueError(
        f"The 'action' parameter of {owner} must be a float array of shape ({n_a},). "
        f"Got shape {a.shape} instead."
    )


def raise_nonfinite(
    owner: str, status: int, s: NDArray[np.float64], a: NDArray[np.float64]
) -> NoReturn:
    """Raise ``ValueError`` for a non-finite state (``status == 1``) or action (otherwise)."""
    name, value = ("state", s) if status == 1 else ("action", a)
    raise ValueError(
        f"The '{name}' parameter of {owner} must contain only finite values. "
        f"Got {value.tolist()} instead."
    )
