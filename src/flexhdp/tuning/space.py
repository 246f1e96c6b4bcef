"""Search spaces for the Bayesian optimisation of the learning parameters (paper Section V.C).

A search space declares which configuration values the optimiser may change, within which
bounds, as integers or reals, and whether a value is searched on a logarithmic scale. Each
parameter names one or more dotted configuration keys, exactly as
:func:`flexhdp.config.apply_overrides` accepts them; a parameter with several keys sets all of
them to the same value, which is how Table 2 of the paper ties the actor's and the critic's
memory sizes and insertion tolerances together.

The optimiser works in *search coordinates*: the value itself for a linear parameter and
``log10(value)`` for a logarithmic one. Integer parameters on a linear scale are handed to the
optimisation library as integer parameters (it rounds them inside its kernel); logarithmic
integers are searched as reals in ``log10`` space and rounded to the nearest integer before use.

A space is written in TOML as an array of ``[[parameter]]`` tables::

    description = "Learning parameters of the flexible agent"

    [[parameter]]
    name = "alpha_actor"             # optional when there is one key; defaults to the key
    keys = ["agent.alpha_actor"]     # or: key = "agent.alpha_actor"
    type = "float"                   # "float" (default) or "int"
    low = 0.01
    high = 1.0
    log = true                       # optional, default false

    [[parameter]]
    key = "agent.extrapolation"      # a switch: one of a few named settings
    type = "choice"
    choices = ["linear", "nearest"]

A ``"choice"`` parameter has no bounds. Its search coordinate is the index of the choice, and the
optimisation library encodes it one-hot (``bayes_opt``'s categorical parameter), so the Gaussian
process assumes no order among the choices.
"""

from __future__ import annotations

import difflib
import json
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_bool, check_choice, check_int, check_name, check_real, fail
from flexhdp.config import ExperimentConfig, apply_overrides, lookup

__all__ = ["Parameter", "SearchSpace"]

Value = int | float | str
Bound = int | float

_PARAMETER_FIELDS = frozenset({"name", "key", "keys", "type", "low", "high", "log", "choices"})
_SPACE_FIELDS = frozenset({"description", "parameter"})
_TYPES = ("float", "int", "choice")


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _is_real(value: object) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


