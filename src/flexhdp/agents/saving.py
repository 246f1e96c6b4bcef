"""Trials that keep their final agent: the study's trial function of ``--save-agents``.

:class:`SavingTrial` is a trial function of :func:`flexhdp.experiment.run_study` (its
``trial_fn``) that runs the trial as the default one does, with the same numbers, and writes the
agent it ends with into the results directory, ``agents/<agent>/trial-NNNN.npz`` for MLAC
(:func:`flexhdp.agents.checkpoint.save_trial`) and ``agents/<agent>/trial-NNNN.zip`` for a
Stable-Baselines3 baseline (``model.save``, SB3's own format, with the trial's configuration
added as ``flexhdp-config.json`` so that ``flexhdp fly`` knows its env). It is a picklable
object, so that the study's workers, which write the agent files themselves, can run it.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from flexhdp.agents.checkpoint import save_trial
from flexhdp.agents.continuation import continue_trial
from flexhdp.config import ExperimentConfig, config_from_dict, config_to_dict
from flexhdp.results.files import ResultsFileError
from flexhdp.results.trial_result import TrialResult
from flexhdp.trial_state import start_trial

__all__ = [
    "AGENTS_DIR",
    "SB3_CONFIG",
    "SavingTrial",
    "add_sb3_config",
    "agent_path",
    "read_sb3_config",
]

#: The results directory's folder of saved agents.
AGENTS_DIR = "agents"
#: The entry of a saved SB3 model that holds the flexhdp configuration it was trained with.
SB3_CONFIG = "flexhdp-config.json"


def agent_path(out_dir: str | os.PathLike[str], agent: str, trial: int, *, baseline: bool) -> Path:
    """``out_dir/agents/<agent>/trial-0007.npz`` (``.zip`` for a baseline's SB3 model)."""
    suffix = ".zip" if baseline else ".npz"
    return Path(out_dir) / AGENTS_DIR / agent / f"trial-{trial:04d}{suffix}"


def read_sb3_config(path: str | os.PathLike[str]) -> ExperimentConfig | None:
    """The configuration a saved SB3 model was trained with, or None if it has none (a model
    saved by SB3 itself); raises :class:`ResultsFileError` if the file is no zip."""
    try:
        with zipfile.ZipFile(path) as z:
            if SB3_CONFIG not in z.namelist():
                return None
            return config_from_dict(json.loads(z.read(SB3_CONFIG).decode("utf-8")))
    except (zipfile.BadZipFile, ValueError, KeyError, TypeError) as exc:
        raise ResultsFileError(
            f"'{path}' cannot be read as a saved Stable-Baselines3 model ({exc})."
        ) from exc


def add_sb3_config(path: str | os.PathLike[str], config: ExperimentConfig) -> None:
    """Add ``config`` to the saved SB3 model at ``path`` (SB3's ``load`` ignores the entry)."""
    with zipfile.ZipFile(path, "a") as z:
        z.writestr(SB3_CONFIG, json.dumps(config_to_dict(config), sort_keys=True))


class SavingTrial:
    """``trial_fn(config, seed, *, record_episodes)`` that saves the final agent in ``out_dir``.

    The trial's number is the last entry of its seed's spawn key (the study's seed scheme,
    :func:`flexhdp.experiment.trial_seeds`) and the agent's name is ``config.name``.
    """

    def __init__(self, out_dir: str | os.PathLike[str]) -> None:
        self.out_dir = Path(out_dir)

    def __call__(
        self,
        config: ExperimentConfig,
        seed: np.random.SeedSequence,
        *,
        record_episodes: Iterable[int] | None = None,
    ) -> TrialResult:
        trial = int(seed.spawn_key[-1]) if seed.spawn_key else 0
        path = agent_path(self.out_dir, config.name, trial, baseline=config.baseline is not None)
        if config.baseline is not None:
            return _baseline_trial(config, seed, record_episodes, path)
        state = start_trial(config, seed)
        try:
            result = continue_trial(state, record_episodes=record_episodes)
            save_trial(path, state, seed)
        finally:
            state.close()
        return result


def _baseline_trial(
    config: ExperimentConfig,
    seed: np.random.SeedSequence,
    record_episodes: Iterable[int] | None,
    path: Path,
) -> TrialResult:
    from flexhdp.baselines import train_baseline

    run = train_baseline(config, seed, record_episodes=record_episodes)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.stem}.tmp.zip")
        run.model.save(tmp)
        add_sb3_config(tmp, config)
        os.replace(tmp, path)
    finally:
        run.model.get_env().close()
    return run.result
