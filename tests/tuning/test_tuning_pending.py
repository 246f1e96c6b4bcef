"""A campaign killed mid-evaluation keeps the evaluation's finished trials (pending.json) and,
started again, runs only the others, to the history of an uninterrupted campaign."""

from __future__ import annotations

import json
import math

import pytest
from tuning_helpers import SMALL_SFA_SPACE, TINY_SFA

from flexhdp.config import apply_overrides, load_config
from flexhdp.training import run_trial
from flexhdp.tuning import TuningSettings, load_space, tune_config
from flexhdp.tuning.evaluator import PENDING_FILE, PendingEvaluation

TRIALS = 3


class Killed(BaseException):
    """Stands for the process being killed (not an Exception: no layer catches it)."""


#: The trials that ran, as (evaluation's alpha_actor, trial index); a kill after ``KILL_AFTER``.
CALLS: list[tuple[float, int]] = []
KILL_AFTER: list[int] = []


def counted_trial(config, seed, *, record_episodes=None):
    if KILL_AFTER and len(CALLS) == KILL_AFTER[0]:
        raise Killed
    CALLS.append((config.agent.alpha_actor, seed.spawn_key[-1]))
    return run_trial(config, seed, record_episodes=record_episodes)


@pytest.fixture
def setup(tmp_path):
    path = tmp_path / "space.toml"
    path.write_text(SMALL_SFA_SPACE)
    config = apply_overrides(load_config("paper-sfa"), TINY_SFA)
    CALLS.clear()
    KILL_AFTER.clear()
    yield config, load_space(path)
    CALLS.clear()
    KILL_AFTER.clear()


def _tune(config, space, out, log=None, evaluations=3):
    return tune_config(
        config,
        space,
        out,
        TuningSettings(evaluations=evaluations, initial=1, trials=TRIALS, seed=3, n_jobs=1),
        trial_fn=counted_trial,
        log=log,
    )


def _comparable(records):
    return [(r.index, r.source, r.params, r.objective, r.trial_scores) for r in records]


def test_a_kill_mid_evaluation_loses_only_the_running_trial(tmp_path, setup):
    config, space = setup
    full = _tune(config, space, tmp_path / "full")
    assert len(CALLS) == 3 * TRIALS
    assert not (tmp_path / "full" / PENDING_FILE).exists()  # removed with each evaluation

    # Killed in evaluation 1, after its first two trials.
    CALLS.clear()
    KILL_AFTER.append(TRIALS + 2)
    cut = tmp_path / "cut"
    with pytest.raises(Killed):
        _tune(config, space, cut)
    kept = json.loads((cut / PENDING_FILE).read_text())
    assert kept["index"] == 1 and sorted(kept["trials"]) == ["0", "1"]
    assert kept["params"] == full.records[1].params
    assert kept["wall_time"] > 0

    CALLS.clear()
    KILL_AFTER.clear()
    lines = []
    resumed = _tune(config, space, cut, log=lines.append)
    # evaluation 1's third trial, then evaluation 2's three: nothing finished ran twice
    alpha_1 = full.records[1].params["alpha_actor"]
    assert CALLS[0] == (alpha_1, 2) and len(CALLS) == 1 + TRIALS
    assert _comparable(resumed.records) == _comparable(full.records)
    assert any("evaluation 1: 2 of 3 trials kept" in line for line in lines)
    assert resumed.records[1].wall_time >= kept["wall_time"]  # the killed run's time counts
    assert not (cut / PENDING_FILE).exists()


def test_a_pending_file_of_other_settings_is_ignored(tmp_path, setup):
    config, space = setup
    out = tmp_path / "run"
    _tune(config, space, out)
    reference = _tune(config, space, tmp_path / "reference").records
    # A file from another campaign (another fingerprint) at the next index: not trusted.
    stale = PendingEvaluation.open(out / PENDING_FILE, "0" * 64, 3, {"alpha_actor": 0.5})
    stale.record(0, 123.0, None, 1.0)
    CALLS.clear()
    more = _tune(config, space, out, evaluations=4)
    assert len(CALLS) == TRIALS  # all of evaluation 3's trials ran
    assert 123.0 not in more.records[3].trial_scores
    assert _comparable(more.records[:3]) == _comparable(reference)


def test_the_kept_file_round_trips_failures_and_rejects_another_candidate(tmp_path):
    path = tmp_path / PENDING_FILE
    pending = PendingEvaluation.open(path, "f" * 64, 2, {"a": 0.1, "k": 3, "c": "auto"})
    pending.record(1, -math.inf, "FloatingPointError: diverged", 5.0)
    pending.record(0, -12.5, None, 9.0)
    again = PendingEvaluation.open(path, "f" * 64, 2, {"a": 0.1, "k": 3, "c": "auto"})
    assert again.scores == {0: -12.5, 1: -math.inf}
    assert again.failures == {1: "FloatingPointError: diverged"}
    assert again.wall_time == 9.0
    for fingerprint, index, params in [
        ("e" * 64, 2, {"a": 0.1, "k": 3, "c": "auto"}),
        ("f" * 64, 3, {"a": 0.1, "k": 3, "c": "auto"}),
        ("f" * 64, 2, {"a": 0.2, "k": 3, "c": "auto"}),
    ]:
        other = PendingEvaluation.open(path, fingerprint, index, params)
        assert other.scores == {} and other.wall_time == 0.0
    path.write_text("{torn")
    assert PendingEvaluation.open(path, "f" * 64, 2, {"a": 0.1}).scores == {}
    edited = {"fingerprint": "f" * 64, "index": 2, "params": {"a": 0.1}, "trials": {"0": 5}}
    path.write_text(json.dumps(edited))
    assert PendingEvaluation.open(path, "f" * 64, 2, {"a": 0.1}).scores == {}
