"""Result files: atomic writes and exact round trips."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from study_helpers import assert_same_records

from flexhdp import results
from flexhdp.results import FailureRecord, Flight, TrialIdentity, TrialRecord, TrialResult


def _record(agent: str = "a", trial: int = 3, episodes: int = 5) -> TrialRecord:
    rng = np.random.default_rng(trial)
    result = TrialResult(
        returns=rng.normal(-500.0, 100.0, episodes),
        steps=rng.integers(1, 151, episodes),
        phase=np.array([1] * (episodes - 2) + [2, 2]),
        memory_sizes={k: rng.integers(0, 9000, episodes) for k in ("actor", "critic", "model")},
        wall_time=rng.uniform(0, 1, episodes),
        # measured after every 2nd episode and the last
        greedy_returns=np.where(np.arange(1, episodes + 1) % 2 == 0, -100.0 - trial, np.nan),
        trajectories={
            episodes: {
                "states": rng.normal(size=(11, 6)),
                "actions": rng.normal(size=(10, 2)),
                "policy_actions": rng.normal(size=(10, 2)),
            }
        },
        state_names=("x", "z", "xdot", "zdot", "theta", "thetadot"),
        action_names=("a1", "a2"),
    )
    identity = TrialIdentity(agent, trial, 2018, (12345, trial), episodes, None)
    return TrialRecord(identity=identity, result=result, dt=0.02)


def test_trial_record_round_trip(tmp_path):
    rec = _record()
    path = results.trial_path(tmp_path, rec.agent, rec.trial)
    results.write_trial(path, rec)
    assert path.name == "trial-0003.npz"
    back = results.read_trial(path)
    assert_same_records(rec, back)
    np.testing.assert_array_equal(back.result.wall_time, rec.result.wall_time)
    assert back.result.state_names == rec.result.state_names and back.dt == 0.02
    assert list(path.parent.iterdir()) == [path]  # no temporary file left behind


def test_failure_round_trip(tmp_path):
    identity = TrialIdentity("a", 1, 7, (1, 1), None, None)
    rec = FailureRecord(identity, "RuntimeError", "boom", "Traceback ...", 0.5)
    path = results.failure_path(tmp_path, "a", 1)
    results.write_failure(path, rec)
    assert results.read_failure(path) == rec


def test_curves_round_trip_is_exact(tmp_path):
    recs = [_record("b", 0), _record("b", 1), _record("a", 0)]
    results.write_curves(tmp_path / "curves.csv", recs)
    curves = results.read_curves(tmp_path / "curves.csv")
    assert curves.agents == ["b", "a"]
    np.testing.assert_array_equal(
        curves.matrix("b"), np.stack([r.result.returns for r in recs[:2]])
    )
    np.testing.assert_array_equal(
        curves.matrix("a", "model_size"), recs[2].result.memory_sizes["model"][None]
    )
    np.testing.assert_array_equal(curves.episodes("a"), np.arange(1, 6))
    with pytest.raises(KeyError, match="agent 'c'"):
        curves.matrix("c")


def test_curves_keep_the_greedy_returns_and_their_gaps(tmp_path):
    recs = [_record("a", 0), _record("a", 1)]
    recs[0].result.greedy_returns[-1] = -0.1 + 1e-17  # a value repr must round-trip
    results.write_curves(tmp_path / "curves.csv", recs)
    text = (tmp_path / "curves.csv").read_text().splitlines()
    assert text[0].split(",")[3:5] == ["return", "greedy_return"]
    assert text[1].split(",")[4] == ""  # episode 1: not measured, left empty
    greedy = results.read_curves(tmp_path / "curves.csv").matrix("a", "greedy_return")
    np.testing.assert_array_equal(greedy, np.stack([r.result.greedy_returns for r in recs]))


def test_curves_of_a_study_without_greedy_returns_read_as_nan(tmp_path):
    """Files written before the greedy evaluation existed have no greedy_return column."""
    rec = _record("a", 0)
    results.write_curves(tmp_path / "curves.csv", [rec])
    rows = [line.split(",") for line in (tmp_path / "curves.csv").read_text().splitlines()]
    old = "\n".join(",".join(r[:4] + r[5:]) for r in rows) + "\n"
    (tmp_path / "old.csv").write_text(old)
    curves = results.read_curves(tmp_path / "old.csv")
    np.testing.assert_array_equal(curves.matrix("a"), rec.result.returns[None])
    assert np.isnan(curves.matrix("a", "greedy_return")).all()
    # an empty training return is still damage, not a missing measurement
    rows[1][3] = ""
    (tmp_path / "bad.csv").write_text("\n".join(",".join(r) for r in rows) + "\n")
    with pytest.raises(ValueError, match=r"bad\.csv"):
        results.read_curves(tmp_path / "bad.csv")


def test_trial_files_without_greedy_returns_read_as_nan(tmp_path):
    rec = _record()
    path = tmp_path / "t.npz"
    results.write_trial(path, rec)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != "greedy_returns"}
    np.savez_compressed(path, **arrays)
    back = results.read_trial(path)
    assert (
        back.result.greedy_returns.shape == rec.result.returns.shape
        and np.isnan(back.result.greedy_returns).all()
    )


def test_a_learner_without_memories_or_phases_records_none(tmp_path):
    """A baseline's result has no phase and no memory sizes: its file and its curves rows hold
    none (no placeholder), and read back as such beside a trial that has both."""
    rec = _record()
    bare = TrialResult(
        returns=rec.result.returns, steps=rec.result.steps, wall_time=rec.result.wall_time
    )
    assert bare.phase is None and bare.memory_sizes == {}
    other = TrialRecord(dataclasses.replace(rec.identity, agent="b"), bare, 0.02)
    path = tmp_path / "t.npz"
    results.write_trial(path, other)
    with np.load(path) as data:
        assert "phase" not in data.files and not any(k.startswith("memory_") for k in data.files)
    back = results.read_trial(path)
    assert back.result.phase is None and back.result.memory_sizes == {}
    np.testing.assert_array_equal(back.result.returns, rec.result.returns)
    results.write_curves(tmp_path / "curves.csv", [rec, other])
    curves = results.read_curves(tmp_path / "curves.csv")
    np.testing.assert_array_equal(curves.matrix("a", "phase")[0], rec.result.phase)
    assert np.all(curves.matrix("b", "phase") == -1)  # an empty cell: no phase
    assert np.all(curves.matrix("b", "actor_size") == -1)


def test_read_curves_rejects_other_csv(tmp_path):
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a curves file"):
        results.read_curves(tmp_path / "x.csv")


def test_trajectories_round_trip(tmp_path):
    rec = _record()
    traj = rec.result.trajectories[5]
    flight = Flight(
        "a",
        3,
        5,
        traj["states"],
        traj["actions"],
        traj["policy_actions"],
        rec.result.state_names,
        rec.result.action_names,
        0.02,
        -123.5,
    )
    results.write_trajectories(tmp_path / "t.npz", [flight])
    (back,) = results.read_trajectories(tmp_path / "t.npz")
    assert back.key == "a/trial-0003/episode-0005"
    np.testing.assert_array_equal(back.states, flight.states)
    assert back.episode_return == -123.5
    np.testing.assert_allclose(back.time[-1], 10 * 0.02)


def test_atomic_write_keeps_old_file_on_error(tmp_path):
    path = tmp_path / "f.txt"
    results.atomic_write_text(path, "old")
    with pytest.raises(RuntimeError), results.atomic_write(path, "w") as fh:
        fh.write("partial")
        raise RuntimeError("killed while writing")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]
