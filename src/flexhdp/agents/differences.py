"""Which keys of two configurations differ, leaving out the run's sizes.

Continuing a saved agent (``flexhdp train --from``) with a configuration is fine where the
configuration says what the saved one says about the env, the agent and the curriculum; the
run's name, sizes and seeds (:data:`RUN_KEYS`) may differ, as a continued trial has its own.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexhdp.config import ExperimentConfig, config_to_dict

__all__ = ["RUN_KEYS", "config_differences"]

#: Top-level keys that describe a run, not the agent: a continuation may change them.
RUN_KEYS = frozenset(
    {"name", "description", "episodes", "trials", "seed", "record_episodes", "evaluation_interval"}
)


def _flat(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.update(_flat(value, name + "."))
        else:
            out[name] = value
    return out


def config_differences(
    saved: ExperimentConfig, given: ExperimentConfig
) -> list[tuple[str, Any, Any]]:
    """``(dotted key, saved value, given value)`` for every key outside :data:`RUN_KEYS` where
    the two differ (a key one of them lacks has the value None there), sorted by key."""
    a, b = _flat(config_to_dict(saved)), _flat(config_to_dict(given))
    keys = sorted((a.keys() | b.keys()) - RUN_KEYS)
    return [(k, a.get(k), b.get(k)) for k in keys if a.get(k) != b.get(k)]