@dataclass(frozen=True)
class Parameter:
    """One searched value, applied to one or more configuration keys.

    Parameters
    ----------
    name : str
        Label used in the history file, the optimiser and the plots.
    keys : tuple of str
        Dotted configuration keys that all receive the searched value.
    low, high : int or float
        Inclusive bounds, ``low < high``, in the unit of the configuration value. For a
        ``"choice"`` they are the first and last index, ``0`` and ``len(choices) - 1``.
    type : {"float", "int", "choice"}
        Value type; it must match the type of the configuration value (a str for a choice).
    log : bool
        Search ``log10(value)`` uniformly instead of the value (``low > 0`` required).
    choices : tuple of str
        The settings of a ``"choice"`` parameter (at least two, distinct); empty otherwise.
    """

    name: str
    keys: tuple[str, ...]
    low: Bound
    high: Bound
    type: str = "float"
    log: bool = False
    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check_name(self.name, "name", "a search-space parameter")
        who = f"search-space parameter {self.name!r}"
        if (
            not isinstance(self.keys, tuple)
            or not self.keys
            or not all(isinstance(k, str) and k for k in self.keys)
        ):
            fail(
                "keys",
                who,
                "a non-empty list of dotted configuration keys (str)",
                self.keys,
                TypeError,
            )
        if len(set(self.keys)) != len(self.keys):
            fail("keys", who, "a list without a repeated key", list(self.keys))
        check_choice(self.type, "type", who, _TYPES)
        object.__setattr__(self, "log", check_bool(self.log, "log", who))
        if self.type == "choice":
            self._check_choices(who)
        elif self.choices:
            fail("choices", who, "no choices unless type = 'choice'", list(self.choices))
        # The checks return plain ints or floats, so equality and the fingerprint do not depend
        # on whether TOML spelled a real bound as an integer.
        for bound in ("low", "high"):
            value = getattr(self, bound)
            checked = (
                check_int(value, bound, who)
                if self.type in ("int", "choice")
                else check_real(value, bound, who)
            )
            object.__setattr__(self, bound, checked)
        if not self.low < self.high:
            fail("high", who, f"greater than its 'low' bound {self.low!r}", self.high)
        if self.log and self.low <= 0:
            fail("low", who, "> 0 on a log scale", self.low)

    def _check_choices(self, who: str) -> None:
        choices = self.choices
        if (
            not isinstance(choices, tuple)
            or len(choices) < 2
            or not all(isinstance(c, str) and c for c in choices)
            or len(set(choices)) != len(choices)
        ):
            fail("choices", who, "a list of at least two distinct non-empty str", choices)
        if self.log:
            fail("log", who, "false for a 'choice' parameter", self.log)
        if (self.low, self.high) != (0, len(choices) - 1):
            fail("low", who, f"the index bounds (0, {len(choices) - 1})", (self.low, self.high))

    # -- search coordinates ----------------------------------------------------------------

    @property
    def is_library_int(self) -> bool:
        """True when the optimisation library handles the parameter as an integer."""
        return self.type == "int" and not self.log

    @property
    def is_choice(self) -> bool:
        """True for a ``"choice"`` parameter (categorical in the optimisation library)."""
        return self.type == "choice"

    @property
    def bounds(self) -> tuple[float, float]:
        """Bounds in search coordinates (``log10`` for a log-scale parameter)."""
        if self.log:
            return (math.log10(self.low), math.log10(self.high))
        return (float(self.low), float(self.high))

    def to_value(self, coordinate: float) -> Value:
        """Map a search coordinate to the configuration value (rounded, clipped to the bounds)."""
        raw = 10.0**coordinate if self.log else float(coordinate)
        if self.is_choice:
            return self.choices[int(min(max(round(raw), 0), len(self.choices) - 1))]
        if self.type == "int":
            return int(min(max(round(raw), self.low), self.high))
        return float(min(max(raw, self.low), self.high))

    def to_coordinate(self, value: Value) -> float:
        """Map a configuration value to its search coordinate."""
        if self.is_choice:
            return float(self.choices.index(str(value)))
        return math.log10(float(value)) if self.log else float(value)

    def check_value(self, value: object) -> Value:
        """Validate one value of this parameter (from a history file or a start point)."""
        if self.is_choice:
            if not isinstance(value, str) or value not in self.choices:
                fail(self.name, "the search space", f"one of {list(self.choices)}", value)
            return str(value)
        ok = _is_int(value) if self.type == "int" else _is_real(value)
        number = typing.cast(float, value)
        if not ok or not (self.low <= number <= self.high):
            kind = "an int" if self.type == "int" else "a float"
            fail(self.name, "the search space", f"{kind} in [{self.low!r}, {self.high!r}]", value)
        return int(number) if self.type == "int" else float(number)

    def literal(self, value: Value) -> str:
        """The TOML literal of ``value`` as :func:`flexhdp.config.apply_overrides` parses it."""
        # The repr of a float always has a fraction or an exponent ("0.01", "1e-05"), so TOML
        # reads it back as the same float, never as an int.
        if self.is_choice:
            return json.dumps(str(value))  # a TOML basic string for these plain names
        return str(int(value)) if self.type == "int" else repr(float(value))

    def to_dict(self) -> dict[str, Any]:
        """TOML-serialisable form (the inverse of :meth:`SearchSpace.from_dict`)."""
        if self.is_choice:
            return {
                "name": self.name,
                "keys": list(self.keys),
                "type": self.type,
                "choices": list(self.choices),
            }
        return {
            "name": self.name,
            "keys": list(self.keys),
            "type": self.type,
            "low": self.low,
            "high": self.high,
            "log": self.log,
        }


