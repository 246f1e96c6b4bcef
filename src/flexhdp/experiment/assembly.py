"""The study-wide files, assembled from the trial files: curves, flights, decisions, manifest.

:func:`assemble_study` reads every finished trial of a results directory and writes what the
figures and the report read (paper Section VI): ``curves.csv`` (Figures 6-7),
``flight_stats.csv``, ``decisions.csv`` (where a curriculum is automatic),
``trajectories.npz`` with one flight per agent (Figures 8-9, chosen by :func:`choose_flight`),
``held_out.npz`` with the final flights from the held-out starts (an ``[evaluation]`` table),
and ``manifest.json`` with the seeds, counts, failures, timings and the
software and machine of every run that added trials.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp import formats, provenance
from flexhdp import results as _results
from flexhdp.experiment.directory import (
    agent_trials,
    expected_identity,
    identity_differences,
    study_fingerprint,
)
from flexhdp.results import FailureRecord, Flight, TrialRecord
from flexhdp.seeds import SEED_SCHEME, agent_seed_key, trial_seeds

__all__ = ["assemble_study", "choose_flight"]


def choose_flight(records: Sequence[TrialRecord], episode: int) -> TrialRecord | None:
    """The trial whose return in ``episode`` is closest to the median over ``records``.

    Ties go to the lowest trial index; trials that did not record ``episode`` are skipped.
    This is the flight shown in Figures 8 and 9 ("a single simulation" of a typical agent).

    Parameters
    ----------
    records : sequence of TrialRecord
        Successful trials of one agent.
    episode : int
        1-based episode number.

    Returns
    -------
    TrialRecord or None
        None when no trial recorded ``episode``.
    """
    candidates = [r for r in records if episode in r.result.trajectories]
    if not candidates:
        return None
    median = float(np.median([r.result.returns[episode - 1] for r in records]))
    return min(
        candidates, key=lambda r: (abs(float(r.result.returns[episode - 1]) - median), r.trial)
    )


def _previous_sessions(path: Path, fingerprint: str, agents: Sequence[str]) -> list[Any]:
    """The run history in the manifest ``path`` of this study, or of the study it grew from by
    gaining agents (the study runner checked that the agents it held are unchanged); a damaged
    one is set aside."""
    if not path.is_file():
        return []
    try:
        old = _results.read_json(path)
        study = old.get("study", {})
        timings = old.get("timings", {})
        sessions = timings.get("sessions", []) if isinstance(timings, dict) else None
        if not isinstance(study, dict) or not isinstance(sessions, list):
            raise _results.ResultsFileError(
                f"'{path}' is not a manifest written by flexhdp (its 'study' or "
                "'timings.sessions' is missing or of the wrong type)."
            )
    except _results.ResultsFileError as exc:
        kept = _results.set_aside(path)
        warnings.warn(
            f"{exc} It was set aside as '{kept.name}'; the run history in {path.name} starts anew.",
            _results.DamagedFileWarning,
            stacklevel=3,
        )
        return []
    same = study.get("fingerprint") == fingerprint
    grown = isinstance(study.get("agents"), list) and set(study["agents"]) < set(agents)
    return list(sessions) if same or grown else []


def _read_trials(
    out: Path, study: Mapping[str, Any], trials: Mapping[str, int]
) -> tuple[dict[str, list[TrialRecord]], list[FailureRecord], list[str]]:
    """Every trial file of the study, each checked against the identity the study expects."""
    agents = list(trials)
    seeds = trial_seeds(int(study["study"]["root_seed"]), agents, max(trials.values(), default=0))
    records: dict[str, list[TrialRecord]] = {a: [] for a in agents}
    failures: list[FailureRecord] = []
    missing: list[str] = []
    for agent in agents:
        for t in range(trials[agent]):
            ok = _results.trial_path(out, agent, t)
            bad = _results.failure_path(out, agent, t)
            record: TrialRecord | FailureRecord
            if ok.is_file():
                path, record = ok, _results.read_trial(ok)
                records[agent].append(record)
            elif bad.is_file():
                path, failure = bad, _results.read_failure(bad)
                failures.append(failure)
                record = failure
            else:
                missing.append(f"{agent}/{t}")
                continue
            diffs = identity_differences(
                record, expected_identity(study, agent, t, seeds[(agent, t)])
            )
            if diffs:
                raise _results.ResultsFileError(
                    f"'{path}' was not made for trial {t} of agent {agent!r} of this study "
                    f"({'; '.join(diffs)}). Nothing was written; run the study's command again "
                    "(it sets the file aside and runs the trial again), or remove the file."
                )
    return records, failures, missing


def assemble_study(
    out_dir: str | os.PathLike[str], *, session: Mapping[str, Any] | None = None
) -> list[FailureRecord]:
    """Build ``curves.csv``, ``trajectories.npz`` and ``manifest.json`` from ``trials/``.

    Parameters
    ----------
    out_dir : path-like
        A results directory with ``config.toml``.
    session : mapping, optional
        Timing and execution facts of the call that ran the trials, appended to the manifest's
        list of sessions together with this machine's :func:`flexhdp.provenance.collect`.

    Returns
    -------
    list of FailureRecord
        The failed trials.

    Raises
    ------
    flexhdp.results.ResultsFileError
        If a trial file cannot be read, or records another identity than the study expects of
        it (another trial, seed, episode count or configuration); nothing is written then.
    """
    out = Path(out_dir)
    study = _results.read_study_config(out / _results.CONFIG)
    agents: list[str] = list(study["study"]["agents"])
    trials = agent_trials(study)
    records, failures, missing = _read_trials(out, study, trials)
    _results.write_curves(out / _results.CURVES, [r for a in agents for r in records[a]])
    # an automatic curriculum's decisions; no file (and none left over) without one
    decisions = out / _results.DECISIONS
    if not _results.write_decisions(decisions, [r for a in agents for r in records[a]]):
        decisions.unlink(missing_ok=True)
    _results.write_flight_stats(
        out / _results.FLIGHT_STATS, [r for a in agents for r in records[a]]
    )

    flights: list[Flight] = []
    for agent in agents:
        episodes = int(study["agents"][agent]["episodes"])
        chosen = choose_flight(records[agent], episodes)
        if chosen is None:
            continue
        traj = chosen.result.trajectories[episodes]
        flights.append(
            Flight(
                agent=agent,
                trial=chosen.trial,
                episode=episodes,
                states=traj["states"],
                actions=traj["actions"],
                policy_actions=traj.get("policy_actions", traj["actions"]),
                state_names=chosen.result.state_names,
                action_names=chosen.result.action_names,
                dt=chosen.dt,
                episode_return=float(chosen.result.returns[episodes - 1]),
            )
        )
    _results.write_trajectories(out / _results.TRAJECTORIES, flights)
    # the final flights from the held-out starts; no file (and none left over) without them
    held_out = out / _results.HELD_OUT
    if not _results.write_held_out(held_out, [r for a in agents for r in records[a]]):
        held_out.unlink(missing_ok=True)

    manifest_path = out / _results.MANIFEST
    previous = _previous_sessions(manifest_path, study_fingerprint(study), agents)
    compute = {
        a: {
            "trials": len(records[a]),
            "sum_s": math.fsum(float(np.sum(r.result.wall_time)) for r in records[a]),
            "mean_per_trial_s": (
                math.fsum(float(np.sum(r.result.wall_time)) for r in records[a]) / len(records[a])
                if records[a]
                else None
            ),
        }
        for a in agents
    }
    # CPU, BLAS kernel, numpy/numba targets, libc: why two machines differ in the last bits.
    # Each session keeps its own, so a study resumed elsewhere records both machines.
    machine = provenance.collect()
    manifest = {
        "format_version": formats.MANIFEST,
        "study": {
            "agents": agents,
            "trials": int(study["study"]["trials"]),
            "agent_trials": trials,
            "root_seed": int(study["study"]["root_seed"]),
            "seed_scheme": SEED_SCHEME,
            "seed_keys": {a: agent_seed_key(a) for a in agents},
            "fingerprint": study_fingerprint(study),
            "record_episodes": study["study"]["record_episodes"],
        },
        "status": "complete" if not failures and not missing else "incomplete",
        "counts": {
            "expected": sum(trials.values()),
            "succeeded": sum(len(v) for v in records.values()),
            "failed": len(failures),
            "missing": len(missing),
        },
        # per agent: what report, plot and compare check curves.csv against
        "agent_counts": {
            a: {
                "expected": trials[a],
                "succeeded": len(records[a]),
                "failed": sum(f.agent == a for f in failures),
                "missing": sum(m.startswith(f"{a}/") for m in missing),
            }
            for a in agents
        },
        "failures": [
            {
                "agent": f.agent,
                "trial": f.trial,
                "seed": {
                    "entropy": f.identity.seed_entropy,
                    "spawn_key": list(f.identity.spawn_key),
                },
                "error_type": f.error_type,
                "message": f.message,
            }
            for f in failures
        ],
        "missing": missing,
        "flights": [
            {"agent": f.agent, "trial": f.trial, "episode": f.episode, "key": f.key}
            for f in flights
        ],
        "flight_rule": (
            "final episode of the trial whose final-episode return is closest to the median "
            "(ties: lowest trial index)"
        ),
        "timings": {
            "compute": compute,
            "sessions": (
                [*previous, {**session, "provenance": machine}] if session is not None else previous
            ),
        },
        "environment": {**provenance.environment_info(), "provenance": machine},
    }
    _results.write_json(manifest_path, manifest)
    return failures
