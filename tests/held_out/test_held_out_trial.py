"""The held-out evaluation in a trial: measured, stored, read back, and changing no training."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from flexhdp.config import EvaluationConfig, apply_overrides, load_config
from flexhdp.experiment import run_study
from flexhdp.held_out import held_out_starts
from flexhdp.results import (
    TrialIdentity,
    read_curves,
    read_trial,
    trial_path,
    write_curves,
    write_trial,
)
from flexhdp.results.trials import TrialRecord
from flexhdp.training import run_trial


def _short(*extra: str):
    return apply_overrides(
        load_config("paper-ffa"),
        ["episodes=4", "trials=2", "curriculum.phases.0.start_episode=3", *extra],
    )


@pytest.fixture(scope="module")
def pair():
    """The same trial without and with a held-out evaluation (every 2nd episode, 5 starts)."""
    cfg = _short()
    with_table = dataclasses.replace(cfg, evaluation=EvaluationConfig(starts=5, interval=2))
    seed = np.random.SeedSequence(11)
    return with_table, run_trial(cfg, seed), run_trial(with_table, seed)


def test_the_training_is_the_same_with_a_held_out_evaluation(pair) -> None:
    _, plain, held = pair
    np.testing.assert_array_equal(plain.returns, held.returns)
    np.testing.assert_array_equal(plain.greedy_returns, held.greedy_returns)
    np.testing.assert_array_equal(plain.steps, held.steps)
    for name in ("actor", "critic", "model"):
        np.testing.assert_array_equal(plain.memory_sizes[name], held.memory_sizes[name])
    assert np.all(np.isnan(plain.held_out_mean)) and plain.held_out_returns.size == 0


def test_the_trial_records_the_held_out_numbers_after_its_due_episodes(pair) -> None:
    cfg, _, held = pair
    measured = np.isfinite(held.held_out_mean)
    assert measured.tolist() == [False, True, False, True]
    assert np.all(held.held_out_worst[measured] <= held.held_out_mean[measured])
    share = held.held_out_out_of_bounds[measured]
    assert np.all((share >= 0.0) & (share <= 1.0))
    np.testing.assert_array_equal(held.held_out_starts, held_out_starts(cfg))
    assert held.held_out_returns.shape == (5,) and held.held_out_crashes.shape == (5,)
    assert held.held_out_mean[-1] == pytest.approx(np.mean(held.held_out_returns))
    assert held.held_out_out_of_bounds[-1] == np.mean(held.held_out_crashes)
    assert np.all(held.evaluation_time[measured] > 0.0)
    assert np.all(held.evaluation_time[~measured] == 0.0)
    assert np.all(held.evaluation_time <= held.wall_time)


def _record(result, agent: str = "a") -> TrialRecord:
    seed = np.random.SeedSequence(11)
    identity = TrialIdentity(
        agent=agent,
        trial=0,
        seed_entropy=int(seed.entropy),
        spawn_key=tuple(seed.spawn_key),
        episodes=len(result.returns),
        fingerprint=None,
    )
    return TrialRecord(identity=identity, result=result, dt=0.02)


def test_trial_files_and_curves_keep_the_held_out_numbers(pair, tmp_path: Path) -> None:
    _, plain, held = pair
    rec = _record(held)
    write_trial(tmp_path / "t.npz", rec)
    back = read_trial(tmp_path / "t.npz")
    for name in ("held_out_mean", "held_out_worst", "held_out_out_of_bounds", "evaluation_time"):
        np.testing.assert_array_equal(getattr(back.result, name), getattr(rec.result, name))
    np.testing.assert_array_equal(back.result.held_out_returns, rec.result.held_out_returns)
    np.testing.assert_array_equal(back.result.held_out_crashes, rec.result.held_out_crashes)
    np.testing.assert_array_equal(back.result.held_out_starts, rec.result.held_out_starts)
    assert back.result.has_held_out and not _record(plain).result.has_held_out
    write_curves(tmp_path / "curves.csv", [rec, _record(plain, agent="b")])
    curves = read_curves(tmp_path / "curves.csv")
    np.testing.assert_array_equal(curves.matrix("a", "held_out_mean")[0], rec.result.held_out_mean)
    # the timing columns to the microsecond: within half a microsecond, and not to the last bit
    for column, measured in (
        ("evaluation_time_s", rec.result.evaluation_time),
        ("wall_time_s", rec.result.wall_time),
    ):
        seconds = curves.matrix("a", column)[0]
        np.testing.assert_allclose(seconds, measured, rtol=0, atol=5e-7, err_msg=column)
        assert np.array_equal(seconds, np.round(seconds, 6)), column
    assert np.all(np.isnan(curves.matrix("b", "held_out_worst")))


def test_older_files_without_the_held_out_columns_still_read(pair, tmp_path: Path) -> None:
    committed = Path(__file__).resolve().parents[2] / "docs" / "results" / "curves.csv"
    curves = read_curves(committed)
    agent = curves.agents[0]
    assert np.all(np.isnan(curves.matrix(agent, "held_out_mean")))
    assert np.all(curves.matrix(agent, "evaluation_time_s") == 0.0)
    # a trial file of the same age: no held-out arrays in it
    rec = _record(pair[1])
    path = tmp_path / "old.npz"
    write_trial(path, rec)
    with np.load(path) as data:
        arrays = {
            k: data[k]
            for k in data.files
            if not k.startswith("held_out") and k != "evaluation_time"
        }
    np.savez_compressed(path, **arrays)
    old = read_trial(path)
    assert np.all(np.isnan(old.result.held_out_mean)) and old.result.held_out_returns.size == 0


def test_a_bad_start_distribution_stops_a_study_before_any_trial(tmp_path: Path) -> None:
    cfg = dataclasses.replace(_short(), evaluation=EvaluationConfig(spread=(0.1,) * 4))
    with pytest.raises(ValueError, match=r"Agent 'paper-ffa'.*'evaluation.spread'.*6 entries"):
        run_study({"paper-ffa": cfg}, tmp_path / "study", trials=1, root_seed=0)
    assert not trial_path(tmp_path / "study", "paper-ffa", 0).exists()
    assert not (tmp_path / "study" / "curves.csv").exists()


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("evaluation.spread=[0.1, 0.2]", r"'evaluation.spread'.*6 entries.*Got \[0.1, 0.2\]"),
        ("evaluation.spread=[0.1, 0.1, 0.1, -0.1, 0.1, 0.1]", r"'spread'.*>= 0"),
        ("evaluation.starts=0", r"'starts'.*int >= 1. Got 0"),
    ],
)
def test_the_command_refuses_a_bad_table_with_exit_2(tmp_path: Path, capsys, override, message):
    from flexhdp.cli import main

    out = tmp_path / "study"
    argv = ["experiment", "paper-ffa", "--set", override, "--trials", "1", "--episodes", "2"]
    assert main([*argv, "--jobs", "1", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert not (out / "trials").exists()
