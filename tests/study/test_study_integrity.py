"""What a rerun trusts, through the command line: one test per defect of a study directory.

Each test drives ``flexhdp`` as a user would and uses only what the package has long offered
(the command line and the results readers), so that each also runs, and fails, against a
package without these checks: a trial file of another seed or trial reused by its name (1), a
second writer on the same directory (2), a curves.csv cut at a trial boundary summarised as a
smaller study (3), a resume crashing on a trial file of another episode count (4), checks made
only after training or after the first write (5), messages that name no file or mislead (6),
and exit codes off the convention (7).
"""

from __future__ import annotations

import errno
import gzip
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from study_helpers import TINY, assert_same_records

from flexhdp import results
from flexhdp.cli import main

AGENT = "paper-sfa"
SETS = [x for item in TINY if not item.startswith("episodes=") for x in ("--set", item)]


def _argv(out, *, trials: int = 2, episodes: int = 2, seed: int = 3, agent: str = AGENT):
    return [
        "experiment", agent, "--trials", str(trials), "--episodes", str(episodes),
        "--seed", str(seed), "--jobs", "1", "--quiet", "--no-report", *SETS, "--out", str(out),
    ]  # fmt: skip


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    """Finished 2-trial studies: the reference, another seed, another episode count."""
    root = tmp_path_factory.mktemp("integrity")
    for name, kwargs in (("ref", {}), ("seed7", {"seed": 7}), ("ep3", {"episodes": 3})):
        assert main(_argv(root / name, **kwargs)) == 0
    return root


def _copy(studies, tmp_path, name: str = "ref"):
    out = tmp_path / name
    shutil.copytree(studies / name, out)
    return out


def _trial(out, t: int):
    return results.trial_path(out, AGENT, t)


def _same_trials(a, b) -> None:
    for t in range(2):
        assert_same_records(results.read_trial(_trial(a, t)), results.read_trial(_trial(b, t)))


# 1 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("source", "t"), [("seed7", 0), ("ref", 1)])
def test_1_a_trial_file_of_another_seed_or_trial_is_not_reused(
    studies, tmp_path, capsys, source, t
):
    out = _copy(studies, tmp_path)
    shutil.copy(_trial(studies / source, 0), _trial(out, t))  # trial 0 of seed 7, or over trial 1
    assert main(_argv(out)) == 0
    err = capsys.readouterr().err
    assert f"was not made for trial {t}" in err and "mismatch" in err
    assert (out / results.TRIALS_DIR / AGENT / f"trial-{t:04d}.npz.mismatch").is_file()
    _same_trials(studies / "ref", out)


# 2 ------------------------------------------------------------------------------------------
@pytest.fixture
def holder(tmp_path):
    """A long study running in another process; yields its directory and PID."""
    out = tmp_path / "held"
    argv = _argv(out, trials=1, episodes=3000)
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexhdp", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / results.CONFIG).is_file() and time.monotonic() < deadline:
            assert proc.poll() is None, "the holder ended early"
            time.sleep(0.05)
        yield out, proc.pid
    finally:
        os.killpg(proc.pid, 9)
        proc.wait(timeout=60)


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups")
def test_2_a_second_writer_on_the_same_directory_is_refused_with_the_holders_pid(holder, capsys):
    out, pid = holder
    before = (out / results.CONFIG).read_bytes()
    assert main(["report", str(out), "--assemble", "--no-bounds"]) == 2
    err = capsys.readouterr().err
    assert "in use by another run" in err and f"PID {pid} (flexhdp experiment)" in err
    assert not (out / results.CURVES).exists()
    # another study on it, with other settings, is refused the same way, before its check
    assert main(_argv(out, trials=1, episodes=4)) == 2
    assert f"PID {pid}" in capsys.readouterr().err
    assert (out / results.CONFIG).read_bytes() == before


def test_2_the_stale_lock_of_a_killed_run_is_taken_over(tmp_path, capsys):
    out = tmp_path / "stale"
    out.mkdir()
    (out / ".flexhdp.lock").write_text("999999999 2026-01-01T00:00:00+00:00\n")
    assert main(_argv(out, trials=1)) == 0
    err = capsys.readouterr().err
    assert "ended without releasing it" in err and "PID 999999999" in err
    assert not (out / ".flexhdp.lock").exists()  # released when the run ends


