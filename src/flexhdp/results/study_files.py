"""The study's own files: ``config.toml`` (what was run), ``bounds.json`` and
``start_references.json`` (the references).

``config.toml`` holds the resolved configuration of every agent and the study settings (trial
count, root seed, recorded episodes); it identifies a study directory, so a run may resume
into it. ``bounds.json`` caches the task's reference returns (do nothing, PD, optimal control),
which take an optimisation to compute; ``start_references.json`` those from the held-out
starts, one entry per set of starts.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from typing import Any

import tomli_w

from flexhdp import formats
from flexhdp.results.files import atomic_write_text, read_json, reader, write_json

__all__ = [
    "read_bounds",
    "read_start_references",
    "read_study_config",
    "write_bounds",
    "write_start_references",
    "write_study_config",
]

#: The entry of ``start_references.json`` that holds its format's version (beside the entries).
_VERSION_KEY = "format_version"


def write_study_config(path: str | os.PathLike[str], study: Mapping[str, Any]) -> None:
    """Write the resolved study configuration as TOML, atomically.

    Parameters
    ----------
    study : mapping
        ``{"study": {...}, "agents": {name: config_to_dict(cfg), ...}}``; must be TOML
        serialisable (no None).
    """
    atomic_write_text(path, tomli_w.dumps(dict(study)))


@reader("a study configuration (TOML)")
def read_study_config(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a TOML file written by :func:`write_study_config`."""
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def write_bounds(path: str | os.PathLike[str], bounds: Mapping[str, Any]) -> None:
    """Write the task's reference returns (see :mod:`flexhdp.reference`), atomically."""
    write_json(path, bounds)


def read_bounds(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read ``bounds.json``."""
    return read_json(path)


def write_start_references(path: str | os.PathLike[str], entries: Mapping[str, Any]) -> None:
    """Write the references from the held-out starts (one entry per set of starts, keyed by
    its task and ``[evaluation]`` table), with :data:`flexhdp.formats.START_REFERENCES`."""
    write_json(path, {_VERSION_KEY: formats.START_REFERENCES, **entries})


def read_start_references(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The entries of ``start_references.json``: empty where there is no file, or the file is a
    cache of another format version (it is computed again); a file without a version is
    version 1."""
    if not os.path.isfile(path):
        return {}
    entries = dict(read_json(path))
    if entries.pop(_VERSION_KEY, 1) != formats.START_REFERENCES:
        return {}
    return entries
