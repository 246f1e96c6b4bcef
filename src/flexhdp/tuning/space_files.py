"""Where search spaces come from: TOML files, and the default space shipped with a preset.

A preset's default space is ``flexhdp/presets/spaces/<preset>.toml`` (the schema is in
:mod:`flexhdp.tuning.space`).
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from flexhdp.tuning.space import SearchSpace

__all__ = ["default_space", "list_default_spaces", "load_space"]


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
        if str(path) not in list_default_spaces():
            # Given by name: say what names there are, not that a space should be given.
            raise FileNotFoundError(
                "The 'space' parameter of tune must be a search-space TOML file (*.toml) or "
                f"the name of a default space ({', '.join(list_default_spaces())}). Got "
                f"{str(path)!r} instead, which is neither."
            )
        return default_space(str(path))
    if not p.is_file():
        raise FileNotFoundError(f"The search-space file {str(path)!r} does not exist.")
    return _from_toml(p.read_text(encoding="utf-8"), f"search space {p.name!r}")


def _from_toml(text: str, source: str) -> SearchSpace:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"The {source} is not valid TOML: {exc}") from exc
    return SearchSpace.from_dict(data, source=source)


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
    return _from_toml(resource.read_text(encoding="utf-8"), f"default search space {preset!r}")