# 3 ------------------------------------------------------------------------------------------
def _cut_to_trial_0(path) -> None:
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(ln for ln in lines if ln.split(",")[1] in ("trial", "0")))


def test_3_a_curves_file_cut_at_a_trial_boundary_is_a_damaged_file(studies, tmp_path, capsys):
    out = _copy(studies, tmp_path)
    _cut_to_trial_0(out / results.CURVES)
    for argv in (["report", str(out), "--no-bounds"], ["plot", str(out), "--no-animations"]):
        assert main(argv) == 3, argv
        err = capsys.readouterr().err
        assert "curves.csv' holds 1 trial(s) (0) of agent 'paper-sfa'" in err, err
        assert "manifest.json says 2 succeeded" in err and "--assemble" in err
    assert not (out / results.REPORT).exists()
    # the command it names rebuilds the file from the trial files
    assert main(["report", str(out), "--assemble", "--no-bounds"]) == 0


# 4 ------------------------------------------------------------------------------------------
def test_4_a_trial_file_of_another_episode_count_does_not_crash_a_resume(studies, tmp_path, capsys):
    out = _copy(studies, tmp_path)
    shutil.copy(_trial(studies / "ep3", 1), _trial(out, 1))
    assert main(_argv(out)) == 0
    assert "episodes 3 in the file, 2 in the study" in capsys.readouterr().err
    _same_trials(studies / "ref", out)
    assert main(["report", str(out), "--no-bounds"]) == 0


# 5 ------------------------------------------------------------------------------------------
def test_5_a_nan_threshold_is_refused_before_any_trial(tmp_path, capsys):
    out = tmp_path / "out"
    argv = [a for a in _argv(out, trials=1) if a != "--no-report"]
    assert main([*argv, "--threshold", "nan"]) == 2
    err = capsys.readouterr().err
    assert "'threshold' parameter" in err and "nan" in err and "Traceback" not in err
    assert not out.exists()


def test_5_report_refuses_a_nan_threshold(studies, tmp_path, capsys):
    out = _copy(studies, tmp_path)
    assert main(["report", str(out), "--no-bounds", "--threshold", "nan"]) == 2
    err = capsys.readouterr().err
    assert "'threshold' parameter" in err and "Traceback" not in err
    assert not (out / results.REPORT).exists()


