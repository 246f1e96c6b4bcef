"""The history file: resume after a kill gives the uninterrupted run's history exactly."""

from __future__ import annotations

import json
import math
import os

import pytest
from tuning_helpers import synthetic

from flexhdp.tuning import EvaluationOutcome, TuningHistory, tune, tune_function

N, M = 9, 4  # total evaluations; a kill after M of them


class Killed(BaseException):
    """Stands for the process being killed mid-evaluation (not an Exception: never caught)."""


def _comparable(records):
    return [(r.index, r.source, r.params, r.objective) for r in records]


def test_a_killed_run_resumes_to_the_uninterrupted_history(tmp_path, synthetic_space):
    kw = {"evaluations": N, "initial": 3, "name": "synthetic"}
    full = tune_function(synthetic, synthetic_space, tmp_path / "full", **kw)

    calls = []

    def killed_after_m(params):
        if len(calls) == M:
            raise Killed
        calls.append(params)
        return synthetic(params)

    with pytest.raises(Killed):
        tune_function(killed_after_m, synthetic_space, tmp_path / "cut", **kw)
    lines = (tmp_path / "cut" / "history.jsonl").read_text().splitlines()
    assert len(lines) == 1 + M  # header + the M finished evaluations, nothing torn
    # The restarted process runs the same command.
    resumed = tune_function(synthetic, synthetic_space, tmp_path / "cut", **kw)
    assert resumed.new_evaluations == N - M
    assert _comparable(resumed.records) == _comparable(full.records)
    # The same command after completion evaluates nothing new.
    again = tune_function(synthetic, synthetic_space, tmp_path / "full", **kw)
    assert again.new_evaluations == 0
    assert _comparable(again.records) == _comparable(full.records)
    # A larger budget extends a finished run.
    more = tune_function(
        synthetic, synthetic_space, tmp_path / "full", **{**kw, "evaluations": N + 1}
    )
    assert more.new_evaluations == 1 and _comparable(more.records[:N]) == _comparable(full.records)


def test_different_settings_in_an_existing_directory_are_an_error(tmp_path, synthetic_space):
    tune_function(synthetic, synthetic_space, tmp_path, evaluations=2, initial=2)
    before = (tmp_path / "history.jsonl").read_bytes()
    with pytest.raises(ValueError, match=r"different settings \(seed differ\)"):
        tune_function(synthetic, synthetic_space, tmp_path, evaluations=3, initial=2, seed=1)
    smaller = type(synthetic_space)(synthetic_space.parameters[:2])
    with pytest.raises(ValueError, match=r"space\.parameter differ"):
        tune_function(synthetic, smaller, tmp_path, evaluations=3, initial=2)
    assert (tmp_path / "history.jsonl").read_bytes() == before
    (tmp_path / "other.jsonl").write_text('{"kind": "curve"}\n')
    with pytest.raises(ValueError, match="not a flexhdp tuning history"):
        TuningHistory(tmp_path / "other.jsonl", {})


def test_failed_evaluations_are_recorded_not_raised(tmp_path, synthetic_space):
    def flaky(params, index):
        if index == 1:
            raise RuntimeError("diverged")
        if index == 2:
            return EvaluationOutcome(-math.inf, (-math.inf, -1.0), ("trial 0: NonFiniteReturn",))
        return EvaluationOutcome.from_value(synthetic(params))

    history = TuningHistory(tmp_path / "history.jsonl", {"case": "flaky"})
    result = tune(flaky, synthetic_space, history, evaluations=6, initial=3, seed=0)
    assert len(result.records) == 6
    assert result.records[1].objective == -math.inf
    assert result.records[1].failures == ("RuntimeError: diverged",)
    assert result.best is not None and math.isfinite(result.best.objective)
    rows = [json.loads(x) for x in (tmp_path / "history.jsonl").read_text().splitlines()[1:]]
    assert rows[1]["objective"] is None and rows[2]["trial_scores"] == [None, -1.0]
    # Reloaded, failures are -inf again, and the run continues from them.
    reloaded = TuningHistory(tmp_path / "history.jsonl", {"case": "flaky"})
    assert reloaded.records == result.records
    assert tune(flaky, synthetic_space, reloaded, evaluations=6, initial=3).new_evaluations == 0


def test_start_point_is_evaluated_first(tmp_path, synthetic_space):
    start = {"x1": 3.0, "x2": 2, "x3": 3e-3}
    result = tune_function(
        synthetic, synthetic_space, tmp_path, evaluations=3, initial=1, start=start
    )
    assert [r.source for r in result.records] == ["start", "random", "expected-improvement"]
    assert result.records[0].params == start
    with pytest.raises(
        ValueError,
        match=r"'x2' parameter of the search space must be an int in \[0, 15\]\. Got 2\.5",
    ):
        tune_function(
            synthetic, synthetic_space, tmp_path / "bad", evaluations=1, start={**start, "x2": 2.5}
        )


def test_history_files_get_ordinary_permissions(tmp_path, synthetic_space):
    tune_function(synthetic, synthetic_space, tmp_path, evaluations=1, initial=1)
    umask = os.umask(0)
    os.umask(umask)
    mode = (tmp_path / "history.jsonl").stat().st_mode & 0o777
    assert mode == 0o666 & ~umask
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]  # no leftovers


def test_a_configuration_holding_infinity_has_a_history(tmp_path):
    """JSON has no infinity: the pendulum's max_age = inf is written as its text, and the history
    opens again under the same settings."""
    from flexhdp.config import apply_overrides, load_config
    from flexhdp.tuning import TuningSettings, default_space
    from flexhdp.tuning.tuner import history_settings

    config = load_config("pendulum")
    assert config.agent.max_age == math.inf
    kw = {"trials": 2, "seed": 1, "initial": 2, "use_start": True, "xi": 0.01}
    settings = history_settings(config, default_space("pendulum"), TuningSettings(**kw))
    assert settings["config"]["agent"]["max_age"] == "inf"
    TuningHistory(tmp_path / "history.jsonl", settings)
    assert TuningHistory(tmp_path / "history.jsonl", settings).fingerprint
    other = apply_overrides(config, ["agent.max_age=45.0"])
    with pytest.raises(ValueError, match=r"different settings \(config.agent.max_age differ\)"):
        TuningHistory(
            tmp_path / "history.jsonl",
            history_settings(other, default_space("pendulum"), TuningSettings(**kw)),
        )
