"""A saved agent continues exactly: loaded and trained on, it gives the uninterrupted trial's
numbers bit for bit (exact by construction: the same code on the same doubles)."""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.agents import continue_trial, load_trial, save_trial
from flexhdp.config import config_from_dict, config_to_dict, load_config
from flexhdp.results import TrialResult
from flexhdp.training import run_trial
from flexhdp.trial_state import start_trial

SEED = np.random.SeedSequence(2018, spawn_key=(7, 0))


def _scripted(preset: str = "flexhdp-ffa") -> object:
    """``preset`` over 60 episodes, its expansion (a2, theta, thetadot) at episode 42."""
    d = config_to_dict(load_config(preset))
    d["episodes"] = 60
    d["record_episodes"] = [41, 43, 60]
    d["curriculum"]["phases"][0]["start_episode"] = 42
    return config_from_dict(d)


def _automatic() -> object:
    """ffa-auto over 60 episodes with short tries, so that rounds of tries fall in it."""
    d = config_to_dict(load_config("ffa-auto"))
    d["episodes"] = 60
    d["record_episodes"] = [45, 60]
    d["curriculum"]["auto"].update(warmup=10, window=10, try_episodes=6, score_episodes=3)
    return config_from_dict(d)


def _assert_same(a: TrialResult, b: TrialResult) -> None:
    for name in ("returns", "steps", "phase", "greedy_returns"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in a.memory_sizes:
        np.testing.assert_array_equal(a.memory_sizes[name], b.memory_sizes[name], err_msg=name)
    assert a.trajectories.keys() == b.trajectories.keys()
    for e, flight in a.trajectories.items():
        for key, value in flight.items():
            np.testing.assert_array_equal(value, b.trajectories[e][key], err_msg=f"{e} {key}")


def _continued(config: object, stop: int, tmp_path, check=lambda state: None) -> TrialResult:
    """The trial run to ``stop``, saved, loaded from the file and run to its end."""
    state = start_trial(config, SEED)
    continue_trial(state, stop)
    check(state)
    path = save_trial(tmp_path / f"after-{stop}.npz", state, SEED)
    state.close()
    loaded, seed = load_trial(path)
    assert loaded.episodes_done == stop and seed.spawn_key == SEED.spawn_key
    try:
        return continue_trial(loaded)
    finally:
        loaded.close()


@pytest.mark.parametrize("stop", [40, 42, 44])  # before the expansion, at it, in its hold
def test_a_saved_flexible_agent_continues_bit_for_bit(stop: int, tmp_path) -> None:
    config = _scripted()
    whole = run_trial(config, SEED)
    assert whole.phase[40] == 1 and whole.phase[41] == 2  # the expansion is in the trial
    rest = _continued(config, stop, tmp_path)
    assert rest.returns.shape == (60 - stop,)
    cut = TrialResult(
        returns=whole.returns[stop:],
        steps=whole.steps[stop:],
        memory_sizes={k: v[stop:] for k, v in whole.memory_sizes.items()},
        wall_time=whole.wall_time[stop:],
        phase=whole.phase[stop:],
        trajectories={e: f for e, f in whole.trajectories.items() if e > stop},
        greedy_returns=whole.greedy_returns[stop:],
    )
    _assert_same(rest, cut)


def test_a_saved_global_plant_model_continues_bit_for_bit(tmp_path) -> None:
    config = _scripted("ffa-global-model")
    whole = run_trial(config, SEED)
    rest = _continued(config, 44, tmp_path)
    np.testing.assert_array_equal(rest.returns, whole.returns[44:])
    np.testing.assert_array_equal(rest.greedy_returns, whole.greedy_returns[44:])


def test_a_saved_automatic_curriculum_continues_bit_for_bit(tmp_path) -> None:
    config = _automatic()
    whole = run_trial(config, SEED)
    events = [(d.episode, d.event) for d in whole.decisions]
    # a save in the middle of a round of tries: a try began before episode 40 and ends after
    tries = [e for e, kind in events if kind == "try"]
    stop = next(e + 2 for e in tries if e + 2 <= 50)

    def mid_round(state) -> None:  # the copy kept aside and a try in progress are saved too
        assert state.curriculum._snapshot is not None and state.curriculum._trying is not None

    rest = _continued(config, stop, tmp_path, mid_round)
    np.testing.assert_array_equal(rest.returns, whole.returns[stop:])
    np.testing.assert_array_equal(rest.phase, whole.phase[stop:])
    np.testing.assert_array_equal(rest.greedy_returns, whole.greedy_returns[stop:])
    assert [repr(d) for d in rest.decisions] == [repr(d) for d in whole.decisions]


def test_a_saved_agent_is_the_same_file_after_a_round_trip(tmp_path) -> None:
    state = start_trial(_scripted(), SEED)
    continue_trial(state, 3)
    first = save_trial(tmp_path / "a.npz", state, SEED)
    state.close()
    loaded, seed = load_trial(first)
    second = save_trial(tmp_path / "b.npz", loaded, seed)
    loaded.close()
    a, b = np.load(first), np.load(second)
    assert sorted(a.files) == sorted(b.files)
    for name in a.files:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
