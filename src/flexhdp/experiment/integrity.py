"""Whether a study's derived files still say what its trial files say.

``curves.csv`` is assembled from the trial files (:mod:`flexhdp.experiment.assembly`), but a
reader meets it alone: a file cut at a row boundary is well formed and would be summarised as
a study of fewer trials. :func:`check_study_files` cross-checks it before a report, a figure
or a comparison reads it: each agent's trials in ``curves.csv`` against the trials that
``manifest.json`` says succeeded, against the trial files under ``trials/`` where they are
kept, and each agent's episodes and trial count against ``config.toml``. A mismatch is a
:class:`~flexhdp.results.ResultsFileError` that says which file disagrees with which.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp import results as _results
from flexhdp.experiment.directory import agent_trials

__all__ = ["check_study_files"]

_OK_FILE = re.compile(r"^trial-(?P<trial>\d+)\.npz$")


def _listed(trials: Any) -> str:
    shown = [int(t) for t in trials]
    if len(shown) > 8:
        return f"{len(shown)} trials"
    return f"{len(shown)} trial(s) ({', '.join(map(str, shown)) or 'none'})"


def check_study_files(out_dir: str | os.PathLike[str]) -> None:
    """Cross-check ``curves.csv`` against ``manifest.json``, ``trials/`` and ``config.toml``.

    A file that is absent is not compared (a directory of committed results may hold no
    trial files, an older one no per-agent counts in its manifest).

    Raises
    ------
    flexhdp.results.ResultsFileError
        Naming the file, the agent and the two counts that differ.
    """
    root = Path(out_dir)
    study = _results.read_study_config(root / _results.CONFIG)
    curves_path = root / _results.CURVES
    curves = _results.read_curves(curves_path)
    try:
        wanted = agent_trials(study)
        episodes = {a: int(study["agents"][a]["episodes"]) for a in wanted}
    except (KeyError, TypeError, ValueError) as exc:
        raise _results.ResultsFileError(
            f"'{root / _results.CONFIG}' is not a study configuration written by flexhdp "
            f"({type(exc).__name__}: {exc})."
        ) from exc
    fix = f"rebuild it from the trial files with `flexhdp report --assemble {root}`"
    extra = sorted(set(curves.agents) - set(wanted))
    if extra:
        raise _results.ResultsFileError(
            f"'{curves_path}' holds agent(s) {', '.join(extra)}, which config.toml does not "
            f"name; {fix}."
        )
    succeeded, expected = _manifest_counts(root, wanted)
    for agent in wanted:
        if agent in expected and expected[agent] != wanted[agent]:
            raise _results.ResultsFileError(
                f"'{root / _results.MANIFEST}' counts {expected[agent]} trials of agent "
                f"{agent!r}, but config.toml runs {wanted[agent]}; the manifest is out of date: "
                f"{fix.replace('it ', 'the study files ', 1)}."
            )
        held = curves.trials(agent)
        if held.size and (held.max() >= wanted[agent]):
            raise _results.ResultsFileError(
                f"'{curves_path}' holds trial {int(held.max())} of agent {agent!r}, but "
                f"config.toml runs {wanted[agent]}; {fix}."
            )
        if agent in succeeded and succeeded[agent] != held.size:
            raise _results.ResultsFileError(
                f"'{curves_path}' holds {_listed(held)} of agent {agent!r}, but "
                f"{_results.MANIFEST} says {succeeded[agent]} succeeded; the file is truncated "
                f"or out of date: {fix}."
            )
        on_disk = _trial_files(root, agent, wanted[agent])
        if on_disk is not None and not np.array_equal(on_disk, held):
            raise _results.ResultsFileError(
                f"'{curves_path}' holds {_listed(held)} of agent {agent!r}, but "
                f"{_results.TRIALS_DIR}/{agent}/ holds the files of {_listed(on_disk)}; {fix}."
            )
        _check_episodes(curves, agent, episodes[agent], curves_path, fix)


def _check_episodes(
    curves: _results.Curves, agent: str, episodes: int, path: Path, fix: str
) -> None:
    """Every trial of ``agent`` in ``curves.csv`` has episodes 1..``episodes``."""
    mask = curves.columns["agent"] == agent
    if not np.any(mask):
        return
    trial = curves.columns["trial"][mask]
    for t in np.unique(trial):
        got = np.sort(curves.columns["episode"][mask][trial == t])
        if got.size != episodes or not np.array_equal(got, np.arange(1, episodes + 1)):
            raise _results.ResultsFileError(
                f"'{path}' holds {got.size} episode(s) of trial {int(t)} of agent {agent!r}, "
                f"but config.toml runs {episodes}; {fix}."
            )


def _manifest_counts(
    root: Path, agents: Mapping[str, int]
) -> tuple[dict[str, int], dict[str, int]]:
    """Successful and expected trials per agent as ``manifest.json`` counts them (empty where
    it has no manifest, or an older one without the count)."""
    path = root / _results.MANIFEST
    if not path.is_file():
        return {}, {}
    manifest = _results.read_json(path)
    per_agent = manifest.get("agent_counts")
    compute = manifest.get("timings", {}).get("compute", {})
    out: dict[str, int] = {}
    expected: dict[str, int] = {}
    for agent in agents:
        try:
            if isinstance(per_agent, dict) and agent in per_agent:
                out[agent] = int(per_agent[agent]["succeeded"])
                expected[agent] = int(per_agent[agent]["expected"])
            elif isinstance(compute, dict) and agent in compute:  # manifests before the counts
                out[agent] = int(compute[agent]["trials"])
        except (KeyError, TypeError, ValueError) as exc:
            raise _results.ResultsFileError(
                f"'{path}' cannot be read as a manifest: its count of agent {agent!r} is "
                f"damaged ({type(exc).__name__}: {exc})."
            ) from exc
    return out, expected


def _trial_files(root: Path, agent: str, trials: int) -> np.ndarray | None:
    """The trials of ``agent`` below ``trials`` with a successful trial file; None where the
    directory keeps no trial files."""
    folder = root / _results.TRIALS_DIR / agent
    if not folder.is_dir():
        return None
    found = [int(m["trial"]) for p in folder.iterdir() if (m := _OK_FILE.match(p.name))]
    return np.array(sorted(t for t in found if t < trials), dtype=np.int64)
