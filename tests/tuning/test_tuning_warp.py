"""--warp symlog: the Gaussian process is fitted to sign(y) log(1 + |y|), nothing else changes."""

from __future__ import annotations

import json
import math

import pytest
from tuning_helpers import synthetic

from flexhdp.config import load_config
from flexhdp.tuning import default_space, tune_function
from flexhdp.tuning.optimiser import (
    optimiser_random_state,
    propose_expected_improvement,
    propose_random,
    warp_objective,
)
from flexhdp.tuning.settings import TuningSettings
from flexhdp.tuning.tuner import history_settings


def test_symlog_is_odd_monotone_and_exact_at_known_points():
    assert warp_objective(0.0, "symlog") == 0.0
    assert math.isclose(warp_objective(-(math.e - 1.0), "symlog"), -1.0, rel_tol=1e-15)
    assert math.isclose(warp_objective(math.e**2 - 1.0, "symlog"), 2.0, rel_tol=1e-15)
    values = [-15000.0, -11000.0, -400.0, -300.0, -1.0, 0.0, 2.0, 50.0]
    warped = [warp_objective(v, "symlog") for v in values]
    assert warped == sorted(warped) and len(set(warped)) == len(warped)
    assert [warp_objective(v, "none") for v in values] == values
    # What the warp is for: the gap between good candidates is as large as between crashes.
    good = warp_objective(-300.0, "symlog") - warp_objective(-400.0, "symlog")
    bad = warp_objective(-12000.0, "symlog") - warp_objective(-16000.0, "symlog")
    assert abs(good - bad) < 0.001  # log(401 / 301) against log(16001 / 12001)


def test_the_process_sees_the_warped_objective_and_nothing_else(synthetic_space):
    """With the warp, the proposal equals the unwarped proposal on pre-warped objectives (the
    same numbers reach the same fit with the same random state, so this is exact)."""
    observed = [propose_random(synthetic_space, optimiser_random_state(4, i)) for i in range(6)]
    objectives = [synthetic(p) * 100.0 for p in observed] + [-math.inf]
    observed.append(propose_random(synthetic_space, optimiser_random_state(4, 6)))
    warped_first = [
        warp_objective(v if math.isfinite(v) else min(objectives[:-1]), "symlog")
        for v in objectives
    ]
    with_warp = propose_expected_improvement(
        synthetic_space, observed, objectives, optimiser_random_state(4, 7), warp="symlog"
    )
    by_hand = propose_expected_improvement(
        synthetic_space, observed, warped_first, optimiser_random_state(4, 7)
    )
    assert with_warp == by_hand


def test_the_warp_is_in_the_fingerprint_only_when_set(tmp_path, synthetic_space):
    config = load_config("paper-ffa")
    kw = {"trials": 2, "seed": 1, "initial": 2, "use_start": True, "xi": 0.01}
    plain = history_settings(config, default_space("paper-ffa"), TuningSettings(**kw))
    assert "warp" not in plain  # histories written before the warp existed still resume
    warped = history_settings(
        config, default_space("paper-ffa"), TuningSettings(**kw, warp="symlog")
    )
    assert warped == {**plain, "warp": "symlog"}

    tune_function(synthetic, synthetic_space, tmp_path, evaluations=3, initial=2, warp="symlog")
    header = json.loads((tmp_path / "history.jsonl").read_text().splitlines()[0])
    assert header["settings"]["warp"] == "symlog"
    with pytest.raises(ValueError, match=r"different settings \(warp differ\)"):
        tune_function(synthetic, synthetic_space, tmp_path, evaluations=4, initial=2)


def test_an_unknown_warp_is_named_before_any_evaluation(tmp_path, synthetic_space):
    calls = []
    with pytest.raises(ValueError, match=r"'warp' parameter of tune must be one of.*'log'"):
        tune_function(
            lambda p: calls.append(p) or 0.0,
            synthetic_space,
            tmp_path,
            evaluations=2,
            warp="log",
        )
    assert calls == []
    with pytest.raises(ValueError, match=r"'warp' parameter of TuningSettings"):
        TuningSettings(trials=2, seed=1, initial=2, use_start=True, xi=0.01, warp="log")


def test_a_warped_run_is_drawn_on_the_scale_it_was_optimised_on(tmp_path, synthetic_space):
    from flexhdp.tuning import plot_convergence
    from flexhdp.tuning.convergence import read_warp

    tune_function(
        synthetic, synthetic_space, tmp_path / "w", evaluations=3, initial=2, warp="symlog"
    )
    tune_function(synthetic, synthetic_space, tmp_path / "p", evaluations=3, initial=2)
    assert read_warp(tmp_path / "w" / "history.jsonl") == "symlog"
    assert read_warp(tmp_path / "p" / "history.jsonl") == "none"
    out = plot_convergence(tmp_path / "w" / "history.jsonl", tmp_path / "c.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
