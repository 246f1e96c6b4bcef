"""The results directory of a study: what it holds, whether a run may resume into it.

A study directory is identified by its ``config.toml``: the resolved configuration of every
agent, each agent's trial count, the root seed and the episodes recorded. A run may resume into
a directory only when that file describes the same study, with two exceptions that let a study
grow: more trials of an agent, and agents the directory does not hold yet (a trial's seed
depends only on the root seed, its agent's name and its number, so neither changes a finished
trial). It then finds which trials are finished from the files under ``trials/<agent>/``: a
file is reused only when its identity (:class:`flexhdp.results.TrialIdentity`: agent, trial,
seed, episodes, the agent's configuration fingerprint, format) is the one this study expects
of it. A damaged trial file is set aside as ``.corrupt``, a file of another trial or study as
``.mismatch``, and its trial runs again.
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

from flexhdp import formats
from flexhdp import results as _results
from flexhdp.config import ExperimentConfig, config_to_dict
from flexhdp.seeds import SEED_SCHEME

__all__ = [
    "LegacyTrialFileWarning",
    "StudyMismatchError",
    "TrialMismatchWarning",
    "agent_fingerprint",
    "agent_trials",
    "expected_identity",
    "finished",
    "identity_differences",
    "prepare_out_dir",
    "record_episodes",
    "study_dict",
    "study_fingerprint",
    "trial_state",
]


class StudyMismatchError(ValueError):
    """The results directory holds a different study; nothing was written."""


class TrialMismatchWarning(_results.DamagedFileWarning):
    """A trial file made for another trial or study was set aside as ``.mismatch``."""


class LegacyTrialFileWarning(UserWarning):
    """Trial files older than the trial identity were reused on what they record."""


def record_episodes(config: ExperimentConfig) -> tuple[int, ...]:
    """The config's recorded episodes plus the final one (the flight of Figures 8-9)."""
    return tuple(
        sorted({e for e in config.record_episodes if e <= config.episodes} | {config.episodes})
    )


def study_dict(
    configs: Mapping[str, ExperimentConfig], trials: int | Mapping[str, int], root_seed: int
) -> dict:
    """The contents of ``config.toml``: the study settings and every agent's configuration.

    ``trials`` is one count for every agent or a count per agent. Each agent's table holds its
    own (``agents.<name>.trials``); ``study.trials`` is the largest, which is every agent's in a
    study that runs as many trials of each.
    """
    per_agent = {name: trials for name in configs} if isinstance(trials, int) else dict(trials)
    agents = {}
    for name, cfg in configs.items():
        d = config_to_dict(cfg)
        d["trials"] = per_agent[name]
        d["seed"] = root_seed
        agents[name] = d
    study = {
        "study": {
            "format_version": formats.STUDY_CONFIG,
            "agents": list(configs),
            "trials": max(per_agent.values()),
            "root_seed": root_seed,
            "seed_scheme": SEED_SCHEME,
            "record_episodes": {n: list(record_episodes(c)) for n, c in configs.items()},
        },
        "agents": agents,
    }
    # Normalise through TOML so that what is compared is exactly what the file holds.
    return tomllib.loads(tomli_w.dumps(study))


def agent_trials(study: Mapping[str, Any]) -> dict[str, int]:
    """Trials per agent of a study's ``config.toml`` (its ``agents.<name>.trials``; a file
    without them: ``study.trials`` for every agent)."""
    s = study["study"]
    return {
        str(a): int(study.get("agents", {}).get(a, {}).get("trials", s["trials"]))
        for a in s["agents"]
    }


def _restricted(study: Mapping[str, Any], agents: set[str]) -> dict[str, Any]:
    """The study as if it held only ``agents``, its agent list compared as a set."""
    d = json.loads(json.dumps(study))
    s = d.get("study", {})
    s["agents"] = sorted(a for a in s.get("agents", []) if a in agents)
    for key in ("record_episodes",):
        if isinstance(s.get(key), dict):
            s[key] = {a: v for a, v in s[key].items() if a in agents}
    d["agents"] = {a: v for a, v in d.get("agents", {}).items() if a in agents}
    return d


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


