"""The bundled presets (``flexhdp/presets/*.toml``) and loading a configuration from TOML.

The presets are ``paper-sfa`` and ``paper-ffa`` (the paper's Tables 1-2, with the original
implementation's exact values) and ``pendulum``. Errors in a file name it and the table of the
bad value: "The 'gamma' parameter of [agent] of mine.toml must be ...".
"""

from __future__ import annotations

import difflib
import os
import tomllib
import typing
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from flexhdp.config._builder import build
from flexhdp.config.experiment import ExperimentConfig

__all__ = ["list_presets", "load_config"]


def _preset_dir() -> Traversable:
    return resources.files("flexhdp") / "presets"


def list_presets() -> list[str]:
    """Names of the bundled presets, e.g. ``["paper-ffa", "paper-sfa", "pendulum"]``."""
    return sorted(
        p.name[: -len(".toml")]
        for p in _preset_dir().iterdir()
        if p.name.endswith(".toml") and p.is_file()
    )


def load_config(name_or_path: str | Path) -> ExperimentConfig:
    """Load a preset by name (see :func:`list_presets`) or a TOML file by path.

    A file without a ``name`` key is named after its stem.

    Raises
    ------
    ValueError
        If the name is neither a preset nor an existing file, or the content is invalid.
    TypeError
        If ``name_or_path`` is neither a str nor a path (e.g. None).
    """
    text: str
    stem: str
    presets = list_presets()
    if not isinstance(name_or_path, str | os.PathLike):
        raise TypeError(
            f"The 'name_or_path' parameter of load_config must be a preset name "
            f"({', '.join(presets)}) or the path of a TOML file (a str or a path). "
            f"Got {name_or_path!r} ({type(name_or_path).__name__}) instead."
        )
    if isinstance(name_or_path, str) and name_or_path in presets:
        source = f"{name_or_path}.toml"
        text = (_preset_dir() / source).read_text(encoding="utf-8")
        stem = name_or_path
    else:
        path = Path(name_or_path)
        if not path.is_file():
            close = difflib.get_close_matches(str(name_or_path), presets, n=3, cutoff=0.5)
            hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
            raise ValueError(
                f"The 'name_or_path' parameter must be a preset name ({', '.join(presets)}) or "
                f"the path of a TOML file. Got {str(name_or_path)!r} instead.{hint}"
            )
        source = str(path)
        text = path.read_text(encoding="utf-8")
        stem = path.stem
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"Invalid TOML in {name_or_path!s}: {exc}") from exc
    data.setdefault("name", stem)
    return typing.cast(ExperimentConfig, build(ExperimentConfig, data, source))