TUNE = [
    "tune", "paper-ffa", "--evaluations", "1", "--initial", "0", "--trials", "1",
    "--episodes", "2", "--jobs", "1", "--quiet", *SETS,
]  # fmt: skip


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--set", "env.kwargs.bogus=1"], "unexpected keyword argument 'bogus'"),
        (["--set", 'curriculum.states=["x", "wobble"]'], "'wobble' does not exist"),
        (["--set", "agent.scales.bogus=1"], "'agent.scales' parameter of MLACAgent"),
        (["--objective", "abs_error:wobble=-10"], "'state' parameter"),
    ],
)
def test_5_tune_checks_what_experiment_checks_before_any_training(tmp_path, capsys, extra, message):
    out = tmp_path / "tune"
    assert main([*TUNE, "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_5_a_refused_tune_leaves_the_directory_free_for_the_corrected_command(tmp_path):
    out = tmp_path / "tune"
    assert main([*TUNE, "--out", str(out), "--set", "env.kwargs.bogus=1"]) == 2
    assert main([*TUNE, "--out", str(out)]) == 0
    assert (out / "history.jsonl").is_file()


def test_5_an_unreachable_scheduler_writes_nothing(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    from flexhdp.experiment import parallel

    monkeypatch.setattr(parallel, "SCHEDULER_TIMEOUT_S", 1, raising=False)
    out = tmp_path / "out"
    assert main([*_argv(out, trials=1), "--scheduler", "tcp://127.0.0.1:1"]) == 3
    assert "Cannot connect to the dask.distributed scheduler" in capsys.readouterr().err
    assert not out.exists()
    assert main(_argv(out, trials=1, episodes=3)) == 0  # other settings: not tied to the first


# 6 ------------------------------------------------------------------------------------------
def test_6_no_report_still_lists_the_failed_trials(tmp_path, capsys, monkeypatch):
    from flexhdp.experiment import parallel

    real = parallel.run_config_trial

    def flaky(config, seed, **kwargs):
        if seed.spawn_key[-1] == 1:
            raise RuntimeError("deliberate failure")
        return real(config, seed, **kwargs)

    monkeypatch.setattr(parallel, "run_config_trial", flaky)
    assert main(_argv(tmp_path / "out")) == 1
    err = capsys.readouterr().err
    assert "1 trial(s) failed" in err and "paper-sfa trial 1: RuntimeError: deliberate" in err


def test_6_a_key_of_a_table_the_config_lacks_is_named(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["experiment", "sac-default", "--trials", "1", "--episodes", "1", "--no-report"]
    assert main([*argv, "--out", str(out), "--set", "agent.lambda=0.5"]) == 2
    err = capsys.readouterr().err
    assert "'agent.lambda=0.5'" in err and "[agent]" in err and "'sac-default'" in err
    assert "baseline" in err and "missing" not in err
    assert not out.exists()


def test_6_a_baseline_hyperparameter_can_be_set_in_a_mixed_study(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "out"
    argv = _argv(out, trials=1, episodes=1)
    argv[1:2] = ["paper-sfa", "td3-default"]
    assert main([*argv, "--set", "baseline.hyperparameters.learning_rate=0.000123"]) == 0
    study = results.read_study_config(out / results.CONFIG)
    assert study["agents"]["td3-default"]["baseline"]["hyperparameters"]["learning_rate"] == (
        0.000123
    )
    assert "baseline" not in study["agents"]["paper-sfa"]


def test_6_a_full_disk_names_the_file(tmp_path, capsys, monkeypatch):
    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    out = tmp_path / "out"
    assert main(_argv(out, trials=1)) == 3
    err = capsys.readouterr().err
    assert f"cannot read or write '{out / results.CONFIG}'" in err and "No space left" in err


def _tune_once(out):
    assert main([*TUNE, "--out", str(out)]) == 0
    return out / "history.jsonl"


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """A finished one-evaluation tuning run."""
    out = tmp_path_factory.mktemp("tuned") / "tune"
    _tune_once(out)
    return out


def test_6_7_a_truncated_tune_history_names_the_file_and_exits_3(tuned, tmp_path, capsys):
    out = tmp_path / "tune"
    shutil.copytree(tuned, out)
    history = out / "history.jsonl"
    text = history.read_text()
    history.write_text(text[: len(text) - 40])  # cut inside the last line
    assert main([*TUNE, "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert f"'{history}'" in err and "truncated or damaged" in err and "Traceback" not in err


def test_6_tune_names_a_space_that_does_not_exist(tmp_path, capsys):
    assert main([*TUNE, "--out", str(tmp_path / "t"), "--space", "nosuchspace"]) == 2
    err = capsys.readouterr().err
    assert "'nosuchspace'" in err and "give one with --space" not in err and "paper-ffa" in err


def test_6_reproduce_refuses_a_baseline_in_an_agent_slot(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["reproduce", "--ffa", "sac-default", "--trials", "1", "--episodes", "1"]
    assert main([*argv, "--jobs", "1", "--quiet", "--no-report", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--ffa" in err and "'sac-default'" in err and "--baselines" in err
    assert not out.exists()


def test_6_compare_of_two_small_studies_checks_their_bits(studies, tmp_path, capsys):
    rerun = tmp_path / "rerun"
    assert main(_argv(rerun)) == 0
    assert main(["compare", str(studies / "ref"), str(rerun)]) == 0
    out = capsys.readouterr().out
    assert "paper-sfa: IDENTICAL (all 2 trials" in out and "No statistical test" in out
    assert main(["compare", str(studies / "ref"), str(studies / "seed7")]) == 4
    assert "paper-sfa: NOT IDENTICAL (0 of 2 common trials identical)" in capsys.readouterr().out
    assert main(["compare", "--bits", str(studies / "ref"), str(rerun)]) == 0


def test_6_compare_of_a_directory_with_itself_warns(studies, capsys):
    assert main(["compare", str(studies / "ref"), str(studies / "ref")]) == 0
    assert "are the same directory" in capsys.readouterr().err


def test_6_7_compare_names_a_damaged_manifest_and_exits_3(tmp_path, capsys):
    from test_study_compare import draw, manifest, write_dir

    a = write_dir(tmp_path / "a", {"sfa": draw(1)}, manifest=manifest())
    b = write_dir(tmp_path / "b", {"sfa": draw(2)}, manifest=manifest())
    text = (b / results.MANIFEST).read_text()
    (b / results.MANIFEST).write_text(text[: len(text) // 2])
    assert main(["compare", str(a), str(b), "--alpha", "1e-4"]) == 3
    err = capsys.readouterr().err
    assert f"'{b / results.MANIFEST}' cannot be read" in err and "Traceback" not in err


def test_6_compare_directories_warns_of_a_manifest_it_cannot_read(tmp_path):
    from test_study_compare import draw, manifest, write_dir

    from flexhdp import comparison

    a = write_dir(tmp_path / "a", {"sfa": draw(1)}, manifest=manifest())
    b = write_dir(tmp_path / "b", {"sfa": draw(2)})
    (b / results.MANIFEST).write_text("{")
    with pytest.warns(comparison.UnreadableFileWarning, match="manifest.json' cannot be read"):
        result = comparison.compare_directories(a, b, alpha=1e-4, n_resamples=200)
    assert result.provenance_recorded == (True, False)


# 7 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cut", ["rows", "mid-line"])
def test_7_compare_of_a_truncated_curves_file_exits_3(studies, tmp_path, capsys, cut):
    out = _copy(studies, tmp_path)
    path = out / results.CURVES
    if cut == "rows":
        _cut_to_trial_0(path)
    else:
        text = path.read_text()
        path.write_text(text[: text.rstrip().rindex(",")])  # the last row lacks a value
    assert main(["compare", str(studies / "ref"), str(out)]) == 3
    err = capsys.readouterr().err
    assert "curves.csv" in err and "Traceback" not in err


def test_7_docs_say_how_many_metrics_compare_tests_and_name_each():
    from pathlib import Path

    from flexhdp.comparison.statistics import METRICS

    text = (Path(__file__).parents[2] / "docs" / "cli.md").read_text()
    section = text[text.index("## `flexhdp compare") :]
    section = section[: section.index("\n## ", 5)]
    words = ("zero", "one", "two", "three", "four", "five", "six", "seven")
    assert f"up to {words[len(METRICS)]} numbers per trial" in " ".join(section.split())
    assert all(f"`{metric}`" in section for metric in METRICS)


def test_a_study_whose_curves_are_compressed_reads_as_it_did(studies, tmp_path, capsys):
    # A committed study keeps curves.csv.gz (and no trial files): the report, the cross-checks
    # and compare read it as they read curves.csv, and a damaged one is a damaged file (exit 3).
    packed = _copy(studies, tmp_path)
    shutil.rmtree(packed / results.TRIALS_DIR)
    plain = packed / results.CURVES
    with plain.open("rb") as src, gzip.open(packed / "curves.csv.gz", "wb") as dst:
        shutil.copyfileobj(src, dst)
    plain.unlink()
    assert results.curves_file(plain) == packed / "curves.csv.gz"
    np.testing.assert_array_equal(
        results.read_curves(plain).matrix(AGENT),
        results.read_curves(studies / "ref" / results.CURVES).matrix(AGENT),
    )
    assert main(["compare", "--bits", str(studies / "ref"), str(packed)]) == 0
    assert main(["report", "--no-bounds", str(packed)]) == 0
    assert (packed / "report.md").is_file()
    capsys.readouterr()
    data = (packed / "curves.csv.gz").read_bytes()
    (packed / "curves.csv.gz").write_bytes(data[: len(data) // 2])
    assert main(["compare", str(studies / "ref"), str(packed)]) == 3
    assert "curves.csv.gz" in capsys.readouterr().err
