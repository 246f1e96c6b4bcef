"""The argument checks that belong to the environments, on top of :mod:`flexhdp._validation`.

Plant parameters given as a dataclass or as constructor keywords, the ``options`` of ``reset``,
the ``render_mode``, and the shape and finiteness errors of ``transition``,
``step`` and the pure dynamics functions. The per-step paths test shape inline and finiteness in
their compiled kernels, and call the ``raise_*`` helpers only to report a failure.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexhdp._validation import fail, reject_unknown

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    _Params = TypeVar("_Params", bound=DataclassInstance)

__all__ = [
    "as_finite",
    "as_packed",
    "check_render_mode",
    "check_reset_options",
    "raise_nonfinite",
    "raise_shape",
    "resolve_params",
]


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


def as_packed(params: Any, cls: type[Any], size: int) -> NDArray[np.float64]:
    """The packed parameter array of a pure dynamics function: ``params.as_array()`` of a
    ``cls``, or an array of shape ``(size,)`` as it is (the compiled kernels' layout)."""
    if isinstance(params, cls):
        return np.asarray(params.as_array(), dtype=np.float64)
    p = np.asarray(params, dtype=np.float64)
    if p.shape != (size,):
        raise ValueError(
            f"The 'params' parameter must be a {cls.__name__} or its as_array() of shape "
            f"({size},). Got shape {p.shape} instead."
        )
    return p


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
        fail("params", owner, f"a {params_type.__name__} or None", params, TypeError)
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
        fail("options", owner, expected, options, TypeError)
    unknown = [k for k in options if k not in keys]
    if unknown:
        raise ValueError(
            f"The 'options' parameter of {owner} must be {expected}. Got the unknown key "
            f"{unknown[0]!r} in {dict(options)!r} instead."
        )
    return options


def check_render_mode(render_mode: Any, owner: str, modes: Iterable[str]) -> str | None:
    """Return ``render_mode`` if it is None or one of ``modes``, else raise ``ValueError``."""
    known = tuple(modes)
    if render_mode is None or (isinstance(render_mode, str) and render_mode in known):
        return render_mode
    fail("render_mode", owner, "None or one of " + ", ".join(repr(m) for m in known), render_mode)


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