@dataclass(frozen=True)
class SearchSpace:
    """An ordered set of :class:`Parameter` with distinct names and distinct keys.

    Parameters
    ----------
    parameters : tuple of Parameter
        The searched parameters, in the order of the search coordinates.
    description : str
        Free text shown in the summaries.
    """

    parameters: tuple[Parameter, ...]
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.parameters, tuple) or not self.parameters:
            fail("parameters", "SearchSpace", "a non-empty tuple of Parameter", self.parameters)
        seen_names: set[str] = set()
        seen_keys: dict[str, str] = {}
        for p in self.parameters:
            if not isinstance(p, Parameter):
                fail("parameters", "SearchSpace", "a tuple of Parameter", p, TypeError)
            if p.name in seen_names:
                raise ValueError(
                    f"The name of search-space parameter {p.name!r} must be unique. "
                    f"Got it twice instead."
                )
            seen_names.add(p.name)
            for key in p.keys:
                if key in seen_keys:
                    raise ValueError(
                        f"The key {key!r} of search-space parameter {p.name!r} is already set by "
                        f"parameter {seen_keys[key]!r}; each key may be searched only once."
                    )
                seen_keys[key] = p.name

    # -- construction ----------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "search space") -> SearchSpace:
        """Build a space from its TOML table (see the module docstring for the schema)."""
        if not isinstance(data, Mapping):
            raise TypeError(f"The {source} must be a TOML table. Got {type(data).__name__}.")
        _reject_unknown_fields(data, _SPACE_FIELDS, f"The {source}")
        entries = data.get("parameter")
        if not isinstance(entries, list) or not entries:
            raise ValueError(
                f"The {source} must declare at least one [[parameter]] table. "
                f"Got {entries!r} instead."
            )
        parameters = tuple(
            _parameter_from_dict(entry, where=f"{source}, parameter #{i + 1}")
            for i, entry in enumerate(entries)
        )
        description = data.get("description", "")
        if not isinstance(description, str):
            fail("description", f"the {source}", "a str", description, TypeError)
        return cls(parameters, description)

    def to_dict(self) -> dict[str, Any]:
        """TOML-serialisable form; ``SearchSpace.from_dict(s.to_dict()) == s``."""
        return {
            "description": self.description,
            "parameter": [p.to_dict() for p in self.parameters],
        }

    # -- access ----------------------------------------------------------------------------

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names in search-coordinate order."""
        return tuple(p.name for p in self.parameters)

    def __len__(self) -> int:
        return len(self.parameters)

    def __getitem__(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def bounds(self) -> NDArray[np.float64]:
        """Bounds in search coordinates, shape (n_parameters, 2)."""
        return np.array([p.bounds for p in self.parameters], dtype=np.float64)

    def check_params(self, params: Mapping[str, object]) -> dict[str, Value]:
        """Validate a full assignment ``{name: value}`` and return it in space order."""
        missing = [n for n in self.names if n not in params]
        extra = sorted(set(params) - set(self.names))
        if missing or extra:
            raise ValueError(
                f"The parameter assignment must give exactly the names {list(self.names)}. "
                f"Missing {missing}, unexpected {extra}."
            )
        return {p.name: p.check_value(params[p.name]) for p in self.parameters}

    def to_coordinates(self, params: Mapping[str, Value]) -> NDArray[np.float64]:
        """Search coordinates of an assignment, shape (n_parameters,)."""
        return np.array([p.to_coordinate(params[p.name]) for p in self.parameters])

    def from_coordinates(self, x: Sequence[float] | NDArray[np.float64]) -> dict[str, Value]:
        """Assignment for search coordinates ``x`` (shape (n_parameters,)), rounded and clipped."""
        return {p.name: p.to_value(float(u)) for p, u in zip(self.parameters, x, strict=True)}

    def overrides(self, params: Mapping[str, Value]) -> list[str]:
        """``key=literal`` strings for :func:`flexhdp.config.apply_overrides`."""
        return [f"{key}={p.literal(params[p.name])}" for p in self.parameters for key in p.keys]

    def apply(self, config: ExperimentConfig, params: Mapping[str, Value]) -> ExperimentConfig:
        """The configuration with the assignment ``params`` applied."""
        return apply_overrides(config, self.overrides(params))

    def config_values(self, config: ExperimentConfig) -> dict[str, tuple[Any, ...]]:
        """The values ``config`` has at the keys of each parameter (None where it has none)."""
        return {p.name: tuple(_value_at(config, key) for key in p.keys) for p in self.parameters}

    def values_in(self, config: ExperimentConfig) -> dict[str, Value] | None:
        """The assignment a configuration currently has, or None if it lies outside the space.

        A parameter with several keys must have the same value at all of them.
        """
        out: dict[str, Value] = {}
        for p, values in zip(self.parameters, self.config_values(config).values(), strict=True):
            if len({repr(v) for v in values}) != 1:
                return None
            try:
                out[p.name] = p.check_value(values[0])
            except ValueError:
                return None
        return out

    def validate_for(self, config: ExperimentConfig) -> None:
        """Check that every key exists in ``config`` with the declared type, before any training.

        Both bounds of every parameter are applied with
        :func:`flexhdp.config.apply_overrides`, so a key it does not know, or a value its type
        checks reject, fails here with an error naming the parameter.

        Raises
        ------
        ValueError, TypeError
            Naming the parameter, the key and what was expected.
        """
        for p in self.parameters:
            for key in p.keys:
                current = _value_at(config, key)
                if current is not None:
                    # Before a bound is applied: a float bound at an int key would fail there
                    # without saying that the declared type is what is wrong.
                    _check_type(p, key, current)
                for bound in p.choices or (p.low, p.high):
                    try:
                        applied = apply_overrides(config, [f"{key}={p.literal(bound)}"])
                    except (ValueError, TypeError, KeyError) as exc:
                        raise type(exc)(
                            f"The key {key!r} of search-space parameter {p.name!r} cannot be set "
                            f"to {bound!r} in config {config.name!r}: {exc}"
                        ) from exc
                    # A key the config leaves unset takes its type from the applied value.
                    _check_type(p, key, lookup(applied, key))


def _value_at(config: ExperimentConfig, key: str) -> Any:
    """The value at a dotted key; None where the config has none (an unset option, a table entry
    it lacks, or an unknown key, which :meth:`SearchSpace.validate_for` reports)."""
    try:
        return lookup(config, key)
    except ValueError:
        return None


def _check_type(p: Parameter, key: str, value: object) -> None:
    """The declared type of ``p`` must be the type of the config's value at ``key``."""
    who = f"search-space parameter {p.name!r}"
    if isinstance(value, str):
        held = "choice"
    elif _is_int(value):
        held = "int"
    elif isinstance(value, float | np.floating):
        held = "float"
    else:
        fail("keys", who, "keys of numeric or str configuration values", key, TypeError)
    if held != p.type:
        fail("type", who, f"{held!r}, the type of {key!r} = {value!r}", p.type, TypeError)


