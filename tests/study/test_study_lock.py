"""The results directory's lock (flexhdp.results.directory_lock): one writer, stale locks."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings

import pytest

from flexhdp import results
from flexhdp.results import DirectoryLockedError, StaleLockWarning, directory_lock

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="fcntl locks are POSIX")

HOLD = textwrap.dedent(
    """
    import sys, time
    from flexhdp.results import directory_lock
    with directory_lock(sys.argv[1], "flexhdp holder"):
        print("held", flush=True)
        time.sleep(120)
    """
)


@pytest.fixture
def held(tmp_path):
    """A directory whose lock another process holds; yields it and that process."""
    out = tmp_path / "held"
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(out)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ},
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
        yield out, proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)


def test_a_held_directory_is_refused_naming_the_holder(held):
    out, proc = held
    pid = proc.pid
    refused = pytest.raises(DirectoryLockedError, match=rf"PID {pid} \(flexhdp holder\), started")
    with refused, directory_lock(out):
        pass


def test_the_lock_of_a_killed_holder_is_taken_over_with_a_warning(held):
    out, proc = held
    pid = proc.pid
    proc.kill()  # SIGKILL: no clean-up of its own
    proc.wait(timeout=30)
    assert (out / results.LOCK_FILE).is_file()  # left behind by the kill
    stale = pytest.warns(StaleLockWarning, match=rf"PID {pid} \(flexhdp holder\)")
    with stale, directory_lock(out):
        assert f"{os.getpid()} " in (out / results.LOCK_FILE).read_text()
    assert not (out / results.LOCK_FILE).exists()


def test_the_lock_is_reentrant_within_a_process_and_released_at_the_end(tmp_path):
    out = tmp_path / "out"
    with directory_lock(out):
        with directory_lock(out):  # the study runner inside a command that holds it
            (out / "x").write_text("")
        assert (out / results.LOCK_FILE).is_file()
    assert not (out / results.LOCK_FILE).exists() and (out / "x").is_file()


def test_a_directory_the_lock_created_is_removed_when_nothing_was_written(tmp_path):
    out = tmp_path / "new" / "out"
    with pytest.raises(RuntimeError), directory_lock(out):
        raise RuntimeError("refused")
    assert not out.exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no stale-lock warning for a clean directory
        with directory_lock(out):
            pass
