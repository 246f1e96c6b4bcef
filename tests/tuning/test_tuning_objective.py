"""The tuning objective: window statistics, trial statistics and failed trials."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexhdp.results import TrialResult
from flexhdp.tuning import ObjectiveSpec


def _result(returns, trajectories=None) -> TrialResult:
    n = len(returns)
    return TrialResult(
        returns=np.asarray(returns, dtype=float),
        steps=np.full(n, 150),
        memory_sizes={m: np.zeros(n, dtype=np.int64) for m in ("actor", "critic", "model")},
        wall_time=np.zeros(n),
        phase=np.ones(n, dtype=np.int64),
        trajectories=trajectories or {},
        state_names=("x", "z", "xdot", "zdot", "theta", "thetadot"),
        action_names=("a1", "a2"),
    )


def test_default_is_the_mean_return_of_the_last_20_episodes():
    returns = np.arange(-100.0, 0.0)  # 100 episodes
    spec = ObjectiveSpec()
    assert spec.trial_score(_result(returns)) == pytest.approx(np.mean(returns[-20:]))
    assert ObjectiveSpec(window=5, trial_statistic="median").trial_score(
        _result(returns)
    ) == pytest.approx(-3.0)
    # A window longer than the trial uses every episode.
    assert ObjectiveSpec(window=500).trial_score(_result(returns)) == pytest.approx(-50.5)


def test_median_over_trials_absorbs_a_minority_of_failures():
    spec = ObjectiveSpec()
    assert spec.combine([-3.0, -1.0, -2.0]) == -2.0
    assert spec.combine([-3.0, -1.0, -math.inf]) == -3.0  # 1 of 3 failed
    assert spec.combine([-4.0, -3.0, -1.0, -math.inf]) == -3.5
    assert spec.combine([-1.0, -math.inf]) == -math.inf  # half failed
    assert spec.combine([-1.0, math.nan, -2.0]) == -2.0  # NaN counts as a failure
    assert ObjectiveSpec(statistic="mean").combine([-1.0, -3.0]) == -2.0
    assert ObjectiveSpec(statistic="mean").combine([-1.0, -math.inf]) == -math.inf
    assert spec.trial_score(_result([-1.0, math.inf])) == -math.inf


def test_abs_error_metric_is_the_original_codes_z_error():
    t = 4
    states = np.zeros((t + 1, 6))
    states[:, 1] = [-9.0, -9.5, -10.0, -10.5, -99.0]  # the final state is not scored
    trajectories = {2: {"states": states}, 3: {"states": states * 0 - 10.0}}
    spec = ObjectiveSpec.parse("abs_error:z=-10,window=2,trial_statistic=mean")
    assert spec.record_episodes(3) == (2, 3)
    assert spec.trial_score(_result([0.0, 0.0, 0.0], trajectories)) == pytest.approx(-1.0)
    with pytest.raises(ValueError, match="trajectory of episode 2"):
        spec.trial_score(_result([0.0, 0.0, 0.0], {3: trajectories[3]}))
    with pytest.raises(ValueError, match="'q' is not a state"):
        ObjectiveSpec(metric="abs_error", state="q").trial_score(
            _result([0.0], {1: trajectories[2]})
        )


def test_parse_and_round_trip():
    spec = ObjectiveSpec.parse("return,window=10,statistic=mean")
    assert spec == ObjectiveSpec(window=10, statistic="mean")
    assert ObjectiveSpec.from_dict(spec.to_dict()) == spec
    assert spec.record_episodes(150) == ()
    assert "last 10 episodes" in spec.describe()


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("reward", "'metric' parameter of ObjectiveSpec"),
        ("return,window=0", "'window' parameter of ObjectiveSpec must be an int >= 1. Got 0"),
        ("return,window=x", "'window' objective option must be an int"),
        ("return,statistic=max", "'statistic' parameter"),
        ("return,colour=red", "objective option 'colour=red'"),
        ("abs_error:z=high", "'target' objective option must be a float"),
    ],
)
def test_bad_objectives(text, match):
    with pytest.raises(ValueError, match=match):
        ObjectiveSpec.parse(text)


def test_greedy_metric_scores_the_greedy_returns_of_the_window():
    returns = np.arange(-100.0, 0.0)
    greedy = np.full(100, np.nan)
    greedy[-5:] = [-50.0, -40.0, -30.0, -20.0, -10.0]
    result = _result(returns)
    object.__setattr__(result, "greedy_returns", greedy)
    spec = ObjectiveSpec.parse("greedy,window=5,trial_statistic=median")
    assert spec.trial_score(result) == -30.0
    assert "greedy return" in spec.describe()
    # a window with an episode that was not evaluated is an error, not a silent NaN
    with pytest.raises(ValueError, match="evaluation_interval must be 1"):
        ObjectiveSpec.parse("greedy,window=6").trial_score(result)
