"""The typed dict -> dataclass builder behind config_from_dict, load_config and apply_overrides.

It walks the type hints of the configuration dataclasses, converting TOML values (lists to
tuples, ints to floats where a float is declared) and refusing unknown keys (with close
matches), missing required keys and values of the wrong type. Each dataclass is built with the
``owner`` its errors name: the table and the file, e.g. ``"[agent.actor] of paper-ffa.toml"``.
"""

from __future__ import annotations

import dataclasses
import difflib
import types
import typing
from collections.abc import Callable, Iterable, Mapping
from typing import Any, NoReturn

from flexhdp._validation import fail
from flexhdp.config._ranges import fields_by_key

__all__ = ["build", "hints", "join", "location", "unknown_key_message"]


def hints(cls: type) -> dict[str, Any]:
    """The resolved type hints of dataclass ``cls``."""
    return typing.get_type_hints(cls)


def join(path: str, key: str | int) -> str:
    """The dotted key ``path.key`` (``key`` alone at the top)."""
    return f"{path}.{key}" if path else str(key)


def location(table: str, source: str) -> str:
    """The owner named by errors in table ``table`` ("" at the top) of ``source`` (a file)."""
    if not table:
        return source or "the configuration"
    return f"[{table}] of {source}" if source else f"[{table}]"


def unknown_key_message(path: str, key: str, known: Iterable[str], source: str = "") -> str:
    """The error of an unknown key, with its close matches and the valid keys at its level."""
    known = list(known)
    close = difflib.get_close_matches(key, known, n=3, cutoff=0.5)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    where = f" in {source}" if source else ""
    return f"Unknown configuration key '{path}'{where}.{hint} Valid keys here: {', '.join(known)}."


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if tp is float:
        return "a float"
    if tp is int:
        return "an int"
    if tp is str:
        return "a str"
    if tp is bool:
        return "a bool"
    if origin is tuple:
        return "a list"
    if origin is dict or dataclasses.is_dataclass(tp):
        return "a table"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp) if a is not type(None))
    return str(tp)


class _Place:
    """Where a value sits: its dotted key, the table (dataclass) holding it, and the file."""

    __slots__ = ("path", "source", "table")

    def __init__(self, path: str, table: str, source: str) -> None:
        self.path, self.table, self.source = path, table, source

    def child(self, key: str | int) -> _Place:
        return _Place(join(self.path, key), self.table, self.source)

    @property
    def param(self) -> str:
        return self.path[len(self.table) + 1 :] if self.table else self.path

    @property
    def owner(self) -> str:
        return location(self.table, self.source)


def _wrong_type(place: _Place, tp: Any, value: object) -> NoReturn:
    fail(place.param, place.owner, _type_name(tp), value, TypeError)


def build(tp: Any, value: Any, source: str = "") -> Any:
    """``value`` (TOML-like dicts and lists) as an instance of type ``tp``.

    ``source`` names the file in error messages ("" where there is none).

    Raises
    ------
    ValueError
        On an unknown key (with close matches), a missing required key or an invalid value.
    TypeError
        On a value of the wrong type.
    """
    return _build(tp, value, _Place("", "", source))


def _build(tp: Any, value: Any, place: _Place) -> Any:
    """``value`` as the type ``tp``, by the builder of its kind."""
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return _build_dataclass(tp, value, place)
    builder = _BY_ORIGIN.get(typing.get_origin(tp)) or _SCALARS.get(tp)
    if builder is None:  # pragma: no cover - a schema type the builder does not know
        raise TypeError(f"Unsupported configuration type {tp!r} at '{place.path}'.")
    return builder(tp, value, place)


def _build_dataclass(tp: type, value: Any, place: _Place) -> Any:
    """A table: every key a field (close matches offered), every required field present."""
    if not isinstance(value, Mapping):
        _wrong_type(place, tp, value)
    table = _Place(place.path, place.path, place.source)
    fields = fields_by_key(tp)
    unknown = [k for k in value if k not in fields]
    if unknown:
        path = join(place.path, unknown[0])
        raise ValueError(unknown_key_message(path, unknown[0], fields, place.source))
    types_ = hints(tp)
    kwargs: dict[str, Any] = {}
    for key, f in fields.items():
        if key in value:
            kwargs[f.name] = _build(types_[f.name], value[key], table.child(key))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ValueError(f"The {key!r} parameter of {table.owner} is required but missing.")
    return typing.cast(Any, tp)(**kwargs, owner=table.owner)


def _build_optional(tp: Any, value: Any, place: _Place) -> Any:
    """``X | None``: None, or the first other member."""
    if value is None:
        return None
    members = [a for a in typing.get_args(tp) if a is not type(None)]
    return _build(members[0], value, place)


def _build_tuple(tp: Any, value: Any, place: _Place) -> Any:
    """``tuple[X, ...]`` of any length, or ``tuple[X, Y]`` of exactly its length."""
    if not isinstance(value, list | tuple):
        _wrong_type(place, tp, value)
    args = typing.get_args(tp)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_build(args[0], v, place.child(i)) for i, v in enumerate(value))
    if len(value) != len(args):
        fail(place.param, place.owner, f"a list of {len(args)} values", list(value))
    return tuple(
        _build(a, v, place.child(i)) for i, (a, v) in enumerate(zip(args, value, strict=True))
    )


def _build_dict(tp: Any, value: Any, place: _Place) -> Any:
    """``dict[str, X]``: string keys, each value built as ``X``."""
    if not isinstance(value, Mapping):
        _wrong_type(place, tp, value)
    _, vt = typing.get_args(tp)
    return {str(k): _build(vt, v, place.child(str(k))) for k, v in value.items()}


def _scalar(accepts: Callable[[Any], bool], convert: Callable[[Any], Any] = lambda v: v) -> Any:
    """A scalar builder: ``value`` converted if ``accepts(value)``, else a type error."""

    def build(tp: Any, value: Any, place: _Place) -> Any:
        if not accepts(value):
            _wrong_type(place, tp, value)
        return convert(value)

    return build


def _not_bool(kinds: type | types.UnionType) -> Callable[[Any], bool]:
    """Accepts ``kinds`` but not a bool (which Python counts as an int)."""
    return lambda v: not isinstance(v, bool) and isinstance(v, kinds)


#: The builders of the generic types, by their origin.
_BY_ORIGIN: dict[Any, Callable[[Any, Any, _Place], Any]] = {
    typing.Union: _build_optional,
    types.UnionType: _build_optional,
    tuple: _build_tuple,
    dict: _build_dict,
}
#: The builders of the scalar types: a bool is not an int, an int is a float.
_SCALARS: dict[Any, Callable[[Any, Any, _Place], Any]] = {
    Any: lambda tp, value, place: value,
    bool: _scalar(lambda v: isinstance(v, bool)),
    int: _scalar(_not_bool(int)),
    float: _scalar(_not_bool(int | float), float),
    str: _scalar(lambda v: isinstance(v, str)),
}
