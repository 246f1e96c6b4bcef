"""The committed tuning run (docs/results/tuning/paper-ffa) stays valid: its history resumes under
the settings of the command that wrote it, and its space and best preset load as written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flexhdp.config import load_config
from flexhdp.tuning import TuningHistory, TuningSettings, default_space, load_space
from flexhdp.tuning.tuner import history_settings, propose

RUN = Path(__file__).resolve().parents[2] / "docs" / "results" / "tuning" / "paper-ffa"


@pytest.fixture(scope="module")
def run():
    """The history opened with the settings of ``flexhdp tune paper-ffa --evaluations 30
    --initial 5 --trials 8`` (docs/tuning.md), and those settings."""
    settings = history_settings(
        load_config("paper-ffa"),
        default_space("paper-ffa"),
        TuningSettings(trials=8, seed=2018, initial=5, use_start=True, xi=0.01),
    )
    # Opening an existing history checks its fingerprint and writes nothing.
    return TuningHistory(RUN / "history.jsonl", settings), settings


def test_the_history_resumes_under_the_command_settings(run):
    history, settings = run
    header = json.loads((RUN / "history.jsonl").read_text().splitlines()[0])
    assert header["fingerprint"] == history.fingerprint
    assert header["settings"] == settings
    assert len(history) == 30
    assert [r.source for r in history.records[:6]] == ["start"] + ["random"] * 5


def test_start_and_random_proposals_are_those_recorded(run):
    history, settings = run
    space = default_space("paper-ffa")
    for index in range(6):
        params, source = propose(
            space, history.records, index, seed=2018, initial=5, start=settings["start"], xi=0.01
        )
        assert (source, params) == (history.records[index].source, history.records[index].params)


def test_space_and_best_preset_load_as_written(run):
    history, _ = run
    space = default_space("paper-ffa")
    assert load_space(RUN / "space.toml") == space
    tuned = load_config(RUN / "best.toml")
    assert tuned.name == "paper-ffa-tuned" and tuned.episodes == 150
    assert space.values_in(tuned) == history.best().params
