"""A trial file is reused only when its identity is this study's trial; derived files are checked.

Each test here fails on a package that reuses trial files by their name alone (the trial file
of another seed, of another trial or of another episode count was taken as this study's).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import warnings

import numpy as np
import pytest
from study_helpers import TINY, assert_same_records, assert_same_study

from flexhdp import results
from flexhdp.cli import main
from flexhdp.config import apply_overrides, load_config
from flexhdp.experiment import run_study, trial_seeds
from flexhdp.experiment.directory import (
    LegacyTrialFileWarning,
    TrialMismatchWarning,
    agent_fingerprint,
    expected_identity,
    study_dict,
)

AGENT = "paper-sfa"


def _configs(episodes: int = 2):
    return {AGENT: apply_overrides(load_config(AGENT), [*TINY, f"episodes={episodes}"])}


def _study(out, *, seed: int = 3, episodes: int = 2, trials: int = 2):
    return run_study(
        _configs(episodes), out, trials=trials, root_seed=seed, n_jobs=1, progress=False
    )


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    """Three finished 2-trial studies: the reference, another seed, another episode count."""
    root = tmp_path_factory.mktemp("identity")
    _study(root / "ref")
    _study(root / "seed7", seed=7)
    _study(root / "ep3", episodes=3)
    return root


def _copy(studies, tmp_path, name: str = "ref"):
    out = tmp_path / name
    shutil.copytree(studies / name, out)
    return out


def _trial(out, t: int):
    return results.trial_path(out, AGENT, t)


def _resume(out):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = _study(out)
    return summary, [w for w in caught if issubclass(w.category, TrialMismatchWarning)]


def _same_as_ref(studies, out) -> None:
    """``out`` holds the reference study, once the files set aside are left out."""
    for kept in (out / results.TRIALS_DIR).rglob("*.mismatch"):
        kept.unlink()
    assert_same_study(studies / "ref", out)


def test_every_trial_file_records_its_identity(studies):
    study = results.read_study_config(studies / "ref" / results.CONFIG)
    seeds = trial_seeds(3, [AGENT], 2)
    for t in range(2):
        record = results.read_trial(_trial(studies / "ref", t))
        assert record.identity == expected_identity(study, AGENT, t, seeds[(AGENT, t)])
        assert (
            record.identity.episodes == 2
            and record.identity.format_version == results.TRIAL_FORMAT_VERSION
        )
        assert record.identity.fingerprint == agent_fingerprint(study, AGENT)
        assert not record.identity.legacy


def test_the_fingerprint_is_the_agents_own_and_ignores_the_trial_count():
    a = study_dict(_configs(), 2, 3)
    assert agent_fingerprint(a, AGENT) == agent_fingerprint(study_dict(_configs(), 9, 3), AGENT)
    assert agent_fingerprint(a, AGENT) != agent_fingerprint(study_dict(_configs(), 2, 4), AGENT)
    assert agent_fingerprint(a, AGENT) != agent_fingerprint(study_dict(_configs(3), 2, 3), AGENT)
    # another agent joining the study leaves this one's fingerprint unchanged
    both = {**_configs(), "paper-ffa": apply_overrides(load_config("paper-ffa"), TINY)}
    assert agent_fingerprint(study_dict(both, 2, 3), AGENT) == agent_fingerprint(a, AGENT)


def test_a_trial_file_of_another_seed_is_set_aside_and_rerun(studies, tmp_path):
    out = _copy(studies, tmp_path)
    shutil.copy(_trial(studies / "seed7", 0), _trial(out, 0))
    summary, caught = _resume(out)
    assert summary.n_run == 1 and summary.n_reused == 1
    assert len(caught) == 1
    message = str(caught[0].message)
    assert "trial-0000.npz" in message and "seed entropy 7 in the file, 3 in the study" in message
    assert (out / results.TRIALS_DIR / AGENT / "trial-0000.npz.mismatch").is_file()
    _same_as_ref(studies, out)


def test_a_trial_file_copied_over_another_trial_is_set_aside_and_rerun(studies, tmp_path):
    out = _copy(studies, tmp_path)
    shutil.copy(_trial(out, 0), _trial(out, 1))
    summary, caught = _resume(out)
    assert summary.n_run == 1 and len(caught) == 1
    assert "trial 0 in the file, 1 in the study" in str(caught[0].message)
    _same_as_ref(studies, out)


def test_a_trial_file_of_another_episode_count_is_rerun_and_no_good_file_is_damaged(
    studies, tmp_path
):
    out = _copy(studies, tmp_path)
    shutil.copy(_trial(studies / "ep3", 1), _trial(out, 1))
    summary, caught = _resume(out)  # no IndexError, no mixed curves.csv
    assert summary.n_run == 1 and len(caught) == 1
    assert "episodes 3 in the file, 2 in the study" in str(caught[0].message)
    _same_as_ref(studies, out)


def test_the_command_line_warns_with_the_reason_and_exits_0(studies, tmp_path, capsys):
    out = _copy(studies, tmp_path)
    shutil.copy(_trial(studies / "seed7", 0), _trial(out, 0))
    sets = [x for item in TINY if not item.startswith("episodes=") for x in ("--set", item)]
    argv = ["experiment", AGENT, "--trials", "2", "--episodes", "2", "--seed", "3", *sets]
    assert main([*argv, "--jobs", "1", "--quiet", "--no-report", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "was not made for trial 0" in err and ".mismatch" in err
    _same_as_ref(studies, out)


def test_a_failed_trial_file_of_another_study_is_set_aside(studies, tmp_path):
    out = _copy(studies, tmp_path)
    record = results.read_trial(_trial(out, 1))
    _trial(out, 1).unlink()
    identity = dataclasses.replace(record.identity, episodes=2, fingerprint="0" * 64)
    failure = results.FailureRecord(identity, "RuntimeError", "boom")
    results.write_failure(results.failure_path(out, AGENT, 1), failure)
    summary, caught = _resume(out)
    assert summary.complete and len(caught) == 1
    assert "config fingerprint" in str(caught[0].message)
    _same_as_ref(studies, out)


def _as_format_1(path) -> None:
    """Rewrite a trial file as format 1 wrote it: no episodes, no fingerprint."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    for key in ("episodes", "fingerprint"):
        meta.pop(key)
    meta["format_version"] = 1
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    with results.atomic_write(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)