def _reject_unknown_fields(table: Mapping[str, Any], known: frozenset[str], where: str) -> None:
    """ValueError naming the unknown fields of a TOML table, with close matches."""
    unknown = sorted(set(table) - known)
    if unknown:
        hints = []
        for u in unknown:
            close = difflib.get_close_matches(u, sorted(known), n=1)
            hints.append(f"{u!r} (did you mean {close[0]!r}?)" if close else repr(u))
        raise ValueError(
            f"{where} has unknown field(s) {', '.join(hints)}; expected {sorted(known)}."
        )


def _parameter_from_dict(entry: object, *, where: str) -> Parameter:
    """A ``[[parameter]]`` table of a space file: its keys and name, then a choice's settings
    or a number's bounds."""
    if not isinstance(entry, Mapping):
        raise TypeError(f"The {where} must be a TOML table. Got {entry!r} instead.")
    _reject_unknown_fields(entry, _PARAMETER_FIELDS, f"The {where}")
    keys = _keys_from_dict(entry, where)
    name = entry.get("name")
    if name is None:
        if len(keys) != 1:
            raise ValueError(f"The {where} sets several keys and must therefore have a 'name'.")
        name = keys[0]
    if entry.get("type") == "choice":
        return _choice_from_dict(entry, where, name, keys)
    if "choices" in entry:
        raise ValueError(f"The {where} ({name!r}) takes 'choices' only with type = 'choice'.")
    for field in ("low", "high"):
        if field not in entry:
            raise ValueError(f"The {where} ({name!r}) must give the bound {field!r}.")
    return Parameter(
        name=name,
        keys=keys,
        low=entry["low"],
        high=entry["high"],
        type=entry.get("type", "float"),
        log=entry.get("log", False),
    )


def _keys_from_dict(entry: Mapping[str, Any], where: str) -> tuple[Any, ...]:
    """The configuration keys a parameter sets: ``key`` (one) or ``keys`` (a list), not both."""
    if "key" in entry and "keys" in entry:
        raise ValueError(f"The {where} must give either 'key' or 'keys', not both.")
    if "key" in entry:
        keys_raw: object = [entry["key"]]
    elif "keys" in entry:
        keys_raw = entry["keys"]
    else:
        raise ValueError(f"The {where} must give the configuration key(s) as 'key' or 'keys'.")
    if isinstance(keys_raw, str):
        keys_raw = [keys_raw]
    if not isinstance(keys_raw, list):
        raise TypeError(f"The 'keys' of the {where} must be a list of str. Got {keys_raw!r}.")
    return tuple(keys_raw)


def _choice_from_dict(
    entry: Mapping[str, Any], where: str, name: Any, keys: tuple[Any, ...]
) -> Parameter:
    """A ``type = "choice"`` parameter: its ``choices``, and no bounds or log scale."""
    for field in ("low", "high", "log"):
        if field in entry:
            raise ValueError(
                f"The {where} ({name!r}) is a 'choice' and takes 'choices', not {field!r}."
            )
    choices_raw = entry.get("choices")
    if not isinstance(choices_raw, list):
        raise ValueError(
            f"The {where} ({name!r}) must give its settings as 'choices', a list of str. "
            f"Got {choices_raw!r} instead."
        )
    return Parameter(
        name=name,
        keys=keys,
        low=0,
        high=max(len(choices_raw) - 1, 0),
        type="choice",
        choices=tuple(choices_raw),
    )
