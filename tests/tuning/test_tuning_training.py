"""Tuning with real (tiny) training: smoke runs, exported preset, CLI, fair protocol."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from tuning_helpers import SMALL_SFA_SPACE, TINY_FFA

from flexhdp.cli import main
from flexhdp.config import apply_overrides, load_config
from flexhdp.training import run_trial
from flexhdp.tuning import (
    AgentSetup,
    ObjectiveSpec,
    TuningSettings,
    evaluation_seeds,
    load_space,
    tune_config,
    tune_fair,
)

SMALL_FFA_SPACE = """
[[parameter]]
name = "alpha_actor"
key = "agent.alpha_actor"
low = 0.01
high = 1.0
log = true

[[parameter]]
name = "k_critic_2"
key = "curriculum.phases.0.k.critic"
type = "int"
low = 10
high = 35

[[parameter]]
name = "capacity_actor_critic_1"
keys = ["agent.actor.capacity", "agent.critic.capacity"]
type = "int"
low = 500
high = 3000
"""


@pytest.fixture
def small_ffa_space(tmp_path):
    path = tmp_path / "ffa-space.toml"
    path.write_text(SMALL_FFA_SPACE)
    return path


@pytest.fixture
def small_sfa_space(tmp_path):
    path = tmp_path / "sfa-space.toml"
    path.write_text(SMALL_SFA_SPACE)
    return path


def failing_trial(config, seed, *, record_episodes=None):
    """run_trial, except that trial 1 of every evaluation raises."""
    if seed.spawn_key[-1] == 1:
        raise FloatingPointError("diverged")
    return run_trial(config, seed, record_episodes=record_episodes)


def test_smoke_run_exports_a_preset_that_loads_and_runs(tmp_path, tiny_ffa, small_ffa_space):
    space = load_space(small_ffa_space)
    export_base = apply_overrides(load_config("paper-ffa"), ["record_episodes=[]"])
    result = tune_config(
        tiny_ffa,
        space,
        tmp_path,
        TuningSettings(evaluations=3, initial=1, trials=2, seed=7, n_jobs=1),
        export_config=export_base,
    )
    assert [r.source for r in result.records] == ["start", "random", "expected-improvement"]
    assert all(math.isfinite(r.objective) and len(r.trial_scores) == 2 for r in result.records)
    for name in ("history.jsonl", "best.toml", "summary.md", "convergence.png", "space.toml"):
        assert (tmp_path / name).is_file(), name
    assert load_space(tmp_path / "space.toml") == space
    # The objective of the start point is the median of the trials' last-window mean returns,
    # on the seeds every candidate gets.
    seeds = evaluation_seeds(7, 2)
    scores = [float(np.mean(run_trial(tiny_ffa, s).returns[-20:])) for s in seeds]
    assert result.records[0].objective == pytest.approx(float(np.median(scores)))

    best = result.best
    tuned = load_config(tmp_path / "best.toml")
    assert tuned.name == "paper-ffa-tuned" and tuned.episodes == 150  # full-length preset
    assert tuned.agent.alpha_actor == best.params["alpha_actor"]
    assert tuned.curriculum.phases[0].k["critic"] == best.params["k_critic_2"]
    assert (
        tuned.agent.actor.capacity
        == tuned.agent.critic.capacity
        == best.params["capacity_actor_critic_1"]
    )
    trial = run_trial(apply_overrides(tuned, TINY_FFA), seeds[0])
    assert trial.returns.shape == (4,) and np.all(np.isfinite(trial.returns))


def test_failed_trials_count_as_bad_values_not_crashes(tmp_path, tiny_sfa, small_sfa_space):
    space = load_space(small_sfa_space)
    result = tune_config(
        tiny_sfa,
        space,
        tmp_path,
        TuningSettings(
            evaluations=2,
            initial=1,
            trials=3,
            n_jobs=1,
            objective=ObjectiveSpec(statistic="median"),
        ),
        trial_fn=failing_trial,
    )
    for record in result.records:
        assert record.trial_scores[1] == -math.inf
        assert record.failures == ("trial 1: FloatingPointError: diverged",)
        # 1 failure out of 3 trials: the median is the worse of the two good trials.
        assert record.objective == min(record.trial_scores[0], record.trial_scores[2])
    mean = tune_config(
        tiny_sfa,
        space,
        tmp_path / "mean",
        TuningSettings(
            evaluations=1, trials=2, n_jobs=1, objective=ObjectiveSpec(statistic="mean")
        ),
        trial_fn=failing_trial,
    )
    assert mean.records[0].objective == -math.inf and mean.best is None


def test_cli_tune_resumes_and_rejects_bad_input(tmp_path, small_ffa_space, capsys):
    out = tmp_path / "run"
    args = [
        "tune",
        "paper-ffa",
        "--space",
        str(small_ffa_space),
        "--evaluations",
        "3",
        "--initial",
        "1",
        "--trials",
        "2",
        "--jobs",
        "2",
        "--out",
        str(out),
        "--quiet",
        *[a for o in TINY_FFA for a in ("--set", o)],
    ]
    assert main(args) == 0
    first = (out / "history.jsonl").read_text()
    assert "(3 new)" in capsys.readouterr().out
    assert main(args) == 0  # completed: nothing new
    assert "(0 new)" in capsys.readouterr().out
    assert (out / "history.jsonl").read_text() == first
    # Another seed in the same directory: a clear error, exit code 2, nothing changed.
    assert main([*args, "--seed", "5"]) == 2
    assert "different settings (seed differ)" in capsys.readouterr().err
    assert (out / "history.jsonl").read_text() == first
    # A bad search space fails before any training and writes nothing.
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[[parameter]]\nname = "k"\nkey = "agent.actor.kk"\ntype = "int"\nlow = 5\nhigh = 9\n'
    )
    assert main(["tune", "paper-ffa", "--space", str(bad), "--out", str(tmp_path / "no")]) == 2
    err = capsys.readouterr().err
    assert "'agent.actor.kk' of search-space parameter 'k'" in err and "Did you mean 'k'" in err
    assert not (tmp_path / "no").exists()
    assert main(["tune", "--agents", "paper-sfa", "paper-ffa"]) == 2  # no --protocol fair


def test_fair_protocol_uses_the_same_goal_budget_and_seeds(
    tmp_path, tiny_sfa, tiny_ffa, small_sfa_space, small_ffa_space
):
    agents = {
        "paper-sfa": AgentSetup(tiny_sfa, load_space(small_sfa_space)),
        "paper-ffa": AgentSetup(tiny_ffa, load_space(small_ffa_space)),
    }
    results = tune_fair(
        agents, tmp_path, TuningSettings(evaluations=2, initial=1, trials=2, seed=11, n_jobs=1)
    )
    assert set(results) == {"paper-sfa", "paper-ffa"}
    for name, result in results.items():
        assert len(result.records) == 2 and (tmp_path / name / "best.toml").is_file()
    text = (tmp_path / "comparison.md").read_text()
    assert "| paper-sfa | 2 |" in text and "| paper-ffa | 2 |" in text
    assert (tmp_path / "convergence.png").is_file()
    # Same seeds, trials, proposals and goal in both histories' settings.
    headers = [
        json.loads((tmp_path / n / "history.jsonl").read_text().splitlines()[0])["settings"]
        for n in agents
    ]
    for key in ("seed", "trials", "initial", "objective", "xi"):
        assert headers[0][key] == headers[1][key]
    longer = {
        **agents,
        "paper-ffa": AgentSetup(
            apply_overrides(tiny_ffa, ["episodes=5"]), agents["paper-ffa"].space
        ),
    }
    with pytest.raises(ValueError, match="same episode count"):
        tune_fair(longer, tmp_path / "x", TuningSettings(evaluations=1))


def test_abs_error_objective_records_the_window_and_scores_it(tmp_path, tiny_sfa, small_sfa_space):
    objective = ObjectiveSpec.parse("abs_error:z=-10,window=2")
    result = tune_config(
        tiny_sfa,
        load_space(small_sfa_space),
        tmp_path,
        TuningSettings(evaluations=1, trials=1, seed=2, n_jobs=1, objective=objective),
    )
    trial = run_trial(tiny_sfa, evaluation_seeds(2, 1)[0], record_episodes=(3, 4))
    z = [trial.trajectories[e]["states"][:-1, 1] for e in (3, 4)]
    expected = -np.mean([np.abs(zi + 10.0).sum() for zi in z])
    assert result.records[0].objective == pytest.approx(expected)


@pytest.mark.slow
def test_tuning_on_a_dask_cluster_gives_the_local_history(
    tmp_path, tiny_sfa, small_sfa_space, dask_scheduler
):
    space = load_space(small_sfa_space)
    kw = {"evaluations": 3, "initial": 1, "trials": 2, "seed": 4}
    local = tune_config(tiny_sfa, space, tmp_path / "local", TuningSettings(n_jobs=1, **kw))
    remote = tune_config(
        tiny_sfa,
        space,
        tmp_path / "dask",
        TuningSettings(backend="dask", scheduler=dask_scheduler, **kw),
    )
    assert [(r.params, r.objective) for r in remote.records] == [
        (r.params, r.objective) for r in local.records
    ]


def test_a_greedy_objective_gets_greedy_returns_and_others_skip_them(
    tmp_path, tiny_sfa, small_sfa_space
):
    """The tuner measures the greedy return exactly when its objective reads it."""
    space = load_space(small_sfa_space)
    seen = []

    def recording_trial(config, seed, *, record_episodes=None):
        seen.append(config.evaluation_interval)
        return run_trial(config, seed, record_episodes=record_episodes)

    kw = {"evaluations": 1, "initial": 1, "trials": 1, "n_jobs": 1}
    greedy = tune_config(
        tiny_sfa,
        space,
        tmp_path / "g",
        TuningSettings(objective=ObjectiveSpec.parse("greedy,window=2"), **kw),
        trial_fn=recording_trial,
    )
    assert seen == [1] and math.isfinite(greedy.records[0].objective)
    tune_config(tiny_sfa, space, tmp_path / "r", TuningSettings(**kw), trial_fn=recording_trial)
    assert seen == [1, 0]
