"""One writer per results directory: an advisory lock held for the whole run.

The check that a directory holds this study and the writes that follow are separate steps; two
runs on the same directory could both pass the check and then mix their files. A run therefore
holds :func:`directory_lock` from before its first check to after its last write. The lock is
an ``fcntl.flock`` on ``<dir>/.flexhdp.lock``, which holds the PID and start time of its
holder. The kernel drops the lock when its holder dies, however it dies (SIGKILL included), so
a lock file left by a killed run is stale by construction: the next run takes it over, with a
:class:`StaleLockWarning` naming the dead holder. A second run while the holder lives is
refused with :class:`DirectoryLockedError`, which names the holder's PID.

A command that runs a study and then writes its report holds the lock across both; the study
runner's own :func:`directory_lock` inside it is then a no-op (the lock is re-entrant within a
process). On a system without ``fcntl`` (Windows) no lock is taken.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import warnings
from collections.abc import Iterator
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK_FILE", "DirectoryLockedError", "StaleLockWarning", "directory_lock"]

#: Name of the lock file inside a results directory.
LOCK_FILE = ".flexhdp.lock"

# The directories this process holds the lock of, and how deep: a nested call is a no-op.
_HELD: dict[Path, int] = {}


class DirectoryLockedError(ValueError):
    """Another live run holds the results directory's lock; nothing was written."""


class StaleLockWarning(UserWarning):
    """The lock file of a run that ended without releasing it (killed) was taken over."""


def _holder(path: Path) -> str:
    """What the lock file says of its holder: ``PID 1234 (flexhdp experiment), started ...``."""
    try:
        text = path.read_text(encoding="utf-8").split(maxsplit=2)
    except OSError:
        text = []
    if not text:
        return "PID unknown"
    shown = f"PID {text[0]}"
    if len(text) > 2:
        shown += f" ({text[2].strip()})"
    return shown + (f", started {text[1]}" if len(text) > 1 else "")


def _open_locked(path: Path) -> int:
    """Open and lock ``path`` without waiting; the descriptor, or raise BlockingIOError."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BaseException:
            os.close(fd)
            raise
        # A holder that released the lock removes the file; if it did so between our open
        # and our lock, we hold a lock on a file nobody else sees: open the new one.
        try:
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


@contextlib.contextmanager
def directory_lock(out_dir: str | os.PathLike[str], owner: str = "flexhdp") -> Iterator[None]:
    """Hold the lock of results directory ``out_dir`` (created if missing) while in the block.

    ``owner`` (the command, e.g. ``"flexhdp experiment"``) is written to the lock file with the
    PID and start time, so that a refused run can say who holds the directory.

    A directory this call creates is removed again on the way out when it is left empty (a
    refused run leaves no trace).

    Raises
    ------
    DirectoryLockedError
        If another live process holds the lock; its message names the holder's PID.

    Warns
    -----
    StaleLockWarning
        When a lock file of a run that no longer holds it was found and taken over.
    """
    out = Path(out_dir)
    key = out.resolve()
    if fcntl is None or key in _HELD:
        _HELD[key] = _HELD.get(key, 0) + 1
        try:
            yield
        finally:
            _HELD[key] -= 1
            if not _HELD[key]:
                del _HELD[key]
        return
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError:
        # Not a directory, or one that cannot be made: nothing can be written there, and the
        # caller's own check or first write names the case.
        yield
        return
    path = out / LOCK_FILE
    left = path.is_file() and path.stat().st_size > 0
    try:
        fd = _open_locked(path)
    except BlockingIOError:
        raise DirectoryLockedError(
            f"The results directory '{out}' is in use by another run ({_holder(path)}). "
            "Nothing was changed; wait for that run to finish (or stop it: a study resumes), "
            "or use another directory (a copy, to look at a running study)."
        ) from None
    if left:
        warnings.warn(
            f"The results directory '{out}' held the lock file of a run that ended without "
            f"releasing it ({_holder(path)}, no longer running); this run took it over.",
            StaleLockWarning,
            stacklevel=3,
        )
    try:
        started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {started} {owner}\n".encode())
        _HELD[key] = 1
        yield
    finally:
        _HELD.pop(key, None)
        # Removed before the unlock: a run that opened it meanwhile sees another inode and
        # retries on a fresh file (see _open_locked).
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()  # only if empty: a refused run leaves nothing
