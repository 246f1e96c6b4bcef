"""A study killed with SIGKILL and started again ends with the files of an uninterrupted run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from study_helpers import assert_same_study

from flexhdp import results
from flexhdp.cli import main

TRIALS = 6
ARGS = [
    "experiment",
    "paper-ffa",
    "--trials",
    str(TRIALS),
    "--episodes",
    "25",
    "--seed",
    "11",
    "--no-report",
]


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups")
def test_sigkill_then_resume_gives_the_files_of_an_uninterrupted_run(tmp_path):
    killed, full = tmp_path / "killed", tmp_path / "full"
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexhdp", *ARGS, "--jobs", "2", "--out", str(killed), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the kill reaches the workers too
    )
    trial_dir = killed / results.TRIALS_DIR / "paper-ffa"
    deadline = time.monotonic() + 180
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if trial_dir.is_dir() and len(list(trial_dir.glob("trial-*.npz"))) >= 2:
                break
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    done = sorted(p.name for p in trial_dir.glob("trial-*.npz"))
    assert 2 <= len(done) < TRIALS, f"the kill came too late or too early: {done}"
    assert not (killed / results.MANIFEST).exists()

    assert main([*ARGS, "--jobs", "1", "--out", str(killed), "--quiet"]) == 0
    manifest = results.read_json(killed / results.MANIFEST)
    assert manifest["timings"]["sessions"][-1]["trials_reused"] == len(done)
    assert main([*ARGS, "--jobs", "1", "--out", str(full), "--quiet"]) == 0
    assert_same_study(full, killed)
    leftovers = [p for p in killed.rglob("*.tmp")]
    assert not leftovers
