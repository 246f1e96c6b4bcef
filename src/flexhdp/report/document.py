"""``report.md``: the study's numbers next to the paper's, one function per section.

The report puts side by side, per agent, what the paper reports in Section VI (final median
episode return: SFA about -800, FFA about -240, after 150 episodes and over 64 trials) and what
the study measured (:mod:`flexhdp.report.summary`), next to the task's reference returns
(:mod:`flexhdp.report.bounds`), where the reward is lost (:mod:`flexhdp.report.breakdown`),
the flights that pitch past 80 degrees (:mod:`flexhdp.report.flips`) and the figures that
:func:`flexhdp.plotting.plot_study` drew. A section without its input file is left out, so a
report can be written for any results directory.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.experiment import agent_trials
from flexhdp.paper import CITATION, MILESTONES
from flexhdp.report.baselines import baseline_section
from flexhdp.report.bounds import compute_bounds
from flexhdp.report.breakdown import breakdown_section
from flexhdp.report.decisions import decisions_section
from flexhdp.report.flips import attitude_section
from flexhdp.report.generalisation import generalisation_section, generalisation_summary
from flexhdp.report.references import references_section
from flexhdp.report.summary import AgentSummary, format_return, summarize
from flexhdp.results import (
    CONFIG,
    CURVES,
    FIGURES_DIR,
    MANIFEST,
    REPORT,
    atomic_write_text,
    read_curves,
    read_json,
    read_study_config,
    write_json,
)

__all__ = ["SUMMARY", "write_report"]

#: The headline numbers as JSON, written next to the report.
SUMMARY = "summary.json"


def write_report(
    results_dir: str | os.PathLike[str],
    *,
    thresholds: Sequence[float] | None = None,
    bounds: bool | Mapping[str, Any] = True,
) -> Path:
    """Write ``report.md`` (and ``summary.json``) into a results directory.

    Parameters
    ----------
    results_dir : path-like
        A results directory (``config.toml``, ``curves.csv``, optionally ``manifest.json``,
        ``bounds.json`` and ``figures/``).
    thresholds : sequence of float
        See :func:`~flexhdp.report.summary.summarize`.
    bounds : bool or mapping
        True: read ``bounds.json``, computing it first if needed (seconds); False: no
        references; a mapping: use it.

    Returns
    -------
    Path
        The report.
    """
    root = Path(results_dir)
    if bounds is True:
        refs: Mapping[str, Any] | None = compute_bounds(root)
    elif bounds is False:
        refs = None
    else:
        refs = bounds
    summaries = summarize(root, thresholds=thresholds, bounds=refs)
    manifest: dict[str, Any] = {}
    if (root / MANIFEST).is_file():
        manifest = read_json(root / MANIFEST)
    study = read_study_config(root / CONFIG)
    held_out = generalisation_summary(root, references=refs is not None)
    lines = [
        *_header(study, manifest, summaries),
        *_headline(summaries, _has_baselines(study)),
        *baseline_section(root, study, summaries),
        *generalisation_section(held_out, root),
        *_milestones(root, summaries),
        *references_section(refs),
        *breakdown_section(root, study, refs),
        *attitude_section(root, study, summaries),
        *decisions_section(root, study, summaries),
        *_figures(root, manifest, summaries),
        *_failures(manifest),
        *_method(any(a.greedy_median is not None for a in summaries), _has_baselines(study)),
    ]
    data = {"thresholds": list(summaries[0].thresholds), "agents": [asdict(s) for s in summaries]}
    write_json(root / SUMMARY, {**data, **({"generalisation": held_out} if held_out else {})})
    path = root / REPORT
    atomic_write_text(path, "\n".join(lines).rstrip() + "\n")
    return path


def _has_baselines(study: Mapping[str, Any]) -> bool:
    """Whether a study holds Stable-Baselines3 baselines (docs/baselines.md)."""
    return any("baseline" in cfg for cfg in study["agents"].values())


def _band(median: float | None, low: float | None, high: float | None) -> str:
    return f"{format_return(median)} [{format_return(low)}, {format_return(high)}]"


def _duration(seconds: float | None) -> str:
    if seconds is None or math.isnan(seconds):
        return "—"
    if seconds < 120:
        return f"{seconds:.1f} s"
    return f"{seconds / 60:.1f} min"


def _header(
    study: Mapping[str, Any], manifest: Mapping[str, Any], summaries: Sequence[AgentSummary]
) -> list[str]:
    """Title, the paper, and what was run where (from ``manifest.json``)."""
    s = study["study"]
    env = manifest.get("environment", {})
    git = env.get("git") or {}
    host = env.get("host", {})
    sessions = manifest.get("timings", {}).get("sessions", [])
    wall = sum(float(x.get("wall_time_s", 0.0)) for x in sessions) if sessions else None
    last = sessions[-1] if sessions else {}
    episodes = {a.agent: a.episodes for a in summaries}
    trials = agent_trials(study)
    counts = (
        f"{next(iter(trials.values()))} trials each"
        if len(set(trials.values())) == 1
        else "trials: " + ", ".join(f"{a} {n}" for a, n in trials.items())
    )
    env_ids = sorted({str(study["agents"][a]["env"]["id"]) for a in s["agents"]})
    if env_ids != ["flexhdp/Quadrotor2D-v0"]:
        title = f"# Study report: {', '.join(s['agents'])} on {', '.join(env_ids)}"
    elif _has_baselines(study):
        title = (
            "# Study report: MLAC and Stable-Baselines3 baselines on the 2D quadrotor hover task"
        )
    else:
        title = "# Reproduction report: flexible vs static MLAC on the 2D quadrotor hover task"
    return [
        title,
        "",
        f"{CITATION}, Section VI and Figures 6-9.",
        "",
        f"- Agents: {', '.join(s['agents'])}; {counts}; episodes: "
        + ", ".join(f"{a} {e}" for a, e in episodes.items()),
        f"- Root seed {s['root_seed']}; {s.get('seed_scheme', '')}",
        f"- flexhdp {env.get('packages', {}).get('flexhdp', '?')}, git "
        f"{git.get('commit', 'unknown')[:12]}{' (modified)' if git.get('dirty') else ''}; "
        f"Python {env.get('python', '?')}, numpy {env.get('packages', {}).get('numpy', '?')}",
        *_runs(host, last, wall, len(sessions)),
        *_incomplete(manifest),
        "",
    ]


def _runs(
    host: Mapping[str, Any], last: Mapping[str, Any], wall: float | None, ended: int
) -> list[str]:
    """The host and the last run, or that none has ended (a study assembled while it runs)."""
    machine = f"- Host {host.get('name', '?')} ({host.get('cpu_count', '?')} CPUs); "
    if not last:
        # the manifest records a run's backend, workers and wall time when that run ends
        return [machine + "no run of this directory has ended yet, so no backend or wall time"]
    return [
        machine + f"last run: {last.get('backend', '?')} backend, n_jobs = "
        f"{last.get('n_jobs', '?')}, finished {last.get('finished', '?')}",
        f"- Study wall time: {_duration(wall)} over the {ended} run(s) of this directory that "
        "ended (a killed run records none)",
    ]


def _incomplete(manifest: Mapping[str, Any]) -> list[str]:
    """A line saying which trials a study assembled before its end lacks, or none."""
    missing = [str(m).rpartition("/")[0] for m in manifest.get("missing", [])]
    if not missing:
        return []
    counts = manifest.get("counts", {})
    lacking = ", ".join(f"{a} {n}" for a, n in Counter(missing).items())
    return [
        f"- **Incomplete:** {counts.get('succeeded', '?')} of {counts.get('expected', '?')} "
        f"trials finished; still to run: {lacking}. Every number below is over the finished "
        "trials; the study's command, run again on this directory, runs the rest."
    ]


def _headline(summaries: Sequence[AgentSummary], baselines: bool) -> list[str]:
    """One row per agent: the study's medians next to the paper's and the references."""
    # the greedy column only where a study measured greedy returns (older studies: none)
    greedy = any(a.greedy_median is not None for a in summaries)
    lines = [
        "## Headline numbers",
        "",
        "Episode return = sum of rho(s_t, a_t) over the episode (paper eq. 18); medians and "
        "[32nd, 68th] percentiles over trials (the band of the paper's Figures 6-7)."
        + (
            " 'Greedy' is the return of the unperturbed policy after the final episode, with "
            "learning off" + (" (a baseline's deterministic policy)." if baselines else ".")
            if greedy
            else ""
        )
        + (
            " A baseline's training return sums the rewards of the actions it executed while "
            "exploring its own way (docs/baselines.md)."
            if baselines
            else ""
        ),
        "",
        "| Agent | Trials (failed) | Final episode | Last 10 episodes "
        + ("| Greedy after final episode " if greedy else "")
        + "| Paper (final median) "
        + "".join(f"| First episode with median >= {t:g} " for t in summaries[0].thresholds)
        + "| Gap to optimal | Normalised score | Compute time |",
        "|---|---|---|---|---|---|---|---|"
        + "---|" * len(summaries[0].thresholds)
        + ("---|" if greedy else ""),
    ]
    for a in summaries:
        paper = format_return(a.paper_final_median)
        if a.paper_final_median is not None and a.trials:
            paper += f" (study - paper: {a.final_median - a.paper_final_median:+.1f})"
        first = " | ".join("never" if e is None else str(e) for e in a.first_episodes)
        score = "—" if a.normalised_score is None else f"{a.normalised_score:.3f}"
        lines.append(
            f"| {a.agent} | {a.trials} ({a.failed}) "
            f"| {_band(a.final_median, a.final_low, a.final_high)} "
            f"| {_band(a.last10_median, a.last10_low, a.last10_high)} "
            + (f"| {_band(a.greedy_median, a.greedy_low, a.greedy_high)} " if greedy else "")
            + f"| {paper} | {first} | {format_return(a.gap_to_optimal)} | {score} "
            f"| {_duration(a.compute_time_s)} ({_duration(a.mean_trial_time_s)} per trial) |"
        )
    return lines


def _milestones(root: Path, summaries: Sequence[AgentSummary]) -> list[str]:
    """The median return at the paper's landmark episodes (:data:`flexhdp.paper.MILESTONES`)."""
    curves = read_curves(root / CURVES)
    cols = sorted({e for a in summaries for e in MILESTONES if e <= a.episodes})
    if not summaries or not cols:
        return []
    lines = [
        "",
        "## Learning milestones",
        "",
        "Median return at selected episodes (the paper: a decent FFA policy after about 20 "
        "episodes; the expansion after episode 75 and the hold in 76-78 cause a sharp dip, "
        "recovered within about 30 episodes):",
        "",
        "| Agent | " + " | ".join(f"ep. {e}" for e in cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    for a in summaries:
        if a.agent not in curves.agents:
            continue
        med = np.median(curves.matrix(a.agent), axis=0)
        episodes = list(curves.episodes(a.agent))
        cells = [
            format_return(float(med[episodes.index(e)])) if e in episodes else "—" for e in cols
        ]
        lines.append(f"| {a.agent} | " + " | ".join(cells) + " |")
    return lines


def _figure(root: Path, stem: str, caption: str) -> str:
    """A figure with its caption and PDF link, or "" when it was not drawn."""
    png = Path(FIGURES_DIR) / f"{stem}.png"
    if not (root / png).is_file():
        return ""
    pdf = png.with_suffix(".pdf")
    link = f" ([PDF]({pdf.as_posix()}))" if (root / pdf).is_file() else ""
    return f"![{caption}]({png.as_posix()})\n\n*{caption}*{link}\n\n"


def _animation(root: Path, stem: str, caption: str) -> str:
    """A flight's GIF with its caption, or "" when it was not drawn."""
    gif = Path(FIGURES_DIR) / f"{stem}.gif"
    if not (root / gif).is_file():
        return ""
    return f"![{caption}]({gif.as_posix()})\n\n*{caption}*\n\n"


def _figures(
    root: Path, manifest: Mapping[str, Any], summaries: Sequence[AgentSummary]
) -> list[str]:
    """The figures of :func:`flexhdp.plotting.plot_study` that exist, in reading order."""
    lines = [
        "## Figures",
        "",
        _figure(
            root,
            "learning_curves_references",
            "Medians and bands on a symmetric-log axis against do nothing, the PD controller "
            "under the training's exploration and optimal control.",
        ),
        _figure(
            root,
            "greedy_curves_references",
            "Greedy returns (the policy from s0 after each episode, learning off, no "
            "exploration): medians and bands on a symmetric-log axis against do nothing, the PD "
            "controller and optimal control.",
        ),
        _figure(
            root,
            "learning_curves",
            "All agents: median episode return and 32-68 percentile band (Figures 6-7).",
        ),
    ]
    for a in summaries:
        lines.append(
            _figure(
                root,
                f"learning_curve_{a.agent}",
                f"{a.agent}: median and 32-68 percentile band over {a.trials} trials; the "
                "dashed line marks a phase change; the dotted line, where drawn, is the greedy "
                "median.",
            )
        )
    for f in manifest.get("flights", []):
        lines.append(
            _figure(
                root,
                f"motion_{f['agent']}",
                f"{f['agent']}, trial {f['trial']}, episode {f['episode']} (final episode of "
                "the trial closest to the median): the quadrotor every 3rd step, older frames "
                "fainter, up is up (Figure 8).",
            )
        )
        lines.append(
            _figure(
                root,
                f"time_histories_{f['agent']}",
                f"{f['agent']}, trial {f['trial']}, episode {f['episode']}: states and actions "
                "over time (Figure 9).",
            )
        )
        lines.append(
            _animation(
                root,
                f"flight_{f['agent']}",
                f"{f['agent']}, trial {f['trial']}, episode {f['episode']}: the same flight "
                "animated in real time, drawn by the environment's render code.",
            )
        )
    lines.append(_figure(root, "memory_sizes", "Samples in each memory (median over trials)."))
    drawn = [line for line in lines[2:] if line]
    if not drawn:
        # a directory reported before (or without) ``flexhdp plot``
        return [
            *lines[:2],
            "None drawn yet: `flexhdp plot RESULTS_DIR` draws them into `figures/`.",
            "",
        ]
    return [*lines[:2], *drawn]


def _failures(manifest: Mapping[str, Any]) -> list[str]:
    """The trials that raised, with their errors (from ``manifest.json``)."""
    failures = manifest.get("failures", [])
    if not failures:
        return []
    lines = ["## Failed trials", ""]
    for f in failures:
        lines.append(f"- {f['agent']} trial {f['trial']}: {f['error_type']}: {f['message']}")
    lines.append("")
    return lines


def _method(greedy: bool, baselines: bool = False) -> list[str]:
    """How every number of the report is computed (``greedy``: with the greedy returns;
    ``baselines``: with Stable-Baselines3 baselines)."""
    return [
        "## How the numbers are computed",
        "",
        f"All numbers come from `{CURVES}` (one row per agent, trial and episode). "
        "'Final episode' is the return of the last training episode; 'Last 10 episodes' the "
        "median over trials of each trial's mean return over its last 10 episodes; percentiles "
        "use numpy's linear interpolation. 'Normalised score' = (final median - do nothing) / "
        "(optimal - do nothing). 'Compute time' sums the trials' episode wall times (divide by "
        "the number of workers for the elapsed time). The training returns include the "
        "exploration perturbations, as in the paper's figures"
        + (
            "; a baseline's, the exploration of its algorithm (SAC's sampled actions, TD3's "
            "action noise and random warm-up, PPO's Gaussian policy)."
            if baselines
            else "."
        )
        + (
            " A greedy return (column `greedy_return`) is one rollout from s0 of the "
            "unperturbed policy after the episode, with nothing learned or changed; it counts "
            "the same rewards as a training return."
            if greedy
            else ""
        ),
        "",
    ]
