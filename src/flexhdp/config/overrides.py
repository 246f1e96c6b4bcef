"""Dotted configuration keys: reading a value (:func:`lookup`) and overriding values.

A dotted key spells a value as :func:`flexhdp.config.config_to_dict` holds it: table keys by
name (``agent.lambda``, ``agent.scales.theta``), list items by index
(``curriculum.phases.0.start_episode``). Both functions resolve a key by one walk through the
declared types and the current values, so they accept the same keys and refuse an unknown one
with the same message (close matches, or the valid keys where it failed).
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from flexhdp.config._builder import hints, join, unknown_key_message
from flexhdp.config._ranges import fields_by_key, table_keys
from flexhdp.config.experiment import ExperimentConfig
from flexhdp.config.serialization import config_from_dict, config_to_dict

__all__ = ["LEARNER_TABLES", "apply_overrides", "learner_table", "lookup"]

#: The tables of which a configuration holds either the first two (an MLAC agent) or the last
#: (a Stable-Baselines3 baseline).
LEARNER_TABLES = ("agent", "curriculum", "baseline")

_ABSENT: Any = object()
"""The value at a dotted key that the configuration does not hold (a table entry it lacks)."""


def lookup(config: ExperimentConfig, dotted: str) -> Any:
    """The value at a dotted key of ``config``, spelled and shaped as :func:`config_to_dict` has it.

    Keys are those :func:`apply_overrides` accepts (``"agent.lambda"``, ``"agent.actor.k"``,
    ``"curriculum.phases.0.k.actor"``); tables come back as dicts and tuples as lists. An unset
    optional value (a phase without its own ``exploration_interval``) is ``None``.

    Raises
    ------
    ValueError
        On a malformed or unknown key, or a table entry the configuration lacks, naming the key
        and listing the valid keys where it failed.
    TypeError
        If ``config`` is not an :class:`ExperimentConfig` or ``dotted`` not a str.
    """
    if not isinstance(config, ExperimentConfig):
        raise TypeError(
            "The 'config' parameter of lookup must be an ExperimentConfig (see load_config). "
            f"Got {type(config).__name__} instead."
        )
    if not isinstance(dotted, str):
        raise TypeError(f"The 'dotted' parameter of lookup must be a str. Got {dotted!r} instead.")
    data = config_to_dict(config)
    _, value = _walk(_split_key(dotted, dotted), dotted, data, must_exist=True)
    return None if value is _ABSENT else value


def _split_key(dotted: str, item: str) -> list[str]:
    keys = dotted.split(".")
    if not dotted or any(not k for k in keys):
        raise ValueError(f"Malformed configuration key {dotted!r} in {item!r}.")
    return keys


@dataclass(frozen=True)
class _Cursor:
    """A place in a :func:`_walk`: the declared type, the value there (``_ABSENT`` where the
    dict holds none), its dotted path, and the keys its table allows (None: any)."""

    tp: Any
    node: Any
    path: str = ""
    fixed: tuple[str, ...] | None = None


def _walk(keys: list[str], dotted: str, node: Any, *, must_exist: bool) -> tuple[Any, Any]:
    """The declared type and the value in ``node`` (a :func:`config_to_dict` dict) at a path.

    The value is ``_ABSENT`` where the dict holds none: an unset optional value, or past a
    table entry it lacks (an override may add one; with ``must_exist`` that is an error). A
    table whose keys the configuration fixes (the memory names) refuses any other key.
    """
    at = _Cursor(ExperimentConfig, node)
    for key in keys:
        tp = at.tp
        if typing.get_origin(tp) in (typing.Union, types.UnionType):
            tp = next(a for a in typing.get_args(tp) if a is not type(None))
        origin = typing.get_origin(tp)
        node = at.node if isinstance(at.node, list if origin is tuple else dict) else _ABSENT
        at = dataclasses.replace(at, tp=tp, node=node)
        if dataclasses.is_dataclass(tp):
            at = _into_table(at, key)
        elif origin is tuple:
            at = _into_list(at, key, dotted)
        elif origin is dict:
            at = _into_dict(at, key, must_exist)
        else:
            raise ValueError(
                f"Unknown configuration key '{dotted}': '{at.path}' is a value, not a table."
            )
    return at.tp, at.node


def _into_table(at: _Cursor, key: str) -> _Cursor:
    """A dataclass's field ``key`` (an unknown key is refused, with close matches)."""
    here = join(at.path, key)
    fields = fields_by_key(typing.cast(type, at.tp))
    if key not in fields:
        raise ValueError(unknown_key_message(here, key, fields))
    f = fields[key]
    node = at.node.get(key, _ABSENT) if at.node is not _ABSENT else _ABSENT
    return _Cursor(hints(typing.cast(type, at.tp))[f.name], node, here, table_keys(f))


def _into_list(at: _Cursor, key: str, dotted: str) -> _Cursor:
    """A list's item ``key`` (an int index, within the list's length where it is known)."""
    here = join(at.path, key)
    if not key.isdigit():
        raise ValueError(
            f"Unknown configuration key '{dotted}': '{here}' must be a list index (an int)."
        )
    args = typing.get_args(at.tp)
    variadic = args[-1] is Ellipsis
    size = len(args) if not variadic else None if at.node is _ABSENT else len(at.node)
    if size is not None and int(key) >= size:
        raise ValueError(
            f"Unknown configuration key '{dotted}': index {key} is out of range "
            f"(the list has {size} items)."
        )
    node = at.node if at.node is _ABSENT else at.node[int(key)]
    return _Cursor(args[0] if variadic else args[int(key)], node, here, at.fixed)


