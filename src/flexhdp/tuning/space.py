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
"""

from __future__ import annotations

import difflib
import math
import tomllib
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from flexhdp.config import ExperimentConfig

__all__ = [
    "Parameter",
    "SearchSpace",
    "default_space",
    "list_default_spaces",
    "load_space",
]

Value = int | float

_PARAMETER_FIELDS = frozenset({"name", "key", "keys", "type", "low", "high", "log"})
_SPACE_FIELDS = frozenset({"description", "parameter"})
_TYPES = ("float", "int")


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
        Inclusive bounds, ``low < high``, in the unit of the configuration value.
    type : {"float", "int"}
        Value type; it must match the type of the configuration value.
    log : bool
        Search ``log10(value)`` uniformly instead of the value (``low > 0`` required).
    """

    name: str
    keys: tuple[str, ...]
    low: Value
    high: Value
    type: str = "float"
    log: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(
                f"The 'name' of a search-space parameter must be a non-empty str. "
                f"Got {self.name!r} instead."
            )
        who = f"search-space parameter {self.name!r}"
        if (
            not isinstance(self.keys, tuple)
            or not self.keys
            or not all(isinstance(k, str) and k for k in self.keys)
        ):
            raise TypeError(
                f"The 'keys' of {who} must be a non-empty list of dotted configuration keys (str). "
                f"Got {self.keys!r} instead."
            )
        if len(set(self.keys)) != len(self.keys):
            raise ValueError(
                f"The 'keys' of {who} must not repeat a key. Got {list(self.keys)!r} instead."
            )
        if self.type not in _TYPES:
            raise ValueError(
                f"The 'type' of {who} must be one of {list(_TYPES)}. Got {self.type!r} instead."
            )
        if not isinstance(self.log, bool):
            raise TypeError(f"The 'log' flag of {who} must be a bool. Got {self.log!r} instead.")
        for bound in ("low", "high"):
            value = getattr(self, bound)
            if self.type == "int" and not _is_int(value):
                raise TypeError(
                    f"The '{bound}' bound of int {who} must be an integer. Got {value!r} instead."
                )
            if self.type == "float" and not _is_real(value):
                raise TypeError(
                    f"The '{bound}' bound of float {who} must be a number. Got {value!r} instead."
                )
            if not math.isfinite(value):
                raise ValueError(
                    f"The '{bound}' bound of {who} must be finite. Got {value!r} instead."
                )
        # Normalise the stored bounds so that equality and the fingerprint do not depend on
        # whether TOML spelled a real bound as an integer.
        cast = int if self.type == "int" else float
        object.__setattr__(self, "low", cast(self.low))
        object.__setattr__(self, "high", cast(self.high))
        if not self.low < self.high:
            raise ValueError(
                f"The bounds of {who} must satisfy low < high. "
                f"Got low={self.low!r}, high={self.high!r} instead."
            )
        if self.log and self.low <= 0:
            raise ValueError(
                f"The 'low' bound of log-scale {who} must be > 0. Got {self.low!r} instead."
            )

    # -- search coordinates ----------------------------------------------------------------

    @property
    def is_library_int(self) -> bool:
        """True when the optimisation library handles the parameter as an integer."""
        return self.type == "int" and not self.log

    @property
    def bounds(self) -> tuple[float, float]:
        """Bounds in search coordinates (``log10`` for a log-scale parameter)."""
        if self.log:
            return (math.log10(self.low), math.log10(self.high))
        return (float(self.low), float(self.high))

    def to_value(self, coordinate: float) -> Value:
        """Map a search coordinate to the configuration value (rounded, clipped to the bounds)."""
        raw = 10.0**coordinate if self.log else float(coordinate)
        if self.type == "int":
            return int(min(max(round(raw), self.low), self.high))
        return float(min(max(raw, self.low), self.high))

    def to_coordinate(self, value: Value) -> float:
        """Map a configuration value to its search coordinate."""
        return math.log10(value) if self.log else float(value)

    def check_value(self, value: object) -> Value:
        """Validate one value of this parameter (from a history file or a start point)."""
        ok = _is_int(value) if self.type == "int" else _is_real(value)
        number = typing.cast(float, value)
        if not ok or not (self.low <= number <= self.high):
            raise ValueError(
                f"The value of search-space parameter {self.name!r} must be "
                f"{'an int' if self.type == 'int' else 'a float'} in "
                f"[{self.low!r}, {self.high!r}]. Got {value!r} instead."
            )
        return int(number) if self.type == "int" else float(number)

    def literal(self, value: Value) -> str:
        """The TOML literal of ``value`` as :func:`flexhdp.config.apply_overrides` parses it."""
        if self.type == "int":
            return str(int(value))
        text = repr(float(value))
        # repr gives "1e-05" or "0.01"; both are valid TOML floats, but "5.0e+16"-style
        # values need a fraction or exponent to stay floats, which repr always provides.
        return text

    def to_dict(self) -> dict[str, Any]:
        """TOML-serialisable form (the inverse of :meth:`SearchSpace.from_dict`)."""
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
            raise ValueError(
                "The 'parameters' of a SearchSpace must be a non-empty sequence of Parameter. "
                f"Got {self.parameters!r} instead."
            )
        seen_names: set[str] = set()
        seen_keys: dict[str, str] = {}
        for p in self.parameters:
            if not isinstance(p, Parameter):
                raise TypeError(
                    "The 'parameters' of a SearchSpace must be Parameter objects. "
                    f"Got {p!r} instead."
                )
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
        unknown = sorted(set(data) - _SPACE_FIELDS)
        if unknown:
            raise ValueError(
                f"The {source} has unknown top-level field(s) {unknown}; expected "
                f"{sorted(_SPACE_FIELDS)}."
            )
        entries = data.get("parameter")
        if not isinstance(entries, list) or not entries:
            raise ValueError(
                f"The {source} must declare at least one [[parameter]] table. "
                f"Got {entries!r} instead."
            )
        parameters = []
        for i, entry in enumerate(entries):
            parameters.append(_parameter_from_dict(entry, where=f"{source}, parameter #{i + 1}"))
        description = data.get("description", "")
        if not isinstance(description, str):
            raise TypeError(
                f"The 'description' of the {source} must be a str. Got {description!r} instead."
            )
        return cls(tuple(parameters), description)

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
        from flexhdp.config import apply_overrides

        return apply_overrides(config, self.overrides(params))

    def values_in(self, config: ExperimentConfig) -> dict[str, Value] | None:
        """The assignment a configuration currently has, or None if it lies outside the space.

        A parameter with several keys must have the same value at all of them.
        """
        from flexhdp.config import config_to_dict

        data = config_to_dict(config)
        out: dict[str, Value] = {}
        for p in self.parameters:
            values = {repr(_lookup(data, key)) for key in p.keys}
            if len(values) != 1:
                return None
            value = _lookup(data, p.keys[0])
            try:
                out[p.name] = p.check_value(value)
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
        from flexhdp.config import apply_overrides, config_to_dict

        data = config_to_dict(config)
        for p in self.parameters:
            for key in p.keys:
                current = _lookup(data, key)
                if current is not _MISSING:
                    _check_type(p, key, current)
                for bound in (p.low, p.high):
                    try:
                        apply_overrides(config, [f"{key}={p.literal(bound)}"])
                    except (ValueError, TypeError, KeyError) as exc:
                        raise type(exc)(
                            f"The key {key!r} of search-space parameter {p.name!r} cannot be set "
                            f"to {bound!r} in config {getattr(config, 'name', '?')!r}: {exc}"
                        ) from exc
                if current is _MISSING:
                    # apply_overrides accepted the key, yet it is not in the serialised
                    # config: read the value back to check its type.
                    applied = config_to_dict(apply_overrides(config, [f"{key}={p.literal(p.low)}"]))
                    value = _lookup(applied, key)
                    if value is not _MISSING:
                        _check_type(p, key, value)


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING: Any = _Missing()


