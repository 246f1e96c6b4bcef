"""The committed campaign of the robust presets (docs/results/tuning/robust, robust-pendulum)
stays valid: each history resumes under the settings of the command that wrote it, and each
preset `flexhdp-*` is its base preset with the best evaluation's values, nothing else."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from flexhdp.config import apply_overrides, load_config
from flexhdp.tuning import (
    ObjectiveSpec,
    TuningHistory,
    TuningSettings,
    default_space,
    load_space,
)
from flexhdp.tuning.tuner import history_settings, propose

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results" / "tuning"
#: The `--set` of the campaign: the start point holds the guard and the step bound at values
#: that are as good as off, so that it lies inside the space (whose bounds are finite).
SETS = ["agent.max_condition=1e6", "agent.actor_step_limit=2.0"]
OBJECTIVE = "return,window=10,trial_statistic=mean,statistic=median"
#: (tuned preset, the preset it was tuned from, its history)
RUNS = [
    ("flexhdp-ffa", "paper-ffa", RESULTS / "robust" / "paper-ffa" / "history.jsonl"),
    ("flexhdp-sfa", "paper-sfa", RESULTS / "robust" / "paper-sfa" / "history.jsonl"),
    ("flexhdp-pendulum", "pendulum", RESULTS / "robust-pendulum" / "history.jsonl"),
]
EVALUATIONS = {"flexhdp-ffa": 40, "flexhdp-sfa": 40, "flexhdp-pendulum": 40}


def _settings(tuned: str, base: str) -> dict:
    """The settings of `flexhdp tune BASE --space flexhdp-X --evaluations N --initial 5
    --trials 16 --set ... --objective OBJECTIVE --warp symlog --seed 2026` (docs/robustness.md;
    the quadrotor agents under --protocol fair, which gives each agent these settings)."""
    return history_settings(
        apply_overrides(load_config(base), SETS),
        default_space(tuned),
        TuningSettings(
            objective=ObjectiveSpec.parse(OBJECTIVE),
            trials=16,
            seed=2026,
            initial=5,
            use_start=True,
            xi=0.01,
            warp="symlog",
        ),
    )


@pytest.mark.parametrize(("tuned", "base", "path"), RUNS, ids=[r[0] for r in RUNS])
def test_the_history_resumes_under_the_command_settings(tuned, base, path):
    settings = _settings(tuned, base)
    history = TuningHistory(path, settings)  # checks the fingerprint, writes nothing
    header = json.loads(path.read_text().splitlines()[0])
    assert header["settings"] == settings
    assert len(history) == EVALUATIONS[tuned]
    assert [r.source for r in history.records[:6]] == ["start"] + ["random"] * 5
    for index in range(6):
        params, source = propose(
            default_space(tuned),
            history.records,
            index,
            seed=2026,
            initial=5,
            start=settings["start"],
            xi=0.01,
            warp="symlog",
        )
        assert (source, params) == (history.records[index].source, history.records[index].params)
    assert load_space(path.parent / "space.toml") == default_space(tuned)


@pytest.mark.parametrize(("tuned", "base", "path"), RUNS, ids=[r[0] for r in RUNS])
def test_the_preset_is_the_base_with_the_best_values(tuned, base, path):
    history = TuningHistory(path, _settings(tuned, base))
    best = history.best()
    preset = load_config(tuned)
    expected = default_space(tuned).apply(apply_overrides(load_config(base), SETS), best.params)
    expected = dataclasses.replace(expected, name=preset.name, description=preset.description)
    assert preset == expected
    assert preset.name == tuned
