"""Bad input, damaged files and file-system errors: refused before writing, or repaired."""

from __future__ import annotations

import os
import shutil

import pytest
from study_helpers import TINY, assert_same_records

from flexhdp import results
from flexhdp.cli import main
from flexhdp.config import apply_overrides, load_config
from flexhdp.errors import EXIT_FILES
from flexhdp.experiment import StudyMismatchError, map_trials, run_study
from flexhdp.plotting import plot_study
from flexhdp.results import DamagedFileWarning
from flexhdp.results import files as results_files

SETS = [x for item in TINY if not item.startswith("episodes=") for x in ("--set", item)]
RUN = ["--episodes", "2", "--jobs", "1", "--quiet", "--no-report", *SETS]


def _sfa(episodes: int = 2):
    return {"paper-sfa": apply_overrides(load_config("paper-sfa"), [*TINY, f"episodes={episodes}"])}


def _study(out, trials: int = 2, **kwargs):
    return run_study(_sfa(), out, trials=trials, root_seed=3, n_jobs=1, progress=False, **kwargs)


def _snapshot(root):
    return {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 2-trial study of one agent (no figures, no report)."""
    out = tmp_path_factory.mktemp("finished") / "out"
    _study(out)
    return out


@pytest.fixture
def copy_of(finished, tmp_path):
    """A fresh copy of the finished study."""
    out = tmp_path / "copy"
    shutil.copytree(finished, out)
    return out


# --------------------------------------------------------------------------------------------
# checks before anything is written
@pytest.mark.parametrize(
    ("override", "message"),
    [
        ('env.id="Nope-v0"', "'env.id' parameter must be a registered Gymnasium environment id"),
        ('env.id="Quadrotor2D-v0"', "Did you mean 'flexhdp/Quadrotor2D-v0'"),
        ("env.kwargs.bogus=1", "unexpected keyword argument 'bogus'"),
        ('curriculum.states=["x", "wobble"]', "'wobble' does not exist"),
        ("agent.scales.bogus=1", "'agent.scales' parameter of MLACAgent must be one of"),
    ],
)
def test_a_config_that_cannot_run_exits_2_and_writes_nothing(tmp_path, capsys, override, message):
    out = tmp_path / "out"
    argv = ["experiment", "paper-ffa", "--trials", "1", *RUN, "--out", str(out)]
    assert main([*argv, "--set", override]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and message in err and "Traceback" not in err
    assert not out.exists()
    # The directory does not stand in the way of the corrected command.
    assert main(argv) == 0


def test_an_unknown_env_id_names_the_value_and_flexhdps_ids(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["experiment", "paper-ffa", *RUN, "--out", str(out), "--set", 'env.id="Nope-v0"']
    assert main(argv) == 2
    err = capsys.readouterr().err
    for text in ("'env.id'", "'Nope-v0'", "'flexhdp/Quadrotor2D-v0'", "flexhdp/<Name>-v<N>"):
        assert text in err
    with pytest.raises(ValueError, match=r"Agent 'paper-sfa': The 'env.id' parameter"):
        bad = {"paper-sfa": apply_overrides(_sfa()["paper-sfa"], ['env.id="Nope-v0"'])}
        run_study(bad, out, trials=1, root_seed=0, n_jobs=1, progress=False)
    assert not out.exists()


def test_run_study_refuses_what_is_not_a_configuration(tmp_path):
    with pytest.raises(TypeError, match=r"mapping of agent names to ExperimentConfig.*'episodes'"):
        run_study({"a": {"episodes": 2}}, tmp_path / "out", trials=1, root_seed=0, progress=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("address", ["notanaddress", "tcp://10.0.0.1", "tcp://:8786", "h:99999"])
def test_a_bad_scheduler_address_exits_2_and_writes_nothing(tmp_path, capsys, address):
    out = tmp_path / "out"
    assert main(["experiment", "paper-sfa", *RUN, "--scheduler", address, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "'scheduler' parameter" in err and repr(address) in err and "HOST:PORT" in err
    assert not out.exists()
    with pytest.raises(ValueError, match="'scheduler' parameter of run_study"):
        _study(out, backend="dask", scheduler=address)
    assert not out.exists()


@pytest.mark.parametrize(
    "address",
    ["tcp://10.0.0.1:8786", "10.0.0.1:8786", "tls://sched.example.org:8786", "tcp://[::1]:8786"],
)
def test_scheduler_addresses_of_every_form_are_accepted(address):
    pytest.importorskip("distributed")
    # Nothing to run: the address is checked, no connection is made.
    assert list(map_trials([], backend="dask", scheduler=address)) == []


# --------------------------------------------------------------------------------------------
# trial counts
def test_resuming_with_fewer_trials_is_refused_and_changes_nothing(copy_of, capsys):
    before = _snapshot(copy_of)
    with pytest.raises(
        StudyMismatchError, match=r"holds 2 trials of agent 'paper-sfa'.*leave trial 1 out"
    ):
        _study(copy_of, trials=1)
    argv = ["experiment", "paper-sfa", "--trials", "1", *RUN, "--seed", "3"]
    assert main([*argv, "--out", str(copy_of)]) == 2
    err = capsys.readouterr().err
    assert "holds 2 trials of agent 'paper-sfa'" in err and "ask for 2 trials or more" in err
    assert _snapshot(copy_of) == before
    grown = _study(copy_of, trials=3)
    assert (grown.n_run, grown.n_reused) == (1, 2)


def test_trial_files_beyond_the_configured_count_count_as_held(copy_of):
    shutil.copy(
        results.trial_path(copy_of, "paper-sfa", 1), results.trial_path(copy_of, "paper-sfa", 5)
    )
    with pytest.raises(StudyMismatchError, match=r"holds 6 trials.*trials 2-5 out"):
        _study(copy_of, trials=2)


# --------------------------------------------------------------------------------------------
# damaged files
@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage"])
def test_a_damaged_trial_file_is_set_aside_and_the_trial_runs_again(copy_of, damage):
    path = results.trial_path(copy_of, "paper-sfa", 1)
    original = results.read_trial(path)
    data = path.read_bytes()
    damaged = {"truncate": data[: len(data) // 2], "empty": b"", "garbage": b"not a zip"}[damage]
    path.write_bytes(damaged)
    with pytest.warns(DamagedFileWarning, match=r"trial-0001\.npz.*set aside as 'trial-0001"):
        summary = _study(copy_of)
    assert (summary.n_run, summary.n_reused, summary.exit_code) == (1, 1, 0)
    kept = path.with_name("trial-0001.npz.corrupt")
    assert kept.read_bytes() == damaged
    assert_same_records(original, results.read_trial(path))


def test_a_damaged_failure_file_is_set_aside_too(copy_of):
    path = results.failure_path(copy_of, "paper-sfa", 0)
    results.trial_path(copy_of, "paper-sfa", 0).unlink()
    path.write_text('{"agent": "paper-sfa", "tri')
    with pytest.warns(DamagedFileWarning, match=r"trial-0000\.failed\.json"):
        summary = _study(copy_of)
    assert summary.n_run == 1 and summary.exit_code == 0
    assert path.with_name("trial-0000.failed.json.corrupt").is_file() and not path.exists()


def test_the_cli_names_a_damaged_trial_file_in_a_warning(copy_of, capsys):
    results.trial_path(copy_of, "paper-sfa", 0).write_bytes(b"")
    argv = ["experiment", "paper-sfa", "--trials", "2", *RUN, "--seed", "3"]
    assert main([*argv, "--out", str(copy_of)]) == 0
    err = capsys.readouterr().err
    assert "flexhdp experiment: warning: '" in err and "trial-0000.npz' cannot be read" in err
    assert "Traceback" not in err


def test_a_damaged_manifest_is_set_aside_and_its_history_starts_anew(copy_of):
    manifest = copy_of / results.MANIFEST
    manifest.write_text('{"format_version": 1, "timings": {"sessions": [')
    with pytest.warns(DamagedFileWarning, match=r"manifest\.json.*set aside as 'manifest"):
        _study(copy_of)
    assert (copy_of / "manifest.json.corrupt").read_text().startswith('{"format_version"')
    assert len(results.read_json(manifest)["timings"]["sessions"]) == 1
    # An intact manifest keeps its history (and gives no warning).
    _study(copy_of)
    assert len(results.read_json(manifest)["timings"]["sessions"]) == 2


def test_a_manifest_of_the_wrong_shape_is_set_aside(copy_of):
    (copy_of / results.MANIFEST).write_text('{"timings": []}')
    with pytest.warns(DamagedFileWarning, match="timings.sessions"):
        _study(copy_of)
    assert (copy_of / "manifest.json.corrupt").is_file()


def test_stale_temporary_files_are_removed_everywhere_the_tool_writes(copy_of):
    stale = [
        copy_of / ".curves.csv.a1b2c3d4.tmp",
        copy_of / ".manifest.json.zz_9abcd.tmp",
        copy_of / "figures" / ".learning_curves.png.k2j3h4g5.tmp",
        copy_of / "trials" / "paper-sfa" / ".trial-0001.npz.q1w2e3r4.tmp",
    ]
    others = [
        copy_of / "notes.tmp",
        copy_of / ".hidden.tmp",
        copy_of / "figures" / "mine.tmp",
        copy_of / "trials" / "paper-sfa" / "trial-0001.npz.corrupt",
    ]
    (copy_of / "figures").mkdir()
    for p in stale + others:
        p.write_bytes(b"x")
    _study(copy_of)
    assert [p for p in stale if p.exists()] == []
    assert all(p.exists() for p in others)


def test_remove_temp_files_matches_only_the_atomic_writers_names(tmp_path):
    with results.atomic_write(tmp_path / "a.txt", "w") as fh:
        (made,) = [p for p in tmp_path.iterdir() if p.name.startswith(".a.txt.")]
        assert results.TEMP_FILE.match(made.name)
        fh.write("x")
    assert not results.TEMP_FILE.match("a.txt")
    assert not results.TEMP_FILE.match(".a.txt.tmp")


# --------------------------------------------------------------------------------------------
# files that cannot be read or written: exit 3, a message, no traceback
def test_out_under_a_regular_file_exits_3(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "out"
    assert main(["experiment", "paper-sfa", *RUN, "--out", str(out)]) == EXIT_FILES
    err = capsys.readouterr().err
    assert f"cannot read or write '{out / 'config.toml'}'" in err and "Traceback" not in err


def _refuse_writes(monkeypatch):
    # Every results file is written through a temporary file next to it: refuse to make one.
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(results_files.tempfile, "mkstemp", refuse)


def test_an_unwritable_results_directory_exits_3_for_experiment(tmp_path, monkeypatch, capsys):
    _refuse_writes(monkeypatch)
    out = tmp_path / "out"
    assert main(["experiment", "paper-sfa", *RUN, "--out", str(out)]) == EXIT_FILES
    err = capsys.readouterr().err
    assert "Permission denied" in err and "config.toml" in err and "Traceback" not in err


@pytest.mark.parametrize("command", [["plot", "--formats", "png"], ["report", "--no-bounds"]])
def test_an_unwritable_results_directory_exits_3_for_plot_and_report(
    copy_of, monkeypatch, capsys, command
):
    _refuse_writes(monkeypatch)
    assert main([command[0], str(copy_of), *command[1:]]) == EXIT_FILES
    err = capsys.readouterr().err
    assert f"flexhdp {command[0]}: error: cannot read or write '{copy_of}" in err
    assert "Permission denied" in err and "Traceback" not in err


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes anywhere")
def test_a_read_only_results_directory_exits_3(copy_of, capsys):
    copy_of.chmod(0o555)
    try:
        assert main(["report", str(copy_of), "--no-bounds"]) == EXIT_FILES
    finally:
        copy_of.chmod(0o755)
    assert "Permission denied" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "is not a curves file"),
        (b"agent,trial\n", "is not a curves file"),
        (None, f"has 4 values instead of {len(results.CURVE_COLUMNS)}"),
        (b"\xff\xfe\x00garbage", "cannot be read as a curves file"),
    ],
)
@pytest.mark.parametrize("command", [["plot", "--formats", "png"], ["report", "--no-bounds"]])
def test_a_damaged_curves_file_exits_3(copy_of, capsys, command, content, message):
    curves = copy_of / results.CURVES
    if content is None:  # cut in the middle of a row
        content = b"\n".join(curves.read_bytes().split(b"\n")[:3]) + b"\npaper-sfa,1,1,-5"
    curves.write_bytes(content)
    assert main([command[0], str(copy_of), *command[1:]]) == EXIT_FILES
    err = capsys.readouterr().err
    assert f"flexhdp {command[0]}: error: '{curves}'" in err and message in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "command",
    [
        ["experiment", "paper-sfa", "--trials", "2", *RUN, "--seed", "3", "--out"],
        ["report", "--no-bounds"],
    ],
)
def test_a_damaged_study_config_exits_3_for_every_command_that_reads_it(copy_of, capsys, command):
    # A damaged file is a file error (3), not another study (2): nothing is written either way.
    config = copy_of / results.CONFIG
    config.write_bytes(b"[study\nagents = ")
    before = _snapshot(copy_of)
    if command[0] == "experiment":
        argv = [*command, str(copy_of)]
    else:
        argv = [command[0], str(copy_of), *command[1:]]
    assert main(argv) == EXIT_FILES
    err = capsys.readouterr().err
    assert f"flexhdp {command[0]}: error: '{config}' cannot be read as a study configuration" in err
    assert "Traceback" not in err
    if command[0] == "experiment":
        assert _snapshot(copy_of) == before
    with pytest.raises(results.ResultsFileError, match="study configuration"):
        _study(copy_of)


def test_read_curves_reports_a_non_numeric_value_with_the_file(copy_of):
    curves = copy_of / results.CURVES
    lines = curves.read_text().splitlines()
    lines[2] = lines[2].replace(",1,", ",one,", 1)
    curves.write_text("\n".join(lines) + "\n")
    with pytest.raises(results.ResultsFileError, match=r"curves\.csv' cannot be read.*'one'"):
        results.read_curves(curves)


# --------------------------------------------------------------------------------------------
# plot options
@pytest.mark.parametrize("ylim", [["0", "-100"], ["5", "5"], ["nan", "0"], ["0", "inf"]])
def test_plot_refuses_an_empty_or_reversed_ylim(copy_of, capsys, ylim):
    assert main(["plot", str(copy_of), "--formats", "png", "--ylim", *ylim]) == 2
    err = capsys.readouterr().err
    assert "--ylim must be LOW HIGH" in err and "LOW < HIGH" in err
    assert not (copy_of / results.FIGURES_DIR).exists()


@pytest.mark.parametrize("ylim", [(0.0, -100.0), (1.0,), "low", (0.0, float("inf"))])
def test_plot_study_refuses_a_bad_ylim(copy_of, ylim):
    with pytest.raises(ValueError, match=r"'ylim' parameter of plot_study must be None or a pair"):
        plot_study(copy_of, ylim=ylim)
    assert not (copy_of / results.FIGURES_DIR).exists()
    assert plot_study(copy_of, ylim=(-12000.0, 0.0), formats=("png",), animations=False)
