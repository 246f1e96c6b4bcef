"""Baselines through the study runner: dispatch, results files, workers, resume, the CLI.

A smoke study of a few hundred env steps in all; every check is exact by construction.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip(
    "stable_baselines3", reason="the baselines need the [baselines] extra (stable-baselines3)"
)

from baselines_helpers import (
    TINY,
    assert_dask_matches_local,
    assert_same_results,
    tiny_config,
    tiny_ffa,
)

from flexhdp import results
from flexhdp.baselines import run_baseline_trial
from flexhdp.cli import main
from flexhdp.experiment import StudyMismatchError, run_study, trial_seeds
from flexhdp.results import CURVE_COLUMNS

SMOKE = [
    *(f"--set={o}" for o in TINY if not o.startswith("episodes")),
    "--set=baseline.hyperparameters.learning_starts=10",
    "--set=baseline.hyperparameters.batch_size=16",
    "--set=baseline.hyperparameters.buffer_size=1000",
]


def test_study_of_mlac_and_baseline_dispatches_each_to_its_trial(tmp_path: Path) -> None:
    sac = tiny_config("SAC")
    configs = {"sac": sac, "ffa": tiny_ffa()}
    summary = run_study(configs, tmp_path, trials=2, root_seed=3, n_jobs=1, progress=False)
    assert summary.complete and summary.n_run == 4
    curves = results.read_curves(tmp_path / results.CURVES)
    assert tuple(curves.columns) == CURVE_COLUMNS
    assert curves.agents == ["sac", "ffa"]
    rows = curves.columns["agent"] == "sac"
    assert int(rows.sum()) == 2 * sac.episodes
    assert np.all(np.isfinite(curves.columns["greedy_return"][rows]))
    assert np.all(curves.columns["actor_size"][rows] == -1)  # no memories: empty cells
    assert np.all(curves.columns["actor_size"][~rows] > 0)
    seeds = trial_seeds(3, list(configs), 2)
    for t in range(2):
        record = results.read_trial(results.trial_path(tmp_path, "sac", t))
        assert_same_results(
            record, run_baseline_trial(sac, seeds[("sac", t)], record_episodes=(1, 3))
        )
    manifest = results.read_json(tmp_path / results.MANIFEST)
    assert manifest["status"] == "complete" and manifest["counts"]["succeeded"] == 4
    assert [f["agent"] for f in manifest["flights"]] == ["sac", "ffa"]


def test_one_and_two_workers_give_the_same_files(tmp_path: Path) -> None:
    configs = {"sac": tiny_config("SAC")}
    one, two = tmp_path / "one", tmp_path / "two"
    run_study(configs, one, trials=2, root_seed=4, n_jobs=1, progress=False)
    run_study(configs, two, trials=2, root_seed=4, n_jobs=2, progress=False)
    for t in range(2):
        assert_same_results(
            results.read_trial(results.trial_path(one, "sac", t)),
            results.read_trial(results.trial_path(two, "sac", t)),
        )
    assert (one / results.CONFIG).read_bytes() == (two / results.CONFIG).read_bytes()


def test_a_bad_baseline_is_refused_before_anything_is_written(tmp_path: Path) -> None:
    bad = tiny_config("SAC", "baseline.hyperparameters.gama=0.9")
    with pytest.raises(ValueError, match=r"^Agent 'sac': The 'hyperparameters' .*'gamma'"):
        run_study({"sac": bad}, tmp_path / "out", trials=1, root_seed=0, progress=False)
    assert not (tmp_path / "out").exists()
    other = tiny_config("SAC", "baseline.hyperparameters.learning_rate=0.001")
    run_study({"sac": tiny_config("SAC")}, tmp_path / "ok", trials=1, root_seed=0, progress=False)
    with pytest.raises(StudyMismatchError, match=r"learning_rate"):
        run_study({"sac": other}, tmp_path / "ok", trials=1, root_seed=0, progress=False)


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups")
def test_cli_smoke_study_killed_and_resumed_gives_the_files_of_an_uninterrupted_run(
    tmp_path: Path,
) -> None:
    args = ["experiment", "sac-default", "--trials", "3", "--episodes", "3", *SMOKE, "--quiet"]
    killed, full = tmp_path / "killed", tmp_path / "full"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "flexhdp",
            *args,
            "--jobs",
            "1",
            "--no-report",
            "--out",
            str(killed),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    trial_dir = killed / results.TRIALS_DIR / "sac-default"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list(trial_dir.glob("trial-*.npz"))) >= 1:
                break
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    done = sorted(p.name for p in trial_dir.glob("trial-*.npz"))
    assert 1 <= len(done) < 3, f"the kill came too late or too early: {done}"
    assert main([*args, "--jobs", "1", "--no-report", "--out", str(killed)]) == 0
    manifest = results.read_json(killed / results.MANIFEST)
    assert manifest["timings"]["sessions"][-1]["trials_reused"] == len(done)
    # the uninterrupted run, with the report and figures
    assert main([*args, "--jobs", "1", "--out", str(full)]) == 0
    for t in range(3):
        assert_same_results(
            results.read_trial(results.trial_path(killed, "sac-default", t)),
            results.read_trial(results.trial_path(full, "sac-default", t)),
        )
    report = (full / "report.md").read_text()
    assert "| sac-default | 3 (0) |" in report
    assert (full / "figures" / "learning_curve_sac-default.png").is_file()
    curves = results.read_curves(full / results.CURVES).columns
    assert len(curves["agent"]) == 3 * 3 and np.all(np.isfinite(curves["greedy_return"]))


def test_reproduce_with_baselines_runs_the_paper_agents_and_each_baselines_own_trials(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tomli_w

    from flexhdp.cli import study as cli_study
    from flexhdp.config import config_to_dict

    monkeypatch.setattr(cli_study, "REPRODUCE_TRIALS", 2)
    sac = config_to_dict(tiny_config("SAC", "name=tiny-sac", "trials=1"))
    path = tmp_path / "tiny-sac.toml"
    path.write_text(tomli_w.dumps(sac))
    out = tmp_path / "out"
    argv = ["reproduce", "--episodes", "2", "--seed", "3", "--jobs", "1", "--no-report"]
    assert main([*argv, "--quiet", "--baselines", str(path), "--out", str(out)]) == 0
    study = results.read_study_config(out / results.CONFIG)
    assert study["study"]["agents"] == ["paper-sfa", "paper-ffa", "tiny-sac"]
    assert {a: d["trials"] for a, d in study["agents"].items()} == {
        "paper-sfa": 2,
        "paper-ffa": 2,
        "tiny-sac": 1,
    }
    assert study["agents"]["tiny-sac"]["baseline"]["algorithm"] == "SAC"


def test_reproduce_baselines_defaults_are_every_sb3_preset_of_the_paper_task() -> None:
    from flexhdp.cli.study import BASELINE_PRESETS, FRONTIER_PRESETS
    from flexhdp.config import list_presets, load_config

    paper_task = load_config("paper-ffa").env
    shipped = {
        name
        for name in list_presets()
        if (cfg := load_config(name)).is_baseline and cfg.env == paper_task
    }
    assert len(BASELINE_PRESETS) == len(set(BASELINE_PRESETS))
    # the SBX presets need their own extra and hours a trial: named, not run by default
    assert set(BASELINE_PRESETS) == shipped - set(FRONTIER_PRESETS)
    assert all(load_config(name).baseline.library == "sbx" for name in FRONTIER_PRESETS)
    assert all(load_config(name).baseline.library is None for name in BASELINE_PRESETS)


def test_a_baseline_on_a_dask_cluster_gives_the_numbers_of_a_local_run(
    tmp_path: Path, dask_scheduler: str
) -> None:
    assert_dask_matches_local({"sac": tiny_config("SAC")}, tmp_path, dask_scheduler)
    manifest = results.read_json(tmp_path / "dask" / results.MANIFEST)
    assert manifest["timings"]["sessions"][-1]["backend"] == "dask"
