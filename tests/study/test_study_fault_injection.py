"""Fault injection: a tiny study killed with SIGKILL at 20 random moments, one after another.

Each kill lands somewhere in a run: while Python starts, while the directory is checked and
``config.toml`` written, while a trial runs or its file is written, while the study-wide files
are assembled, or after the run ended. Every restart takes over the stale lock, reuses the
trial files whose identity matches and runs the rest; the directory finally resumed must hold
exactly what an uninterrupted run writes. The moments are drawn uniformly over the duration of
an uninterrupted run of the same command (measured first), from a fixed seed; where each kill
lands still depends on the machine's speed, and the verdict holds wherever it lands.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from study_helpers import TINY, assert_same_study

from flexhdp import results
from flexhdp.cli import main

KILLS = 20
SETS = [x for item in TINY if not item.startswith("episodes=") for x in ("--set", item)]
ARGS = [
    "experiment", "paper-sfa", "--trials", "4", "--episodes", "3", "--seed", "5",
    "--jobs", "1", "--quiet", "--no-report", *SETS,
]  # fmt: skip


def _start(out) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "flexhdp", *ARGS, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the kill reaches everything it started
    )


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups")
def test_a_study_killed_20_times_at_random_resumes_to_the_uninterrupted_files(tmp_path):
    full, killed = tmp_path / "full", tmp_path / "killed"
    t0 = time.monotonic()
    proc = _start(full)
    assert proc.wait(timeout=600) == 0
    duration = time.monotonic() - t0

    rng = np.random.default_rng(30)
    finished_runs = 0
    for delay in rng.uniform(0.0, duration, size=KILLS):
        proc = _start(killed)
        try:
            proc.wait(timeout=float(delay))
            finished_runs += 1  # it ended before its kill: a resume of a complete study
        except subprocess.TimeoutExpired:
            pass
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=60)
        assert proc.returncode in (0, -signal.SIGKILL), proc.returncode
    assert finished_runs < KILLS, "every run ended before its kill: nothing was interrupted"

    assert main([*ARGS, "--out", str(killed)]) == 0
    assert_same_study(full, killed)
    assert not list(killed.rglob("*.tmp"))
    assert not (killed / results.LOCK_FILE).exists()
    assert not list(killed.rglob("*.mismatch")) and not list(killed.rglob("*.corrupt"))


def test_a_run_killed_while_writing_its_first_config_is_not_refused_on_restart(tmp_path):
    """The narrowest moment: the lock taken, ``config.toml``'s temporary file not yet moved."""
    out = tmp_path / "out"
    out.mkdir()
    (out / results.LOCK_FILE).write_text("999999999 2026-01-01T00:00:00+00:00 flexhdp experiment\n")
    (out / ".config.toml.abcd1234.tmp").write_text("[study")
    assert main([*ARGS, "--trials", "1", "--out", str(out)]) == 0
    assert not list(out.rglob("*.tmp")) and not (out / results.LOCK_FILE).exists()
