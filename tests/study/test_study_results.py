"""Result files: atomic writes and exact round trips."""

from __future__ import annotations

import numpy as np
import pytest
from study_helpers import assert_same_records

from flexhdp import results
from flexhdp.results import FailureRecord, Flight, TrialRecord


def _record(agent: str = "a", trial: int = 3, episodes: int = 5) -> TrialRecord:
    rng = np.random.default_rng(trial)
    return TrialRecord(
        agent=agent,
        trial=trial,
        seed_entropy=2018,
        spawn_key=(12345, trial),
        returns=rng.normal(-500.0, 100.0, episodes),
        steps=rng.integers(1, 151, episodes),
        phase=np.array([1] * (episodes - 2) + [2, 2]),
        memory_sizes={k: rng.integers(0, 9000, episodes) for k in ("actor", "critic", "model")},
        wall_time=rng.uniform(0, 1, episodes),
        trajectories={
            episodes: {
                "states": rng.normal(size=(11, 6)),
                "actions": rng.normal(size=(10, 2)),
                "policy_actions": rng.normal(size=(10, 2)),
            }
        },
        state_names=("x", "z", "xdot", "zdot", "theta", "thetadot"),
        action_names=("a1", "a2"),
        dt=0.02,
    )


def test_trial_record_round_trip(tmp_path):
    rec = _record()
    path = results.trial_path(tmp_path, rec.agent, rec.trial)
    results.write_trial(path, rec)
    assert path.name == "trial-0003.npz"
    back = results.read_trial(path)
    assert_same_records(rec, back)
    np.testing.assert_array_equal(back.wall_time, rec.wall_time)
    assert back.state_names == rec.state_names and back.dt == 0.02
    assert list(path.parent.iterdir()) == [path]  # no temporary file left behind


def test_failure_round_trip(tmp_path):
    rec = FailureRecord("a", 1, 7, (1, 1), "RuntimeError", "boom", "Traceback ...", 0.5)
    path = results.failure_path(tmp_path, "a", 1)
    results.write_failure(path, rec)
    assert results.read_failure(path) == rec


def test_curves_round_trip_is_exact(tmp_path):
    recs = [_record("b", 0), _record("b", 1), _record("a", 0)]
    results.write_curves(tmp_path / "curves.csv", recs)
    curves = results.read_curves(tmp_path / "curves.csv")
    assert curves.agents == ["b", "a"]
    np.testing.assert_array_equal(curves.matrix("b"), np.stack([r.returns for r in recs[:2]]))
    np.testing.assert_array_equal(
        curves.matrix("a", "model_size"), recs[2].memory_sizes["model"][None]
    )
    np.testing.assert_array_equal(curves.episodes("a"), np.arange(1, 6))
    with pytest.raises(KeyError, match="agent 'c'"):
        curves.matrix("c")


def test_read_curves_rejects_other_csv(tmp_path):
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a curves file"):
        results.read_curves(tmp_path / "x.csv")


def test_trajectories_round_trip(tmp_path):
    rec = _record()
    traj = rec.trajectories[5]
    flight = Flight(
        "a",
        3,
        5,
        traj["states"],
        traj["actions"],
        traj["policy_actions"],
        rec.state_names,
        rec.action_names,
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
