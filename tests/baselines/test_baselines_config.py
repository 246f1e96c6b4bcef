"""The [baseline] table: presets, round trips, exclusivity with [agent], MLAC configs unchanged.

Nothing here needs Stable-Baselines3: a baseline configuration loads, round-trips and is
refused by name without the [baselines] extra.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from flexhdp.config import (
    ALGORITHMS,
    ActionNoiseConfig,
    BaselineConfig,
    ExperimentConfig,
    apply_overrides,
    config_from_dict,
    config_to_dict,
    list_presets,
    load_config,
    lookup,
)
from flexhdp.experiment import study_fingerprint
from flexhdp.experiment.directory import study_dict
from flexhdp.training import run_trial
from flexhdp.trial_state import check_config
from flexhdp.tuning import load_space

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_PRESETS = ["sac-default", "td3-default", "ppo-default"]
ZOO_PRESETS = ["sac-zoo", "td3-zoo", "ppo-zoo"]
#: The tuned presets and the campaigns they come from (docs/results/tuning/<campaign>/).
TUNED_PRESETS = {"sac-tuned": "sac-zoo", "td3-tuned": "td3-zoo", "ppo-tuned": "ppo-zoo"}
BASELINE_PRESETS = [*DEFAULT_PRESETS, *ZOO_PRESETS, *TUNED_PRESETS]


@pytest.mark.parametrize("name", BASELINE_PRESETS)
def test_presets_run_paper_ffa_task_and_budget(name: str) -> None:
    assert name in list_presets()
    cfg, ffa = load_config(name), load_config("paper-ffa")
    assert cfg.is_baseline and not ffa.is_baseline
    assert cfg.agent is None and cfg.curriculum is None
    assert cfg.baseline is not None
    assert cfg.baseline.algorithm == name.split("-")[0].upper()
    assert cfg.env == ffa.env
    assert (cfg.episodes, cfg.seed, cfg.record_episodes) == (
        ffa.episodes,
        ffa.seed,
        ffa.record_episodes,
    )
    assert cfg.evaluation_interval == ffa.evaluation_interval
    # 16 trials, the least for a deep-RL preset: a SAC trial takes minutes on a core
    assert cfg.trials == 16


@pytest.mark.parametrize("name", DEFAULT_PRESETS)
def test_default_presets_leave_every_hyperparameter_to_sb3(name: str) -> None:
    cfg = load_config(name)
    assert cfg.baseline == BaselineConfig(algorithm=name.split("-")[0].upper())


def test_zoo_presets_hold_the_zoo_pendulum_entries() -> None:
    # rl-baselines3-zoo's hyperparams/{sac,td3,ppo}.yml, the pendulum entries, less the step
    # budget (the paper's here) and PPO's n_envs (one env here)
    sac, td3, ppo = (load_config(n).baseline for n in ZOO_PRESETS)
    assert sac is not None and td3 is not None and ppo is not None
    assert sac.hyperparameters == {"learning_rate": 1e-3} and sac.action_noise is None
    assert td3.hyperparameters == {
        "gamma": 0.98,
        "buffer_size": 200000,
        "learning_starts": 10000,
        "train_freq": [1, "episode"],
        "gradient_steps": -1,
        "learning_rate": 1e-3,
        "policy_kwargs": {"net_arch": [400, 300]},
    }
    assert td3.action_noise == ActionNoiseConfig(kind="normal", sigma=0.1)
    assert ppo.hyperparameters == {
        "n_steps": 1024,
        "gae_lambda": 0.95,
        "gamma": 0.9,
        "n_epochs": 10,
        "ent_coef": 0.0,
        "learning_rate": 1e-3,
        "clip_range": 0.2,
        "use_sde": True,
        "sde_sample_freq": 4,
    }


@pytest.mark.parametrize("name", BASELINE_PRESETS)
def test_round_trip(name: str, tmp_path: Path) -> None:
    cfg = apply_overrides(
        load_config(name),
        [
            "baseline.hyperparameters.policy_kwargs={net_arch = [64, 64]}",
            "baseline.hyperparameters.learning_rate=1e-3",
        ],
    )
    d = config_to_dict(cfg)
    assert "agent" not in d and "curriculum" not in d
    assert config_from_dict(d) == cfg
    path = tmp_path / "mine.toml"
    path.write_text(tomli_w.dumps(d))
    assert load_config(path) == cfg
    assert config_from_dict(tomllib.loads(path.read_text())) == cfg
    assert lookup(cfg, "baseline.hyperparameters.policy_kwargs") == {"net_arch": [64, 64]}


def test_mlac_configs_and_study_fingerprints_are_unchanged() -> None:
    # The committed study's fingerprint, from the presets as they load now.
    manifest = json.loads((ROOT / "docs/results/manifest.json").read_text())["study"]
    configs = {name: load_config(name) for name in manifest["agents"]}
    study = study_dict(configs, manifest["trials"], manifest["root_seed"])
    assert study_fingerprint(study) == manifest["fingerprint"]
    for cfg in configs.values():
        assert "baseline" not in config_to_dict(cfg)
        assert cfg.baseline is None
    # positional construction, as before baselines existed
    ffa = configs["paper-ffa"]
    assert ExperimentConfig(ffa.name, ffa.env, ffa.agent, ffa.curriculum, ffa.episodes) == (
        dataclasses.replace(ffa, trials=64, seed=0, record_episodes=(), description="")
    )


def test_unknown_algorithm_names_the_valid_ones(tmp_path: Path) -> None:
    d = config_to_dict(load_config("sac-default"))
    d["baseline"]["algorithm"] = "SAC2"
    path = tmp_path / "mine.toml"
    path.write_text(tomli_w.dumps(d))
    valid = ", ".join(repr(a) for a in ALGORITHMS)
    with pytest.raises(ValueError) as info:
        load_config(path)
    assert str(info.value) == (
        f"The 'algorithm' parameter of [baseline] of {path} must be one of {valid}. "
        "Got 'SAC2' instead."
    )
    with pytest.raises(ValueError, match=r"Unknown configuration key 'baseline.algo'.*algorithm"):
        config_from_dict({**d, "baseline": {"algo": "SAC"}})


def test_agent_and_baseline_are_exclusive() -> None:
    ffa = config_to_dict(load_config("paper-ffa"))
    with pytest.raises(ValueError) as info:
        config_from_dict({**ffa, "baseline": {"algorithm": "SAC"}})
    assert str(info.value) == (
        "The 'agent' parameter of the configuration must be absent when [baseline] names a "
        "baseline (SAC): a baseline has no MLAC agent or curriculum. Got AgentConfig instead."
    )
    sac = config_to_dict(load_config("sac-default"))
    with pytest.raises(ValueError, match=r"'curriculum' parameter .* must be absent"):
        config_from_dict({**sac, "curriculum": ffa["curriculum"]})
    del sac["baseline"]
    with pytest.raises(ValueError) as info:
        config_from_dict(sac)
    assert str(info.value).startswith(
        "The 'agent' parameter of the configuration is required but missing"
    )
    with pytest.raises(ValueError, match=r"'curriculum' parameter of ExperimentConfig is req"):
        dataclasses.replace(load_config("paper-ffa"), curriculum=None)


def test_hyperparameters_must_be_a_table() -> None:
    with pytest.raises(TypeError, match=r"'hyperparameters' parameter of BaselineConfig"):
        BaselineConfig(algorithm="SAC", hyperparameters=[1, 2])  # type: ignore[arg-type]


def test_mlac_trial_functions_refuse_a_baseline() -> None:
    cfg = load_config("sac-default")
    for fn in (check_config, lambda c: run_trial(c, np.random.SeedSequence(0))):
        with pytest.raises(ValueError) as info:
            fn(cfg)
        assert "flexhdp.baselines.run_baseline_trial" in str(info.value)
        assert str(info.value).endswith("""Got "the SAC baseline 'sac-default'" instead.""")


@pytest.mark.parametrize(("name", "campaign"), TUNED_PRESETS.items())
def test_tuned_presets_hold_their_campaigns_best_evaluation(name: str, campaign: str) -> None:
    directory = ROOT / "docs" / "results" / "tuning" / campaign
    lines = (directory / "history.jsonl").read_text()
    evaluations = [e for e in map(json.loads, lines.splitlines()) if e["kind"] == "evaluation"]
    best = max(evaluations, key=lambda e: e["objective"])
    tuned, start = load_config(name), load_config(campaign)
    # the campaign's best values at its space's keys (hyperparameters, the action noise's sigma),
    # and the start's for every key the space leaves alone
    expected = load_space(directory / "space.toml").apply(start, best["params"])
    assert tuned.baseline is not None and tuned.baseline == expected.baseline
    assert (tuned.env, tuned.episodes, tuned.trials) == (start.env, start.episodes, start.trials)


def test_the_four_times_budget_agent_is_sac_tuned_at_600_episodes() -> None:
    # the study's extra agent (docs/baselines.md): only the budget and the flights differ
    study = ROOT / "docs" / "results" / "baselines"
    long, tuned = load_config(study / "sac-tuned-600.toml"), load_config("sac-tuned")
    assert (long.baseline, long.env, long.seed) == (tuned.baseline, tuned.env, tuned.seed)
    assert (long.episodes, long.trials) == (4 * tuned.episodes, 8)
    assert long.record_episodes == (1, tuned.episodes, long.episodes)
