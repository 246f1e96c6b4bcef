"""A study grows: trial counts per agent, and agents added to a directory that holds others."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
import tomli_w
from study_helpers import assert_same_records, assert_same_study

from flexhdp import results
from flexhdp.cli import main
from flexhdp.config import apply_overrides, config_to_dict
from flexhdp.experiment import StudyMismatchError, agent_trials, run_study

RUN = {"root_seed": 3, "n_jobs": 1, "progress": False}


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def test_trials_per_agent_run_each_agents_count(configs, tmp_path):
    summary = run_study(configs, tmp_path, trials={"paper-sfa": 1, "paper-ffa": 3}, **RUN)
    assert summary.complete and summary.n_run == 4
    assert summary.agent_trials == {"paper-sfa": 1, "paper-ffa": 3} and summary.trials == 3
    study = results.read_study_config(tmp_path / results.CONFIG)
    assert agent_trials(study) == {"paper-sfa": 1, "paper-ffa": 3}
    assert study["study"]["trials"] == 3
    curves = results.read_curves(tmp_path / results.CURVES)
    assert curves.trials("paper-sfa").tolist() == [0]
    assert curves.trials("paper-ffa").tolist() == [0, 1, 2]
    manifest = results.read_json(tmp_path / results.MANIFEST)
    assert manifest["study"]["agent_trials"] == {"paper-sfa": 1, "paper-ffa": 3}
    assert manifest["counts"]["expected"] == 4 and manifest["status"] == "complete"
    # the seeds are the scheme's: trial 0 of paper-sfa is that of a study of 3 trials each
    alone = run_study(configs, tmp_path / "even", trials=3, **RUN)
    assert alone.complete
    for agent, n in (("paper-sfa", 1), ("paper-ffa", 3)):
        for t in range(n):
            assert_same_records(
                results.read_trial(results.trial_path(tmp_path, agent, t)),
                results.read_trial(results.trial_path(tmp_path / "even", agent, t)),
            )


@pytest.mark.parametrize(
    ("trials", "match"),
    [
        ({"paper-sfa": 1}, r"'trials' parameter of run_study .*a count for each agent"),
        ({"paper-sfa": 1, "paper-ffa": 0}, r"trials\['paper-ffa'\].*>= 1"),
        ({"paper-sfa": 1, "paper-ffa": 1, "other": 1}, r"a count for each agent"),
    ],
)
def test_bad_trial_mappings_are_refused_before_anything_is_written(
    configs, tmp_path, trials, match
):
    with pytest.raises(ValueError, match=match):
        run_study(configs, tmp_path / "out", trials=trials, **RUN)
    assert not (tmp_path / "out").exists()


def test_a_study_gains_agents_and_ends_as_if_run_at_once(configs, tmp_path):
    sfa = {"paper-sfa": configs["paper-sfa"]}
    first = run_study(sfa, tmp_path / "grown", trials=2, **RUN)
    assert first.n_run == 2
    grown = run_study(configs, tmp_path / "grown", trials=2, **RUN)
    assert (grown.n_run, grown.n_reused) == (2, 2) and grown.complete
    run_study(configs, tmp_path / "once", trials=2, **RUN)
    assert_same_study(tmp_path / "grown", tmp_path / "once")
    # the run history keeps the session that ran paper-sfa alone
    manifest = results.read_json(tmp_path / "grown" / results.MANIFEST)
    assert [s["trials_run"] for s in manifest["timings"]["sessions"]] == [2, 2]


def test_an_agent_left_out_or_changed_is_refused_and_nothing_changes(configs, tmp_path):
    out = tmp_path / "out"
    run_study(configs, out, trials=2, **RUN)
    before = _files(out)
    with pytest.raises(StudyMismatchError, match=r"holds agent\(s\) paper-ffa, which this run"):
        run_study({"paper-sfa": configs["paper-sfa"]}, out, trials=2, **RUN)
    changed = {**configs, "paper-sfa": apply_overrides(configs["paper-sfa"], ["episodes=5"])}
    with pytest.raises(StudyMismatchError, match=r"agents\.paper-sfa\.episodes"):
        run_study(changed, out, trials=2, **RUN)
    with pytest.raises(StudyMismatchError, match=r"holds 2 trials of agent 'paper-ffa'"):
        run_study(configs, out, trials={"paper-sfa": 2, "paper-ffa": 1}, **RUN)
    assert _files(out) == before


def _write(path: Path, config, trials: int) -> Path:
    d = config_to_dict(config)
    d["trials"] = trials
    path.write_text(tomli_w.dumps(d))
    return path


def test_experiment_runs_each_configs_own_trials_unless_told(configs, tmp_path):
    sfa = _write(tmp_path / "sfa.toml", configs["paper-sfa"], 1)
    ffa = _write(tmp_path / "ffa.toml", configs["paper-ffa"], 2)
    argv = ["experiment", str(sfa), str(ffa), "--seed", "3", "--jobs", "1", "--no-report"]
    assert main([*argv, "--quiet", "--out", str(tmp_path / "own")]) == 0
    study = tomllib.loads((tmp_path / "own" / results.CONFIG).read_text())
    assert agent_trials(study) == {"paper-sfa": 1, "paper-ffa": 2}
    assert main([*argv, "--quiet", "--trials", "3", "--out", str(tmp_path / "told")]) == 0
    study = tomllib.loads((tmp_path / "told" / results.CONFIG).read_text())
    assert agent_trials(study) == {"paper-sfa": 3, "paper-ffa": 3}