def test_format_1_files_are_reused_with_one_warning_and_checked_on_what_they_record(
    studies, tmp_path
):
    out = _copy(studies, tmp_path)
    for t in range(2):
        _as_format_1(_trial(out, t))
    legacy = results.read_trial(_trial(out, 0))
    assert legacy.identity.legacy and legacy.identity.fingerprint is None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = _study(out)
    assert summary.n_reused == 2 and summary.n_run == 0
    notes = [w for w in caught if issubclass(w.category, LegacyTrialFileWarning)]
    assert len(notes) == 1 and "2 trial file(s)" in str(notes[0].message)
    # ... but a format-1 file of another seed is still caught by its recorded seed
    shutil.copy(_trial(studies / "seed7", 1), _trial(out, 1))
    _as_format_1(_trial(out, 1))
    summary, caught = _resume(out)
    assert summary.n_run == 1 and len(caught) == 1
    assert_same_records(
        results.read_trial(_trial(out, 1)), results.read_trial(_trial(studies / "ref", 1))
    )


def test_report_assemble_refuses_a_foreign_trial_file_and_writes_nothing(studies, tmp_path, capsys):
    out = _copy(studies, tmp_path)
    shutil.copy(_trial(studies / "seed7", 0), _trial(out, 0))
    before = (out / results.CURVES).read_bytes()
    assert main(["report", str(out), "--assemble", "--no-bounds"]) == 3
    err = capsys.readouterr().err
    assert "was not made for trial 0" in err and "Traceback" not in err
    assert (out / results.CURVES).read_bytes() == before