def _lookup(data: Any, key: str) -> Any:
    """Value at a dotted key in nested dicts and lists (integer parts index lists)."""
    node = data
    for part in key.split("."):
        if isinstance(node, Mapping) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return _MISSING
    return node


def _check_type(p: Parameter, key: str, current: object) -> None:
    if p.type == "int" and not _is_int(current):
        raise TypeError(
            f"The search-space parameter {p.name!r} is declared type 'int', but the config "
            f"value at {key!r} is {current!r} ({type(current).__name__}); declare type 'float'."
        )
    if p.type == "float" and not (isinstance(current, float | np.floating)):
        raise TypeError(
            f"The search-space parameter {p.name!r} is declared type 'float', but the config "
            f"value at {key!r} is {current!r} ({type(current).__name__}); declare type 'int'."
            if _is_int(current)
            else f"The search-space parameter {p.name!r} is declared type 'float', but the "
            f"config value at {key!r} is {current!r} ({type(current).__name__}), not a number."
        )


def _parameter_from_dict(entry: object, *, where: str) -> Parameter:
    if not isinstance(entry, Mapping):
        raise TypeError(f"The {where} must be a TOML table. Got {entry!r} instead.")
    unknown = sorted(set(entry) - _PARAMETER_FIELDS)
    if unknown:
        close = {u: difflib.get_close_matches(u, sorted(_PARAMETER_FIELDS), n=1) for u in unknown}
        hint = ", ".join(
            f"{u!r} (did you mean {c[0]!r}?)" if c else repr(u) for u, c in close.items()
        )
        raise ValueError(
            f"The {where} has unknown field(s) {hint}; expected {sorted(_PARAMETER_FIELDS)}."
        )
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
    keys = tuple(keys_raw)
    name = entry.get("name")
    if name is None:
        if len(keys) != 1:
            raise ValueError(f"The {where} sets several keys and must therefore have a 'name'.")
        name = keys[0]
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


