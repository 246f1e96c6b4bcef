"""A study with an automatic curriculum: ``decisions.csv``, a resume that gives the same files,
the report's section and the figure of the active variables."""

from __future__ import annotations

import shutil

import pytest
from study_helpers import TINY, assert_same_study

from flexhdp import results
from flexhdp.config import apply_overrides, load_config
from flexhdp.experiment import run_study
from flexhdp.plotting import plot_study
from flexhdp.report import write_report

#: ffa-auto over 24 episodes: a stall test from episode 5, tries of 3 episodes.
TINY_AUTO = [
    *(o for o in TINY if not o.startswith("episodes")),
    "episodes=24",
    "curriculum.auto.warmup=4",
    "curriculum.auto.window=4",
    "curriculum.auto.try_episodes=3",
    "curriculum.auto.score_episodes=2",
    "curriculum.auto.hold_episodes=1",
    "curriculum.auto.alpha=0.5",
    "curriculum.auto.capacity={}",
]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("auto") / "study"
    configs = {
        "ffa-auto": apply_overrides(load_config("ffa-auto"), TINY_AUTO),
        "ffa-auto-td": apply_overrides(load_config("ffa-auto-td"), TINY_AUTO),
    }
    run_study(configs, out, trials=2, root_seed=3, n_jobs=1, progress=False)
    return configs, out


def test_the_decisions_of_every_trial_are_in_the_study(study) -> None:
    _, out = study
    rows = results.read_decisions(out / results.DECISIONS)
    for agent in ("ffa-auto", "ffa-auto-td"):
        for trial in (0, 1):
            record = results.read_trial(results.trial_path(out, agent, trial))
            mine = [r for r in rows if (r["agent"], r["trial"]) == (agent, trial)]
            assert [(r["episode"], r["event"], r["candidate"]) for r in mine] == [
                (d.episode, d.event, d.candidate) for d in record.result.decisions
            ]
            assert mine[0]["event"] == "start" and mine[0]["active"] == "z,zdot|a1"
            # every episode has an active set, and the curves' phases follow its changes
            assert all(results.active_at(mine, 24))
    assert {r["event"] for r in rows} & {"try", "add", "none"}


def test_a_resumed_study_gives_the_same_decisions(study, tmp_path) -> None:
    configs, full = study
    partial = tmp_path / "partial"
    shutil.copytree(full, partial)
    for name in (results.CURVES, results.DECISIONS, results.MANIFEST):
        (partial / name).unlink()
    results.trial_path(partial, "ffa-auto", 1).unlink()
    resumed = run_study(configs, partial, trials=2, root_seed=3, n_jobs=1, progress=False)
    assert (resumed.n_run, resumed.n_reused) == (1, 3)
    assert_same_study(full, partial)


def test_the_report_and_the_figure_show_the_decisions(study) -> None:
    _, out = study
    paths = plot_study(out, formats=("png",), animations=False)
    assert out / "figures" / "active_variables.png" in paths
    text = write_report(out, bounds=False).read_text()
    assert "## The automatic curriculum" in text
    assert "| ffa-auto | 2 |" in text and "| ffa-auto-td | 2 |" in text
    assert "figures/active_variables.png" in text


def test_a_study_without_an_automatic_curriculum_has_no_decisions_file(tmp_path) -> None:
    cfg = {"paper-sfa": apply_overrides(load_config("paper-sfa"), TINY)}
    run_study(cfg, tmp_path, trials=1, root_seed=3, n_jobs=1, progress=False)
    assert not (tmp_path / results.DECISIONS).exists()
    assert "automatic curriculum" not in write_report(tmp_path, bounds=False).read_text()
