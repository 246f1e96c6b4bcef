"""A study with a held-out evaluation: its files, the report's generalisation table, figures."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from flexhdp import formats, results
from flexhdp.config import EvaluationConfig, apply_overrides, load_config
from flexhdp.experiment import run_study
from flexhdp.plotting import plot_study
from flexhdp.report import generalisation as gen
from flexhdp.report import write_report


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    cfg = apply_overrides(
        load_config("paper-ffa"), ["episodes=3", "curriculum.phases.0.start_episode=3"]
    )
    cfg = dataclasses.replace(cfg, evaluation=EvaluationConfig(starts=2, interval=2))
    root = tmp_path_factory.mktemp("held-out-study")
    run_study({"paper-ffa": cfg}, root, trials=2, root_seed=3)
    return root


def test_the_study_keeps_the_final_flights_from_the_held_out_starts(study: Path) -> None:
    held = results.read_held_out(study / results.HELD_OUT)["paper-ffa"]
    curves = results.read_curves(study / results.CURVES)
    np.testing.assert_array_equal(
        held.returns.mean(axis=1), curves.matrix("paper-ffa", "held_out_mean")[:, -1]
    )
    assert held.starts.shape == (2, 6) and held.crashes.shape == (2, 2)
    assert held.flight_trial in held.trials.tolist()
    assert held.flights.shape[0] == 2 and held.flights.shape[2] == 6
    # each flight starts at its start (the flights are stored as float32)
    stored = held.starts.astype(np.float32).astype(np.float64)
    np.testing.assert_array_equal(held.flights[:, 0], stored)


def test_the_report_has_the_generalisation_table_with_its_ratios(study: Path, monkeypatch) -> None:
    write_report(study)
    summary = json.loads((study / "summary.json").read_text())["generalisation"]
    (row,) = summary["agents"]
    (refs,) = summary["references"].values()
    curves = results.read_curves(study / results.CURVES)
    final = curves.matrix("paper-ffa", "held_out_mean")[:, -1]
    assert row["held_out_mean_median"] == pytest.approx(float(np.median(final)))
    assert row["ratio_to_pd"] == pytest.approx(row["held_out_mean_median"] / refs["pd"]["mean"])
    assert row["ratio_to_optimal"] == pytest.approx(
        row["held_out_mean_median"] / refs["optimal"]["mean"]
    )
    assert refs["optimal"]["mean"] >= refs["pd"]["mean"] - 1e-6 * abs(refs["pd"]["mean"])
    oob = curves.matrix("paper-ffa", "held_out_out_of_bounds")[:, -1]
    assert row["trials_with_a_crash"] == int(np.sum(oob > 0))
    share = row["evaluation_cpu_share"]
    assert 0.0 < share < 1.0
    text = (study / "report.md").read_text()
    assert "## Generalisation: the greedy policy from held-out starts" in text
    assert f"{row['ratio_to_pd']:.2f}x" in text and "Optimum per start" in text
    # the references are cached: a second report computes none
    monkeypatch.setattr(gen, "start_references", lambda *a, **k: pytest.fail("recomputed"))
    write_report(study)


def test_the_held_out_figures_are_drawn_and_linked(study: Path) -> None:
    paths = plot_study(study, formats=("png",), animations=False)
    names = {p.name for p in paths}
    assert {"held_out_returns.png", "held_out_flights_paper-ffa.png"} <= names
    write_report(study)
    assert "figures/held_out_returns.png" in (study / "report.md").read_text()


def test_one_references_table_per_set_of_held_out_starts() -> None:
    # Two agents whose envs differ only in how training starts (random_start) fly the same
    # held-out starts; their references are shown once, another set of starts apart.
    refs = {"pd": {"mean": -132.5, "worst": -472.9, "out_of_bounds_share": 0.0, "starts": 32}}
    other = {"pd": {"mean": -160.2, "worst": -500.0, "out_of_bounds_share": 0.0, "starts": 32}}
    task = {"id": "flexhdp/Quadrotor2D-v0", "evaluation": {"seed": 31}}
    summary = {
        "agents": [],
        "references": {
            json.dumps({**task, "kwargs": {}}): refs,
            json.dumps({**task, "kwargs": {"random_start": True}}): refs,
            json.dumps({**task, "evaluation": {"seed": 0}}): other,
        },
    }
    text = "\n".join(gen.generalisation_section(summary))
    assert text.count("| PD law |") == 2
    assert text.count("-132.5") == 1 and text.count("-160.2") == 1


def test_studies_that_differ_only_in_the_interval_share_their_references(
    study: Path, tmp_path: Path, monkeypatch
) -> None:
    # The interval says when the starts are flown, not which: the references of a study run
    # with another interval are found under the same key, and so are those of a file written
    # when the key still held the interval.
    def as_json(refs: dict) -> str:
        return json.dumps({k: v.to_dict() for k, v in refs.items()}, sort_keys=True)

    refs = as_json(gen.start_references_cached(study))
    cfg = json.loads(json.dumps(results.read_study_config(study / results.CONFIG)))
    cfg["agents"]["paper-ffa"]["evaluation"]["interval"] = 7
    other = tmp_path / "other"
    other.mkdir()
    (other / results.CONFIG).write_text((study / results.CONFIG).read_text())
    monkeypatch.setattr(gen, "read_study_config", lambda path: cfg)
    cached = json.loads((study / results.START_REFERENCES).read_text())
    (entry,) = (v for k, v in cached.items() if k != "format_version")
    legacy = gen._key(cfg["agents"]["paper-ffa"], with_interval=True)
    assert legacy != gen._key(cfg["agents"]["paper-ffa"])
    (other / results.START_REFERENCES).write_text(json.dumps({legacy: entry}))
    monkeypatch.setattr(gen, "start_references", lambda *a, **k: pytest.fail("recomputed"))
    assert as_json(gen.start_references_cached(other)) == refs
    # with this interval the first study's own file gives the same references
    (other / results.START_REFERENCES).write_text(json.dumps(cached))
    assert as_json(gen.start_references_cached(other)) == refs


def test_the_held_out_file_records_its_format_and_a_newer_one_is_refused(study: Path) -> None:
    path = study / results.HELD_OUT
    with np.load(path) as data:
        assert int(data["format_version"]) == formats.HELD_OUT_FLIGHTS
        arrays = {k: data[k] for k in data.files}
    older = study / "older.npz"  # written before the version was recorded: version 1
    np.savez(older, **{k: v for k, v in arrays.items() if k != "format_version"})
    before = results.read_held_out(path)["paper-ffa"]
    np.testing.assert_array_equal(results.read_held_out(older)["paper-ffa"].returns, before.returns)
    newer = study / "newer.npz"
    np.savez(newer, **{**arrays, "format_version": np.array(formats.HELD_OUT_FLIGHTS + 1)})
    with pytest.raises(results.ResultsFileError, match=r"of format 2, newer than this flexhdp"):
        results.read_held_out(newer)


def test_a_references_cache_of_another_format_is_computed_again(study: Path, monkeypatch) -> None:
    path = study / results.START_REFERENCES
    gen.start_references_cached(study, optimal=False)
    kept = path.read_text()
    cache = json.loads(kept)
    assert cache["format_version"] == formats.START_REFERENCES
    computed = []
    real = gen.start_references
    monkeypatch.setattr(
        gen, "start_references", lambda *a, **k: computed.append(1) or real(*a, **k)
    )
    gen.start_references_cached(study, optimal=False)
    assert computed == []  # this format's cache is used as it is
    path.write_text(json.dumps({**cache, "format_version": formats.START_REFERENCES + 1}))
    try:
        refs = gen.start_references_cached(study, optimal=False)
        assert computed == [1] and set(refs) == {"paper-ffa"}
        assert json.loads(path.read_text())["format_version"] == formats.START_REFERENCES
    finally:
        path.write_text(kept)
