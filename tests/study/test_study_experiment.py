"""Experiment runner: seeds, parallel map (loky and Dask), resumable studies, failures."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from study_helpers import assert_same_records, assert_same_study

from flexhdp import results
from flexhdp.config import apply_overrides
from flexhdp.experiment import (
    StudyMismatchError,
    TrialFailure,
    agent_seed_key,
    map_trials,
    run_study,
    trial_seeds,
)
from flexhdp.training import run_trial


# --------------------------------------------------------------------------------------------
# seeds
def test_trial_seeds_scheme_and_independence():
    seeds = trial_seeds(7, ["paper-sfa", "paper-ffa"], 3)
    assert len(seeds) == 6
    s = seeds[("paper-ffa", 2)]
    assert s.entropy == 7 and s.spawn_key == (agent_seed_key("paper-ffa"), 2)
    states = {k: tuple(v.generate_state(4)) for k, v in seeds.items()}
    assert len(set(states.values())) == 6  # all streams differ
    # Neither the other agents, their order nor the number of trials changes a trial's seed.
    alone = trial_seeds(7, ["paper-ffa"], 5)
    assert tuple(alone[("paper-ffa", 2)].generate_state(4)) == states[("paper-ffa", 2)]
    assert (
        tuple(trial_seeds(8, ["paper-ffa"], 3)[("paper-ffa", 2)].generate_state(4))
        != states[("paper-ffa", 2)]
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"root_seed": -1, "agent_names": ["a"], "trials": 1}, "'root_seed'"),
        ({"root_seed": 0, "agent_names": ["a"], "trials": 0}, "'trials'"),
        ({"root_seed": 0, "agent_names": ["a", "a"], "trials": 1}, "distinct"),
    ],
)
def test_trial_seeds_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        trial_seeds(**kwargs)


# --------------------------------------------------------------------------------------------
# map_trials
def _tasks(configs, n=2):
    seeds = trial_seeds(3, list(configs), n)
    return [(configs[a], seeds[(a, t)], (1,)) for a in configs for t in range(n)]


def _by_index(outcomes):
    out = dict(outcomes)
    assert not [o for o in out.values() if isinstance(o, TrialFailure)], out
    return out


def test_results_do_not_depend_on_the_number_of_workers(configs):
    tasks = _tasks(configs)
    one = _by_index(map_trials(tasks, n_jobs=1, progress=False))
    two = _by_index(map_trials(tasks, n_jobs=2, progress=False))
    assert sorted(one) == sorted(two) == list(range(len(tasks)))
    for i in one:
        np.testing.assert_array_equal(one[i].returns, two[i].returns)
        np.testing.assert_array_equal(
            one[i].trajectories[1]["states"], two[i].trajectories[1]["states"]
        )
        for k in one[i].memory_sizes:
            np.testing.assert_array_equal(one[i].memory_sizes[k], two[i].memory_sizes[k])
    # and a trial alone, in this process, gives the same numbers again
    alone = run_trial(tasks[3][0], tasks[3][1], record_episodes=(1,))
    np.testing.assert_array_equal(alone.returns, one[3].returns)


def test_dask_backend_on_a_local_cluster(configs, dask_scheduler):
    tasks = _tasks({"paper-ffa": configs["paper-ffa"]})
    expected = _by_index(map_trials(tasks, n_jobs=1, progress=False))
    got = _by_index(map_trials(tasks, backend="dask", scheduler=dask_scheduler, progress=False))
    assert sorted(got) == sorted(expected)
    for i in got:
        np.testing.assert_array_equal(got[i].returns, expected[i].returns)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_jobs": 0}, "'n_jobs'"),
        ({"backend": "spark"}, "'backend'"),
        ({"backend": "dask"}, "'scheduler'"),
        ({"scheduler": "tcp://127.0.0.1:1"}, "only used with backend='dask'"),
    ],
)
def test_map_trials_rejects_bad_execution_settings(configs, kwargs, match):
    with pytest.raises(ValueError, match=match):
        map_trials(_tasks(configs, 1), **kwargs)


def test_map_trials_rejects_a_seed_that_is_not_a_seed_sequence(configs):
    with pytest.raises(TypeError, match="SeedSequence"):
        map_trials([(configs["paper-ffa"], 1)])


# --------------------------------------------------------------------------------------------
# run_study
def _flaky_trial(config, seed, *, record_episodes=None):
    """Trial 1 raises, trial 2 returns NaN; the others are real trials."""
    t = seed.spawn_key[-1]
    if t == 1:
        raise RuntimeError(f"deliberate failure of trial {t}")
    result = run_trial(config, seed, record_episodes=record_episodes)
    if t == 2:
        result.returns[3] = np.nan
    return result


def test_failed_trials_are_recorded_and_the_others_finish(tmp_path, configs):
    cfg = {"paper-ffa": configs["paper-ffa"]}
    summary = run_study(
        cfg, tmp_path, trials=4, root_seed=1, n_jobs=1, progress=False, trial_fn=_flaky_trial
    )
    assert summary.exit_code == 1 and not summary.complete
    errors = {f.trial: f for f in summary.failures}
    assert sorted(errors) == [1, 2]
    assert errors[1].error_type == "RuntimeError" and "deliberate" in errors[1].message
    assert "Traceback" in errors[1].traceback
    assert errors[2].error_type == "NonFiniteReturn" and "episode 4" in errors[2].message
    curves = results.read_curves(tmp_path / results.CURVES)
    assert curves.trials("paper-ffa").tolist() == [0, 3]
    manifest = results.read_json(tmp_path / results.MANIFEST)
    assert manifest["status"] == "incomplete"
    assert manifest["counts"] == {"expected": 4, "succeeded": 2, "failed": 2, "missing": 0}
    assert results.failure_path(tmp_path, "paper-ffa", 1).is_file()

    # Failures are results: a rerun does not repeat them unless asked to.
    again = run_study(cfg, tmp_path, trials=4, root_seed=1, n_jobs=1, progress=False)
    assert again.n_run == 0 and len(again.failures) == 2
    fixed = run_study(
        cfg, tmp_path, trials=4, root_seed=1, n_jobs=1, progress=False, retry_failed=True
    )
    assert fixed.n_run == 2 and fixed.exit_code == 0
    assert not results.failure_path(tmp_path, "paper-ffa", 1).exists()
    assert results.read_json(tmp_path / results.MANIFEST)["status"] == "complete"


def test_resume_runs_only_missing_trials_and_gives_the_same_files(tmp_path, configs):
    full, partial = tmp_path / "full", tmp_path / "partial"
    first = run_study(configs, full, trials=2, root_seed=5, n_jobs=1, progress=False)
    assert (first.n_run, first.n_reused, first.exit_code) == (4, 0, 0)
    # A study that stopped after some trials: only their files (and config.toml) exist.
    shutil.copytree(full, partial)
    for name in (results.CURVES, results.TRAJECTORIES, results.MANIFEST):
        (partial / name).unlink()
    results.trial_path(partial, "paper-sfa", 1).unlink()
    results.trial_path(partial, "paper-ffa", 0).unlink()
    resumed = run_study(configs, partial, trials=2, root_seed=5, n_jobs=2, progress=False)
    assert (resumed.n_run, resumed.n_reused) == (2, 2)
    assert_same_study(full, partial)


def test_a_study_can_grow_and_keeps_its_trials(tmp_path, configs):
    cfg = {"paper-sfa": configs["paper-sfa"]}
    run_study(cfg, tmp_path / "a", trials=1, root_seed=5, n_jobs=1, progress=False)
    before = results.read_trial(results.trial_path(tmp_path / "a", "paper-sfa", 0))
    grown = run_study(cfg, tmp_path / "a", trials=3, root_seed=5, n_jobs=1, progress=False)
    assert (grown.n_run, grown.n_reused) == (2, 1)
    assert_same_records(
        before, results.read_trial(results.trial_path(tmp_path / "a", "paper-sfa", 0))
    )
    run_study(cfg, tmp_path / "b", trials=3, root_seed=5, n_jobs=1, progress=False)
    assert_same_study(tmp_path / "a", tmp_path / "b")


def _snapshot(root):
    return {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_a_directory_with_another_study_is_refused_and_untouched(tmp_path, configs):
    cfg = {"paper-ffa": configs["paper-ffa"]}
    run_study(cfg, tmp_path, trials=1, root_seed=5, n_jobs=1, progress=False)
    before = _snapshot(tmp_path)
    other = {"paper-ffa": apply_overrides(configs["paper-ffa"], ["agent.alpha_actor=0.2"])}
    with pytest.raises(StudyMismatchError, match=r"agents\.paper-ffa\.agent\.alpha_actor"):
        run_study(other, tmp_path, trials=1, root_seed=5, n_jobs=1, progress=False)
    with pytest.raises(StudyMismatchError, match="root_seed"):
        run_study(cfg, tmp_path, trials=1, root_seed=6, n_jobs=1, progress=False)
    assert _snapshot(tmp_path) == before


def test_a_non_empty_directory_without_a_study_is_refused(tmp_path, configs):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(StudyMismatchError, match="holds no study"):
        run_study(configs, tmp_path, trials=1, root_seed=0, n_jobs=1, progress=False)
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"trials": 0}, ValueError, "'trials'"),
        ({"trials": 1.5}, TypeError, "'trials'"),
        ({"root_seed": -2}, ValueError, "'root_seed'"),
        ({"n_jobs": 0}, ValueError, "'n_jobs'"),
    ],
)
def test_run_study_rejects_bad_parameters_before_writing(tmp_path, configs, kwargs, error, match):
    args = {"trials": 1, "root_seed": 0, "n_jobs": 1, "progress": False, **kwargs}
    with pytest.raises(error, match=match):
        run_study(configs, tmp_path / "out", **args)
    assert not (tmp_path / "out").exists()


def test_run_study_rejects_agent_names_that_are_not_file_names(tmp_path, configs):
    with pytest.raises(ValueError, match="agent names"):
        run_study({"../x": configs["paper-ffa"]}, tmp_path, trials=1, root_seed=0, progress=False)


def test_the_figure_flight_is_the_trial_closest_to_the_median():
    from flexhdp.experiment import choose_flight
    from flexhdp.results import TrialIdentity, TrialRecord, TrialResult

    def rec(trial, final, recorded=True):
        traj = {3: {"states": np.zeros((2, 6)), "actions": np.zeros((1, 2))}} if recorded else {}
        z = np.zeros(3, dtype=np.int64)
        result = TrialResult(np.array([0.0, 0.0, final]), z, np.zeros(3), trajectories=traj)
        return TrialRecord(TrialIdentity("a", trial, 0, (0, trial), 3, None), result)

    records = [rec(0, -100.0), rec(1, -300.0), rec(2, -500.0), rec(3, -900.0)]
    # median of the finals is -400: trials 1 and 2 are equally close, the lower index wins
    assert choose_flight(records, 3).trial == 1
    records[1] = rec(1, -300.0, recorded=False)
    assert choose_flight(records, 3).trial == 2
    assert choose_flight([rec(0, -1.0, recorded=False)], 3) is None
