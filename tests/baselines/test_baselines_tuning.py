"""`flexhdp tune` on a baseline: the shipped spaces fit their presets, and a tiny campaign runs,
starts from the preset's own values and exports a baseline preset."""

from __future__ import annotations

import inspect
import json
import math
import tomllib
from pathlib import Path

import pytest

pytest.importorskip(
    "stable_baselines3", reason="the baselines need the [baselines] extra (stable-baselines3)"
)

from baselines_helpers import TINY, TINY_HYPERPARAMETERS

from flexhdp.cli import main
from flexhdp.config import apply_overrides, load_config
from flexhdp.tuning.space_files import default_space

#: SB3's defaults of the keys the SAC and TD3 spaces search and the zoo leaves unset, set
#: explicitly so that evaluation 0 is the zoo preset itself.
STARTS = {
    "sac-zoo": [
        "baseline.hyperparameters.gamma=0.99",
        "baseline.hyperparameters.tau=0.005",
        "baseline.hyperparameters.batch_size=256",
        "baseline.hyperparameters.learning_starts=100",
        'baseline.hyperparameters.ent_coef="auto"',
    ],
    "td3-zoo": ["baseline.hyperparameters.tau=0.005", "baseline.hyperparameters.batch_size=256"],
    "ppo-zoo": [],
}


@pytest.mark.parametrize("preset", sorted(STARTS))
def test_each_zoo_space_fits_its_preset_and_starts_at_it(preset: str) -> None:
    space = default_space(preset)
    config = load_config(preset)
    space.validate_for(config)
    start = space.values_in(apply_overrides(config, STARTS[preset]))
    assert start is not None and set(start) == set(space.names)
    # the explicit defaults build the model the preset builds
    import stable_baselines3 as sb3

    assert config.baseline is not None
    cls = getattr(sb3, config.baseline.algorithm)
    defaults = {k: v.default for k, v in inspect.signature(cls).parameters.items()}
    for override in STARTS[preset]:
        key, value = override.split("=", 1)
        assert defaults[key.rsplit(".", 1)[1]] == tomllib.loads(f"v = {value}")["v"]


def test_a_tiny_tuning_of_sac_exports_a_baseline_preset(tmp_path: Path) -> None:
    space = tmp_path / "space.toml"
    space.write_text(
        '[[parameter]]\nname = "learning_rate"\nkey = "baseline.hyperparameters.learning_rate"\n'
        "low = 1e-4\nhigh = 3e-3\nlog = true\n"
    )
    sets = [*TINY, *(f"baseline.hyperparameters.{h}" for h in TINY_HYPERPARAMETERS["SAC"])]
    out = tmp_path / "tune"
    argv = ["tune", "sac-zoo", "--space", str(space), "--evaluations", "2", "--initial", "1"]
    argv += ["--trials", "1", "--jobs", "1", "--quiet", "--out", str(out)]
    assert main([*argv, *(a for s in sets for a in ("--set", s))]) == 0
    lines = [json.loads(ln) for ln in (out / "history.jsonl").read_text().splitlines()]
    assert [ln.get("kind") for ln in lines].count("header") == 1
    evaluations = [ln for ln in lines if ln.get("kind") != "header"]
    assert len(evaluations) == 2 and all(math.isfinite(e["objective"]) for e in evaluations)
    best = load_config(str(out / "best.toml"))
    assert best.is_baseline and best.baseline is not None
    assert best.baseline.algorithm == "SAC"
    assert 1e-4 <= best.baseline.hyperparameters["learning_rate"] <= 3e-3
