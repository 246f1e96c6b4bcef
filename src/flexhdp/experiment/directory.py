"""The results directory of a study: what it holds, whether a run may resume into it.

A study directory is identified by its ``config.toml``: the resolved configuration of every
agent, the trial count, the root seed and the episodes recorded. A run may resume into a
directory only when that file describes the same study (the trial count aside: a study may
grow); it then finds which trials are finished from the files under ``trials/<agent>/``. A
damaged trial file is set aside and its trial runs again.
"""

from __future__ import annotations

import hashlib
import json
import re
import tomllib
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomli_w

from flexhdp import results as _results
from flexhdp.config import ExperimentConfig, config_to_dict
from flexhdp.experiment.seeds import SEED_SCHEME

__all__ = [
    "StudyMismatchError",
    "finished",
    "prepare_out_dir",
    "record_episodes",
    "study_dict",
    "study_fingerprint",
]


class StudyMismatchError(ValueError):
    """The results directory holds a different study; nothing was written."""


def record_episodes(config: ExperimentConfig) -> tuple[int, ...]:
    """The config's recorded episodes plus the final one (the flight of Figures 8-9)."""
    return tuple(
        sorted({e for e in config.record_episodes if e <= config.episodes} | {config.episodes})
    )


def study_dict(configs: Mapping[str, ExperimentConfig], trials: int, root_seed: int) -> dict:
    """The contents of ``config.toml``: the study settings and every agent's configuration."""
    agents = {}
    for name, cfg in configs.items():
        d = config_to_dict(cfg)
        d["trials"] = trials
        d["seed"] = root_seed
        agents[name] = d
    study = {
        "study": {
            "format_version": 1,
            "agents": list(configs),
            "trials": trials,
            "root_seed": root_seed,
            "seed_scheme": SEED_SCHEME,
            "record_episodes": {n: list(record_episodes(c)) for n, c in configs.items()},
        },
        "agents": agents,
    }
    # Normalise through TOML so that what is compared is exactly what the file holds.
    return tomllib.loads(tomli_w.dumps(study))


def _without_trials(study: Mapping[str, Any]) -> dict[str, Any]:
    """The study minus its trial count: a study may grow or shrink and keep its trials."""
    d = json.loads(json.dumps(study))
    d.get("study", {}).pop("trials", None)
    for agent in d.get("agents", {}).values():
        agent.pop("trials", None)
    return d


def study_fingerprint(study: Mapping[str, Any]) -> str:
    """SHA-256 of the study's configuration, trial count excluded."""
    blob = json.dumps(_without_trials(study), sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            sub = f"{path}.{key}" if path else str(key)
            if key not in a:
                out.append(f"{sub}: missing here, {b[key]!r} in the directory")
            elif key not in b:
                out.append(f"{sub}: {a[key]!r} here, missing in the directory")
            else:
                out.extend(_differences(a[key], b[key], sub))
        return out
    return [] if a == b else [f"{path}: {a!r} here, {b!r} in the directory"]


def prepare_out_dir(out: Path, study: dict[str, Any]) -> None:
    """Create ``out`` or check that it holds this study; write ``config.toml``.

    Raises
    ------
    StudyMismatchError
        If ``out`` is not a directory, holds another study or more trials, or holds files but
        no study.
    flexhdp.results.ResultsFileError, OSError
        If its ``config.toml`` cannot be read: a damaged file, not a different study.
    """
    cfg_path = out / _results.CONFIG
    if out.exists() and not out.is_dir():
        raise StudyMismatchError(f"The results directory '{out}' exists and is not a directory.")
    if cfg_path.is_file():
        existing = _results.read_study_config(cfg_path)
        diffs = _differences(_without_trials(study), _without_trials(existing))
        if diffs:
            shown = "; ".join(diffs[:8]) + (
                f"; and {len(diffs) - 8} more" if len(diffs) > 8 else ""
            )
            raise StudyMismatchError(
                f"The results directory '{out}' holds a study with a different configuration "
                f"({shown}). Nothing was changed; use another output directory or remove it."
            )
        held, wanted = _trials_held(out, existing), int(study["study"]["trials"])
        if wanted < held:
            left_out = f"trial {wanted}" if wanted == held - 1 else f"trials {wanted}-{held - 1}"
            raise StudyMismatchError(
                f"The results directory '{out}' holds {held} trials per agent; asking for "
                f"{wanted} would leave {left_out} out of its curves and report. Nothing was "
                f"changed; ask for {held} trials or more (to resume or grow the study), or use "
                "another output directory."
            )
    elif out.is_dir() and any(p.name != ".gitkeep" for p in out.iterdir()):
        raise StudyMismatchError(
            f"The results directory '{out}' is not empty and holds no study ({_results.CONFIG} is "
            "missing). Nothing was changed; use an empty or new directory."
        )
    _results.write_study_config(cfg_path, study)


_TRIAL_FILE = re.compile(r"^trial-(?P<trial>\d+)\.(?:npz|failed\.json)$")


def _trials_held(out: Path, study: Mapping[str, Any]) -> int:
    """Trials per agent of a study directory: its config's count, or more if files say so."""
    try:
        held = int(study["study"]["trials"])
    except (KeyError, TypeError, ValueError):
        held = 0
    for agent in study.get("study", {}).get("agents", []):
        folder = out / _results.TRIALS_DIR / str(agent)
        if folder.is_dir():
            for p in folder.iterdir():
                m = _TRIAL_FILE.match(p.name)
                if m:
                    held = max(held, int(m["trial"]) + 1)
    return held


def finished(out: Path, agent: str, trial: int) -> str | None:
    """A trial's state: "ok", "failed" or None (not run yet, or its file was damaged).

    Warns
    -----
    flexhdp.results.DamagedFileWarning
        When the trial's file cannot be read; it is set aside and the trial counts as not run.
    """
    for state, path, read in (
        ("ok", _results.trial_path(out, agent, trial), _results.read_trial),
        ("failed", _results.failure_path(out, agent, trial), _results.read_failure),
    ):
        if not path.is_file():
            continue
        try:
            read(path)
        except _results.ResultsFileError as exc:
            kept = _results.set_aside(path)
            warnings.warn(
                f"{exc} It was set aside as '{kept.name}' and trial {trial} of agent "
                f"{agent!r} runs again.",
                _results.DamagedFileWarning,
                stacklevel=3,
            )
            continue
        return state
    return None
