"""Helpers of the study tests (a module of its own: conftest names are not unique)."""

from __future__ import annotations

import numpy as np

from flexhdp.config import ExperimentConfig, apply_overrides, load_config

#: A few episodes with small memories; the FFA's phase 2 starts early so that the expansion,
#: the hold and phase 2 are all exercised.
TINY = [
    "episodes=6",
    "record_episodes=[1]",
    "agent.actor.capacity=300",
    "agent.critic.capacity=300",
    "agent.model.capacity=150",
]
TINY_FFA = [*TINY, "curriculum.phases.0.start_episode=4", "curriculum.phases.0.hold_episodes=1"]


def tiny_configs() -> dict[str, ExperimentConfig]:
    """paper-sfa and paper-ffa, shrunk to a fraction of a second per trial."""
    return {
        "paper-sfa": apply_overrides(load_config("paper-sfa"), TINY),
        "paper-ffa": apply_overrides(load_config("paper-ffa"), TINY_FFA),
    }


def assert_same_records(a, b) -> None:
    """Two TrialRecords hold the same results (timings excluded)."""
    assert (a.agent, a.trial, a.identity.seed_entropy, a.identity.spawn_key) == (
        b.agent,
        b.trial,
        b.identity.seed_entropy,
        b.identity.spawn_key,
    )
    a, b = a.result, b.result
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.steps, b.steps)
    np.testing.assert_array_equal(a.phase, b.phase)
    np.testing.assert_array_equal(a.greedy_returns, b.greedy_returns)  # NaN == NaN here
    assert a.memory_sizes.keys() == b.memory_sizes.keys()
    for k in a.memory_sizes:
        np.testing.assert_array_equal(a.memory_sizes[k], b.memory_sizes[k])
    assert [repr(d) for d in a.decisions] == [repr(d) for d in b.decisions]  # NaN where none
    assert a.trajectories.keys() == b.trajectories.keys()
    for e in a.trajectories:
        for k in a.trajectories[e]:
            np.testing.assert_array_equal(a.trajectories[e][k], b.trajectories[e][k])


def assert_same_study(dir_a, dir_b) -> None:
    """Two results directories hold the same study results, timing fields excluded."""
    from flexhdp import results

    for name in (results.CONFIG, results.FLIGHT_STATS):
        assert (dir_a / name).read_bytes() == (dir_b / name).read_bytes(), name
    decisions = [(d / results.DECISIONS) for d in (dir_a, dir_b)]
    assert decisions[0].is_file() == decisions[1].is_file()
    if decisions[0].is_file():
        assert decisions[0].read_bytes() == decisions[1].read_bytes()
    ca = results.read_curves(dir_a / results.CURVES).columns
    cb = results.read_curves(dir_b / results.CURVES).columns
    assert ca.keys() == cb.keys()
    for name in ca:
        if name != "wall_time_s":
            np.testing.assert_array_equal(ca[name], cb[name], err_msg=name)
    fa = results.read_trajectories(dir_a / results.TRAJECTORIES)
    fb = results.read_trajectories(dir_b / results.TRAJECTORIES)
    assert [f.key for f in fa] == [f.key for f in fb]
    for x, y in zip(fa, fb, strict=True):
        np.testing.assert_array_equal(x.states, y.states)
        np.testing.assert_array_equal(x.actions, y.actions)
    ma = results.read_json(dir_a / results.MANIFEST)
    mb = results.read_json(dir_b / results.MANIFEST)
    for m in (ma, mb):
        m.pop("timings")
        m.pop("environment")
    assert ma == mb
    files_a = sorted(p.relative_to(dir_a) for p in (dir_a / results.TRIALS_DIR).rglob("*"))
    files_b = sorted(p.relative_to(dir_b) for p in (dir_b / results.TRIALS_DIR).rglob("*"))
    assert files_a == files_b
    for rel in files_a:
        if rel.suffix == ".npz":
            assert_same_records(results.read_trial(dir_a / rel), results.read_trial(dir_b / rel))
