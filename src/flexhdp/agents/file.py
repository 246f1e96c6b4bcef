"""The saved-agent file: one ``.npz`` archive of float64 arrays and a JSON header, no pickle.

The archive (numpy's ``savez_compressed``, a zip of ``.npy`` files) holds the arrays by name
and one more entry, ``header``: the UTF-8 bytes of a JSON object (as Python's :mod:`json`
writes it, so NaN and infinity read back) with at least

- ``"format"``: :data:`FORMAT`, which tells a flexhdp agent from any other npz file;
- ``"format_version"``: :data:`FORMAT_VERSION`, the layout of the rest; a file of another
  version is refused with both versions named, never read by guess;
- ``"flexhdp_version"``: the version that wrote it (information only).

It is read with ``allow_pickle=False``: loading a file runs no code from it. What the header and
arrays hold is :mod:`flexhdp.agents.checkpoint`'s business (docs/agent.md, "Keeping a trained
agent", lists every entry). A file that is not a zip, is truncated, lacks the header or holds
another format raises :class:`AgentFileError`, a
:class:`~flexhdp.results.ResultsFileError` naming the path (exit code 3 on the command line).
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp import formats
from flexhdp._version import __version__
from flexhdp.results.files import ResultsFileError, atomic_write

__all__ = ["FORMAT", "FORMAT_VERSION", "AgentFileError", "read_agent_file", "write_agent_file"]

#: The ``format`` entry of every saved agent's header.
FORMAT = "flexhdp-agent"
#: The layout this version writes and reads.
FORMAT_VERSION = formats.SAVED_AGENT
_HEADER = "header"


class AgentFileError(ResultsFileError):
    """A saved-agent file is missing, truncated, damaged, foreign or of another format version."""


def _default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    raise TypeError(f"{type(obj).__name__} is not a JSON value")


def write_agent_file(
    path: str | os.PathLike[str], header: dict[str, Any], arrays: dict[str, np.ndarray]
) -> Path:
    """Write ``header`` (JSON values) and ``arrays`` to ``path`` atomically; returns the path.

    The format entries are added to the header. Its directory is created if missing.
    """
    full = {"format": FORMAT, "format_version": FORMAT_VERSION, "flexhdp_version": __version__}
    text = json.dumps({**full, **header}, default=_default, sort_keys=True)
    entries = {name: np.ascontiguousarray(a) for name, a in arrays.items()}
    if _HEADER in entries:
        raise ValueError(f"an array may not be named {_HEADER!r}")
    entries[_HEADER] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    target = Path(path)
    with atomic_write(target) as f:
        np.savez_compressed(f, **entries)  # type: ignore[arg-type]
    return target


def read_agent_file(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and arrays of the saved agent at ``path``.

    Raises
    ------
    AgentFileError
        If the file cannot be read as a saved agent of :data:`FORMAT_VERSION` (the message
        names the path; for another version, both versions).
    FileNotFoundError, OSError
        If the file cannot be opened.
    """
    what = "a saved flexhdp agent"
    if Path(path).is_file() and not zipfile.is_zipfile(path):
        raise AgentFileError(f"'{path}' is not {what}: it is not an npz archive.")
    try:
        with np.load(path, allow_pickle=False) as z:
            if _HEADER not in z.files:
                raise AgentFileError(
                    f"'{path}' is not {what}: it has no '{_HEADER}' entry (an npz file of "
                    "something else?)."
                )
            header = json.loads(z[_HEADER].tobytes().decode("utf-8"))
            if not isinstance(header, dict) or header.get("format") != FORMAT:
                raise AgentFileError(f"'{path}' is not {what}: its header names no {FORMAT!r}.")
            version = header.get("format_version")
            if version != FORMAT_VERSION:
                raise AgentFileError(
                    f"'{path}' is a saved agent of format version {version!r} (written by "
                    f"flexhdp {header.get('flexhdp_version', '?')}); this flexhdp "
                    f"({__version__}) reads format version {FORMAT_VERSION}."
                )
            arrays = {name: z[name] for name in z.files if name != _HEADER}
    except AgentFileError:
        raise
    except (ValueError, KeyError, EOFError, zlib.error, zipfile.BadZipFile) as exc:
        raise AgentFileError(
            f"'{path}' cannot be read as {what}; it is truncated, damaged or not written by "
            f"flexhdp ({type(exc).__name__}: {exc})."
        ) from exc
    return header, arrays