def agent_fingerprint(study: Mapping[str, Any], agent: str) -> str:
    """SHA-256 of one agent's configuration in a study, trial count excluded.

    It covers what decides the agent's trials: its resolved configuration, the root seed, the
    seed scheme and its recorded episodes; not the other agents, so a study that gains an
    agent keeps the fingerprints of the others.
    """
    table = dict(_without_trials(study).get("agents", {}).get(agent, {}))
    s = study["study"]
    blob = {
        "agent": agent,
        "config": table,
        "root_seed": s.get("root_seed"),
        "seed_scheme": s.get("seed_scheme"),
        "record_episodes": s.get("record_episodes", {}).get(agent),
    }
    return hashlib.sha256(json.dumps(blob, sort_keys=True).encode()).hexdigest()


def expected_identity(
    study: Mapping[str, Any], agent: str, trial: int, seed: Any
) -> _results.TrialIdentity:
    """The identity a trial file of this study's ``agent`` and ``trial`` must record.

    ``seed`` is the trial's ``numpy.random.SeedSequence`` (:func:`~flexhdp.experiment.
    trial_seeds`).
    """
    return _results.TrialIdentity(
        agent=agent,
        trial=int(trial),
        seed_entropy=int(seed.entropy),
        spawn_key=tuple(int(k) for k in seed.spawn_key),
        episodes=int(study["agents"][agent]["episodes"]),
        fingerprint=agent_fingerprint(study, agent),
    )


def identity_differences(
    record: _results.TrialRecord | _results.FailureRecord, expected: _results.TrialIdentity
) -> list[str]:
    """How a trial file's record differs from the identity the study expects (empty: none)."""
    found = record.identity.differences(expected)
    if isinstance(record, _results.TrialRecord) and record.result.n_episodes != expected.episodes:
        found.append(
            f"{record.result.n_episodes} episodes of results, {expected.episodes} in the study"
        )
    return list(dict.fromkeys(found))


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
        If ``out`` is not a directory, holds another study, an agent ``study`` does not name,
        or more trials of an agent, or holds files but no study.
    flexhdp.results.ResultsFileError, OSError
        If its ``config.toml`` cannot be read: a damaged file, not a different study.
    """
    cfg_path = out / _results.CONFIG
    if out.exists() and not out.is_dir():
        raise StudyMismatchError(f"The results directory '{out}' exists and is not a directory.")
    if cfg_path.is_file():
        existing = _results.read_study_config(cfg_path)
        held_agents = {str(a) for a in existing.get("study", {}).get("agents", [])}
        wanted_agents = {str(a) for a in study["study"]["agents"]}
        dropped = sorted(held_agents - wanted_agents)
        if dropped:
            raise StudyMismatchError(
                f"The results directory '{out}' holds agent(s) {', '.join(dropped)}, which this "
                "run does not name; its curves and report would leave them out. Nothing was "
                "changed; name them too (a study may gain agents, not lose them), or use "
                "another output directory."
            )
        # Agents new to the directory are a growth, like more trials: compare the rest.
        diffs = _differences(
            _without_trials(_restricted(study, held_agents)),
            _without_trials(_restricted(existing, held_agents)),
        )
        if diffs:
            shown = "; ".join(diffs[:8]) + (
                f"; and {len(diffs) - 8} more" if len(diffs) > 8 else ""
            )
            raise StudyMismatchError(
                f"The results directory '{out}' holds a study with a different configuration "
                f"({shown}). Nothing was changed; use another output directory or remove it."
            )
        wanted_trials = agent_trials(study)
        for agent, held in _trials_held(out, existing).items():
            wanted = wanted_trials[agent]
            if wanted < held:
                left_out = (
                    f"trial {wanted}" if wanted == held - 1 else f"trials {wanted}-{held - 1}"
                )
                raise StudyMismatchError(
                    f"The results directory '{out}' holds {held} trials of agent {agent!r}; "
                    f"asking for {wanted} would leave {left_out} out of its curves and report. "
                    f"Nothing was changed; ask for {held} trials or more (to resume or grow the "
                    "study), or use another output directory."
                )
    elif out.is_dir() and any(_is_a_result(p) for p in out.iterdir()):
        raise StudyMismatchError(
            f"The results directory '{out}' is not empty and holds no study ({_results.CONFIG} is "
            "missing). Nothing was changed; use an empty or new directory."
        )
    _results.write_study_config(cfg_path, study)


# What an empty results directory may hold: a placeholder, and the lock of the run itself.
_NOT_A_RESULT = frozenset({".gitkeep", _results.LOCK_FILE})


def _is_a_result(path: Path) -> bool:
    """Whether a directory entry is a result; not a placeholder, the lock, or the temporary file
    of a run killed while it wrote its first ``config.toml`` (removed once the study starts)."""
    return path.name not in _NOT_A_RESULT and not _results.TEMP_FILE.match(path.name)


_TRIAL_FILE = re.compile(r"^trial-(?P<trial>\d+)\.(?:npz|failed\.json)$")


def _trials_held(out: Path, study: Mapping[str, Any]) -> dict[str, int]:
    """Trials of each agent of a study directory: its config's count, or more if files say so."""
    try:
        held = agent_trials(study)
    except (KeyError, TypeError, ValueError):
        held = {str(a): 0 for a in study.get("study", {}).get("agents", [])}
    for agent in held:
        folder = out / _results.TRIALS_DIR / agent
        if folder.is_dir():
            for p in folder.iterdir():
                m = _TRIAL_FILE.match(p.name)
                if m:
                    held[agent] = max(held[agent], int(m["trial"]) + 1)
    return held