def _into_dict(at: _Cursor, key: str, must_exist: bool) -> _Cursor:
    """A table's entry ``key`` (among the fixed keys where the table has them)."""
    here = join(at.path, key)
    if at.fixed is not None and key not in at.fixed:
        raise ValueError(unknown_key_message(here, key, at.fixed))
    if must_exist and at.node is not _ABSENT and key not in at.node:
        raise ValueError(
            f"Unknown configuration key '{here}': the table '{at.path}' has no entry {key!r}. "
            f"Valid keys here: {', '.join(at.node) or '(none)'}."
        )
    node = at.node.get(key, _ABSENT) if at.node is not _ABSENT else _ABSENT
    return _Cursor(typing.get_args(at.tp)[1], node, here, None)


def _parse_literal(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return _Bare(text)


class _Bare(str):
    """An override value that is not a TOML literal; accepted only where a str (or an optional
    str) is expected."""


def learner_table(item: str) -> str | None:
    """The learner table an override ``key=value`` sets inside (``agent.lambda=...``: agent),
    or None (a key outside them, or the whole table at once)."""
    keys = item.split("=", 1)[0].strip().split(".")
    return keys[0] if len(keys) > 1 and keys[0] in LEARNER_TABLES else None


def _learner(data: dict[str, Any]) -> str:
    return "a Stable-Baselines3 baseline" if "baseline" in data else "an MLAC agent"


def apply_overrides(cfg: ExperimentConfig, overrides: Iterable[str]) -> ExperimentConfig:
    """Return ``cfg`` with dotted-key overrides applied, e.g. ``"agent.actor.k=30"``.

    Values are TOML literals (``0.2``, ``30``, ``true``, ``"text"``, ``[1, 2]``,
    ``{actor = 25}``); a bare word is accepted where a str is expected. List items are addressed
    by index (``curriculum.phases.0.start_episode=10``); table entries by key
    (``agent.scales.theta=2.0``).

    Raises
    ------
    ValueError
        On a malformed override or an unknown key (naming the key and listing close matches),
        or when the result is invalid.
    TypeError
        On a value of the wrong type, or when ``overrides`` is not a sequence of str (a single
        str is refused: ``["episodes=3"]``, not ``"episodes=3"``).
    """
    if not isinstance(cfg, ExperimentConfig):
        raise TypeError(
            "The 'cfg' parameter of apply_overrides must be an ExperimentConfig (see "
            f"load_config). Got {type(cfg).__name__} instead."
        )
    expected = 'a sequence of "key=value" strings, e.g. ["episodes=3"]'
    if isinstance(overrides, str | bytes) or not isinstance(overrides, Iterable):
        raise TypeError(
            f"The 'overrides' parameter of apply_overrides must be {expected}. "
            f"Got {overrides!r} ({type(overrides).__name__}) instead."
        )
    items = list(overrides)
    for item in items:
        if not isinstance(item, str):
            raise TypeError(
                f"The 'overrides' parameter of apply_overrides must be {expected}. Got the item "
                f"{item!r} ({type(item).__name__}) instead."
            )
    data = config_to_dict(cfg)
    for item in items:
        if "=" not in item:
            raise ValueError(
                f"The 'overrides' parameter must hold items 'key=value'. Got {item!r} instead."
            )
        dotted, raw = item.split("=", 1)
        dotted = dotted.strip()
        keys = _split_key(dotted, item)
        table = learner_table(item)
        if table is not None and table not in data:
            # Otherwise the new table would be built from this one key, and its first
            # required key reported missing: a message about a key nobody gave.
            raise ValueError(
                f"The override {item!r} sets a key of [{table}], which configuration "
                f"{cfg.name!r} does not have: it is {_learner(data)}, whose tables are "
                f"{', '.join(f'[{t}]' for t in LEARNER_TABLES if t in data)}."
            )
        value = _parse_literal(raw.strip())
        tp, _ = _walk(keys, dotted, data, must_exist=False)
        if isinstance(value, _Bare):
            if tp is not str and tp != str | None:
                raise ValueError(
                    f"The value of override {item!r} is not a TOML literal; quote strings, e.g. "
                    f'{dotted}="{raw.strip()}".'
                )
            value = str(value)
        _set(data, keys, value)
    return config_from_dict(data)


def _set(data: dict[str, Any], keys: list[str], value: Any) -> None:
    """Set ``value`` at a dotted path that :func:`_walk` accepted, adding missing tables."""
    node: Any = data
    for key in keys[:-1]:
        if isinstance(node, list):
            node = node[int(key)]
        else:
            if not isinstance(node.get(key), dict | list):
                node[key] = {}  # a table the dict lacks (or a value an earlier item replaced)
            node = node[key]
    if isinstance(node, list):
        node[int(keys[-1])] = value
    else:
        node[keys[-1]] = value