def load_space(path: str | Path) -> SearchSpace:
    """Load a search space from a TOML file, or a default space by preset name.

    Parameters
    ----------
    path : str or Path
        A ``.toml`` file, or the name of a preset with a default space (``"paper-ffa"``).

    Raises
    ------
    FileNotFoundError
        When neither a file nor a default space of that name exists.
    """
    p = Path(path)
    if p.suffix != ".toml" and not p.exists():
        return default_space(str(path))
    if not p.is_file():
        raise FileNotFoundError(f"The search-space file {str(path)!r} does not exist.")
    with p.open("rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(
                f"The search-space file {str(path)!r} is not valid TOML: {exc}"
            ) from exc
    return SearchSpace.from_dict(data, source=f"search space {p.name!r}")


def _spaces_dir() -> Any:
    return resources.files("flexhdp").joinpath("presets", "spaces")


def list_default_spaces() -> list[str]:
    """Names of the presets that have a default search space."""
    return sorted(
        entry.name.removesuffix(".toml")
        for entry in _spaces_dir().iterdir()
        if entry.name.endswith(".toml")
    )


def default_space(preset: str) -> SearchSpace:
    """The default search space shipped for a preset (``presets/spaces/<preset>.toml``).

    Raises
    ------
    FileNotFoundError
        Naming the presets that do have a default space.
    """
    resource = _spaces_dir().joinpath(preset + ".toml")
    if not resource.is_file():
        raise FileNotFoundError(
            f"There is no default search space for {preset!r}; give one with --space. "
            f"Default spaces exist for {list_default_spaces()}."
        )
    data = tomllib.loads(resource.read_text(encoding="utf-8"))
    return SearchSpace.from_dict(data, source=f"default search space {preset!r}")
