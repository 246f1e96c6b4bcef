"""The configuration as a TOML-like dict and back: what result files store and studies compare.

``config_from_dict(config_to_dict(cfg)) == cfg`` for every valid ``cfg``; the dict uses the
TOML keys (``lambda``, not ``lambda_``), lists for tuples and leaves ``None`` values out.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any

from flexhdp.config._builder import build
from flexhdp.config._ranges import toml_key
from flexhdp.config.experiment import ExperimentConfig

__all__ = ["config_from_dict", "config_to_dict", "dump"]


def config_to_dict(cfg: ExperimentConfig) -> dict[str, Any]:
    """The configuration as a TOML-serialisable dict (``None`` fields are left out).

    ``config_from_dict(config_to_dict(cfg)) == cfg`` for every valid ``cfg``.
    """
    return typing.cast(dict[str, Any], dump(cfg))


def dump(obj: Any) -> Any:
    """A configuration value (a dataclass, table, list or scalar) in its TOML-like form."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if v is None:
                continue
            out[toml_key(f)] = dump(v)
        return out
    if isinstance(obj, Mapping):
        return {str(k): dump(v) for k, v in obj.items()}
    if isinstance(obj, tuple | list):
        return [dump(v) for v in obj]
    return obj


def config_from_dict(d: Mapping[str, Any]) -> ExperimentConfig:
    """Build and validate an :class:`ExperimentConfig` from a (TOML-like) dict.

    Raises
    ------
    ValueError
        On an unknown key (with close matches), a missing required key or an invalid value.
    TypeError
        On a value of the wrong type.
    """
    return typing.cast(ExperimentConfig, build(ExperimentConfig, d))
