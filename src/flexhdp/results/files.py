"""How every results file is written and read: atomically, and never trusted blindly.

Every file is written to a temporary file in the same directory and moved into place with
:func:`os.replace` (:func:`atomic_write`), so a reader (or a study killed at any instant) sees
either the old file or the complete new one, never a partial file. A reader that meets a
truncated or foreign file raises :class:`ResultsFileError`, which names the file (the
:func:`reader` decorator); where the file can be made again, it is set aside
(:func:`set_aside`) with a :class:`DamagedFileWarning`.
"""

from __future__ import annotations

import contextlib
import functools
import gzip
import json
import os
import re
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from flexhdp.results.layout import FIGURES_DIR, TRIALS_DIR

__all__ = [
    "TEMP_FILE",
    "DamagedFileWarning",
    "ResultsFileError",
    "atomic_write",
    "atomic_write_text",
    "read_json",
    "reader",
    "remove_temp_files",
    "set_aside",
    "write_json",
]


class ResultsFileError(ValueError):
    """A results file is truncated, damaged or not in the format flexhdp writes."""


class DamagedFileWarning(UserWarning):
    """A damaged results file was set aside (see :func:`set_aside`) and will be made again."""


_Reader = TypeVar("_Reader", bound=Callable[..., Any])


def reader(what: str) -> Callable[[_Reader], _Reader]:
    """Turn the format errors of a reader of ``path`` into a :class:`ResultsFileError`."""

    def decorate(fn: _Reader) -> _Reader:
        @functools.wraps(fn)
        def read(path: str | os.PathLike[str], *args: Any, **kwargs: Any) -> Any:
            try:
                return fn(path, *args, **kwargs)
            except ResultsFileError:
                raise
            except (
                ValueError,
                KeyError,
                IndexError,
                TypeError,
                EOFError,
                zipfile.BadZipFile,
                gzip.BadGzipFile,
            ) as e:
                raise ResultsFileError(
                    f"'{path}' cannot be read as {what}; it is truncated, damaged or not written "
                    f"by flexhdp ({type(e).__name__}: {e})."
                ) from e

        return read  # type: ignore[return-value]

    return decorate


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[Any]:
    """Open a temporary file next to ``path``; on success move it onto ``path``.

    Parameters
    ----------
    path : path-like
        Final file name. Its directory is created if missing.
    mode : {"wb", "w"}
        Binary or text (UTF-8, ``\\n`` line endings).

    Notes
    -----
    The data is flushed and fsync-ed before :func:`os.replace`, which is atomic on POSIX and
    Windows when source and target are on the same file system (hence the same directory). On an
    exception the temporary file is removed and ``path`` is left untouched. The file gets the
    permissions :func:`open` would have given it (the temporary file is created 0600).
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"The 'mode' parameter of atomic_write must be 'wb' or 'w'. Got {mode!r}.")
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:  # name the file to be written, not the temporary one
        raise type(exc)(exc.errno, exc.strerror, str(target)) from exc
    try:
        if mode == "w":
            handle: Any = open(fd, "w", encoding="utf-8", newline="\n")  # noqa: SIM115
        else:
            handle = open(fd, "wb")  # noqa: SIM115
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp_name, _default_mode())
        os.replace(tmp_name, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        if isinstance(exc, OSError) and exc.filename is None and exc.errno is not None:
            # A write, flush or fsync error (a full disk) names no file: name the target.
            raise type(exc)(exc.errno, exc.strerror, str(target)) from exc
        raise


#: Names of the temporary files of :func:`atomic_write`: ``.<name>.<8 random chars>.tmp``.
TEMP_FILE = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")


def remove_temp_files(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files :func:`atomic_write` left in a results directory.

    A process killed while writing leaves its temporary file behind; it is never a result.
    Only names of the :data:`TEMP_FILE` pattern are removed, in the directories flexhdp writes
    to: the directory itself, ``figures/`` and ``trials/<agent>/``.

    Returns
    -------
    list of Path
        The files removed.
    """
    root = Path(out_dir)
    dirs = [root, root / FIGURES_DIR]
    trials = root / TRIALS_DIR
    if trials.is_dir():
        dirs += sorted(p for p in trials.iterdir() if p.is_dir())
    removed = []
    for d in dirs:
        if not d.is_dir():
            continue
        for p in sorted(d.iterdir()):
            if TEMP_FILE.match(p.name) and p.is_file():
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed


def set_aside(path: str | os.PathLike[str], suffix: str = ".corrupt") -> Path:
    """Rename a damaged file to ``<name>.corrupt`` (``.corrupt.1``, ... if taken); keep it.

    Returns
    -------
    Path
        The new name.
    """
    src = Path(path)
    target = src.with_name(src.name + suffix)
    n = 0
    while target.exists():
        n += 1
        target = src.with_name(f"{src.name}{suffix}.{n}")
    os.replace(src, target)
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_write(path, "w") as fh:
        fh.write(text)


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> None:
    """Write ``data`` as indented, key-sorted JSON, atomically."""
    atomic_write_text(
        path, json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n"
    )


@reader("a JSON object")
def read_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a JSON object written by :func:`write_json`.

    Raises
    ------
    ResultsFileError
        If the file is not a JSON object (e.g. truncated).
    """
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    if not isinstance(data, dict):
        raise ResultsFileError(f"'{path}' does not hold a JSON object.")
    return data


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serialisable")
