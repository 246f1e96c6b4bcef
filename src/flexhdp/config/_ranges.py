"""The declared ranges of the configuration's fields, written once beside each field.

A field of a configuration dataclass declares what it accepts as
``field(metadata=ranged(Real(low=0.0)))``; :func:`check_fields` applies every declared range in
the dataclass's ``__post_init__``. A configuration built directly, loaded from a file or changed
by overrides is therefore checked by the same rule, with the project's message format
(:mod:`flexhdp._validation`): "The 'gamma' parameter of [agent] of paper-ffa.toml must be ...".
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any

from flexhdp._validation import (
    check_bool,
    check_choice,
    check_instance,
    check_int,
    check_name,
    check_real,
    fail,
)

__all__ = [
    "Choice",
    "Flag",
    "Instance",
    "Int",
    "Interval",
    "Items",
    "Name",
    "Range",
    "Real",
    "Table",
    "Text",
    "check_fields",
    "fields_by_key",
    "ranged",
    "table_keys",
    "toml_key",
]


class Range:
    """What one configuration value accepts; :meth:`check` raises in the project's format.

    The ranges are plain classes rather than dataclasses: they are built once, at import, and
    a dataclass each would add to the import time of every command.
    """

    __slots__ = ()

    def check(self, value: Any, param: str, owner: str) -> None:
        """Raise ``TypeError`` or ``ValueError`` naming ``param`` of ``owner`` if ``value`` is
        outside the range."""
        raise NotImplementedError

    def __repr__(self) -> str:
        names: tuple[str, ...] = self.__slots__
        args = ", ".join(f"{n}={getattr(self, n)!r}" for n in names)
        return f"{type(self).__name__}({args})"


class Int(Range):
    """An int in ``[low, high]``; ``optional`` also accepts None."""

    __slots__ = ("high", "low", "optional")

    def __init__(
        self, *, low: int | None = None, high: int | None = None, optional: bool = False
    ) -> None:
        self.low, self.high, self.optional = low, high, optional

    def check(self, value: Any, param: str, owner: str) -> None:
        if not (self.optional and value is None):
            check_int(value, param, owner, low=self.low, high=self.high)


class Real(Range):
    """A real number inside the interval, finite unless ``allow_inf``; ``optional`` also accepts
    None."""

    __slots__ = ("allow_inf", "high", "high_inclusive", "low", "low_inclusive", "optional")

    def __init__(
        self,
        *,
        low: float | None = None,
        high: float | None = None,
        low_inclusive: bool = True,
        high_inclusive: bool = True,
        allow_inf: bool = False,
        optional: bool = False,
    ) -> None:
        self.low, self.high, self.allow_inf = low, high, allow_inf
        self.low_inclusive, self.high_inclusive = low_inclusive, high_inclusive
        self.optional = optional

    def check(self, value: Any, param: str, owner: str) -> None:
        if self.optional and value is None:
            return
        check_real(
            value,
            param,
            owner,
            low=self.low,
            high=self.high,
            low_inclusive=self.low_inclusive,
            high_inclusive=self.high_inclusive,
            allow_inf=self.allow_inf,
        )


class Choice(Range):
    """One of the strings ``choices``; ``optional`` also accepts None."""

    __slots__ = ("choices", "optional")

    def __init__(self, choices: tuple[str, ...], *, optional: bool = False) -> None:
        self.choices, self.optional = choices, optional

    def check(self, value: Any, param: str, owner: str) -> None:
        if not (self.optional and value is None):
            check_choice(value, param, owner, self.choices)


class Name(Range):
    """A non-empty str."""

    __slots__ = ()

    def check(self, value: Any, param: str, owner: str) -> None:
        check_name(value, param, owner)


class Text(Range):
    """Any str (free text such as a description)."""

    __slots__ = ()

    def check(self, value: Any, param: str, owner: str) -> None:
        check_instance(value, param, owner, str)


class Flag(Range):
    """A bool."""

    __slots__ = ()

    def check(self, value: Any, param: str, owner: str) -> None:
        check_bool(value, param, owner)


class Interval(Range):
    """A pair ``(low, high)`` of real numbers with ``low < high`` (infinite ends allowed)."""

    __slots__ = ()

    def check(self, value: Any, param: str, owner: str) -> None:
        expected = "a pair [low, high] of real numbers with low < high"
        check_instance(value, param, owner, tuple)
        if len(value) != 2:
            fail(param, owner, expected, list(value))
        lo, hi = (check_real(v, param, owner, allow_inf=True) for v in value)
        if not lo < hi:
            fail(param, owner, expected, list(value))


class Instance(Range):
    """An instance of ``cls`` (a nested configuration dataclass, checked by its own fields);
    ``optional`` also accepts None (a table the configuration may leave out)."""

    __slots__ = ("cls", "optional")

    def __init__(self, cls: type, *, optional: bool = False) -> None:
        self.cls, self.optional = cls, optional

    def check(self, value: Any, param: str, owner: str) -> None:
        if not (self.optional and value is None):
            check_instance(value, param, owner, self.cls)


class Table(Range):
    """A dict whose entries are each in ``entry`` (when given), keyed by ``keys`` (when fixed).

    ``keys`` is given where the configuration itself fixes the valid keys (the memory names);
    keys that name the environment's variables are checked against the environment when a
    trial is built.
    """

    __slots__ = ("entry", "keys")

    def __init__(self, entry: Range | None = None, *, keys: tuple[str, ...] | None = None) -> None:
        self.entry, self.keys = entry, keys

    def check(self, value: Any, param: str, owner: str) -> None:
        check_instance(value, param, owner, dict)
        for key, v in value.items():
            if self.keys is not None and key not in self.keys:
                fail(param, owner, "a table keyed by " + ", ".join(map(repr, self.keys)), key)
            if self.entry is not None:
                self.entry.check(v, f"{param}.{key}", owner)


class Items(Range):
    """A tuple whose items are each in ``item``; optionally non-empty and without repeats;
    ``optional`` also accepts None."""

    __slots__ = ("distinct", "item", "non_empty", "optional")

    def __init__(
        self,
        item: Range,
        *,
        non_empty: bool = False,
        distinct: bool = False,
        optional: bool = False,
    ) -> None:
        self.item, self.non_empty, self.distinct = item, non_empty, distinct
        self.optional = optional

    def check(self, value: Any, param: str, owner: str) -> None:
        if self.optional and value is None:
            return
        check_instance(value, param, owner, tuple)
        if self.non_empty and not value:
            fail(param, owner, "a non-empty list", list(value))
        if self.distinct and len(set(value)) != len(value):
            fail(param, owner, "a list without repeated names", list(value))
        for i, v in enumerate(value):
            self.item.check(v, f"{param}.{i}", owner)


def ranged(check: Range, *, key: str | None = None) -> dict[str, Any]:
    """Field metadata: the field's range and, where it differs from the field name, its TOML key."""
    return {"range": check} if key is None else {"range": check, "key": key}


def toml_key(f: dataclasses.Field[Any]) -> str:
    """The key of field ``f`` in a TOML file and in dotted override keys."""
    return typing.cast(str, f.metadata.get("key", f.name))


def table_keys(f: dataclasses.Field[Any]) -> tuple[str, ...] | None:
    """The fixed keys of a dict-valued field, or None where any key may appear."""
    check = f.metadata.get("range")
    return check.keys if isinstance(check, Table) else None


def check_fields(obj: Any, owner: str) -> None:
    """Apply the declared range of every field of the dataclass instance ``obj``."""
    for f in dataclasses.fields(obj):
        check = f.metadata.get("range")
        if check is not None:
            check.check(getattr(obj, f.name), toml_key(f), owner)


def fields_by_key(cls: type) -> Mapping[str, dataclasses.Field[Any]]:
    """The fields of dataclass ``cls`` by TOML key, in declaration order."""
    return {toml_key(f): f for f in dataclasses.fields(cls)}