def finished(
    out: Path, agent: str, trial: int, expected: _results.TrialIdentity | None = None
) -> str | None:
    """A trial's state: "ok", "failed" or None; :func:`trial_state` without its second part."""
    return trial_state(out, agent, trial, expected)[0]


def trial_state(
    out: Path, agent: str, trial: int, expected: _results.TrialIdentity | None = None
) -> tuple[str | None, bool]:
    """A trial's state ("ok", "failed" or None: not run yet, or its file was set aside), and
    whether its file predates the trial identity (format 1: reused on its agent, trial, seed
    and episodes, its configuration unchecked).

    Parameters
    ----------
    expected : TrialIdentity, optional
        The identity the trial's file must record (:func:`expected_identity`); None checks
        only that the file can be read.

    Warns
    -----
    flexhdp.results.DamagedFileWarning
        When the trial's file cannot be read; it is set aside as ``.corrupt`` and the trial
        counts as not run.
    TrialMismatchWarning
        When the file records another identity (another trial, seed, episode count or
        configuration): it is set aside as ``.mismatch``, the warning says why, and the trial
        counts as not run.
    """
    for state, path, read in (
        ("ok", _results.trial_path(out, agent, trial), _results.read_trial),
        ("failed", _results.failure_path(out, agent, trial), _results.read_failure),
    ):
        if not path.is_file():
            continue
        try:
            record = read(path)
        except _results.ResultsFileError as exc:
            kept = _results.set_aside(path)
            warnings.warn(
                f"{exc} It was set aside as '{kept.name}' and trial {trial} of agent "
                f"{agent!r} runs again.",
                _results.DamagedFileWarning,
                stacklevel=3,
            )
            continue
        diffs = [] if expected is None else identity_differences(record, expected)
        if diffs:
            kept = _results.set_aside(path, ".mismatch")
            warnings.warn(
                f"'{path}' was not made for trial {trial} of agent {agent!r} of this study "
                f"({'; '.join(diffs)}). It was set aside as '{kept.name}' and the trial runs "
                "again.",
                TrialMismatchWarning,
                stacklevel=3,
            )
            continue
        return state, record.identity.legacy
    return None, False
