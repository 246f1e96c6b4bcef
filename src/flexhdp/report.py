"""The reproduction report of a study: ``report.md`` with its figures and reference returns.

It puts side by side, per agent, what the paper reports in Section VI (final median episode
return: SFA about -800, FFA about -240, after 150 episodes and over 64 trials) and what the
study measured, read from ``curves.csv`` only:

* the median return of the final episode over the trials, with its 32nd-68th percentile band;
* the median over trials of each trial's mean return over its last 10 episodes, with its band;
* the first episode at which the median learning curve reaches a threshold (default -1000);
* the compute time (sum of the trials' episode wall times) and the study's wall time;

next to the task's reference returns from :mod:`flexhdp.optimal_control` (``bounds.json``):
doing nothing (a = 0, about -750 on the quadrotor), the best PD altitude controller and the
optimal open-loop action sequence, the best return any controller can earn from the start state.
The *normalised score* (median - do-nothing) / (optimal - do-nothing) is 0 for doing nothing and
1 for optimal control.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp import results as _results
from flexhdp.plotting import BAND_PERCENTILES, PAPER_FINAL_MEDIAN, band, paper_final_median
from flexhdp.results import Flight

__all__ = [
    "DEFAULT_THRESHOLD",
    "PAPER_FINAL_MEDIAN",
    "AgentSummary",
    "compute_bounds",
    "cost_breakdown",
    "format_return",
    "summarize",
    "write_report",
]

#: Default threshold for "the episode at which the median first reaches it".
DEFAULT_THRESHOLD = -1000.0
#: Episodes averaged for the "last 10 episodes" figure.
LAST_EPISODES = 10

SUMMARY = "summary.json"


def format_return(value: float | None) -> str:
    """A return as shown in the report: one decimal, or an em dash for None/NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return f"{value:.1f}"


@dataclass(frozen=True)
class AgentSummary:
    """Headline numbers of one agent (all returns are episode returns, sum of rho).

    Attributes
    ----------
    agent : str
    trials : int
        Successful trials.
    failed : int
        Failed trials.
    episodes : int
    final_median, final_low, final_high : float
        Median and 32nd/68th percentiles over trials of the final episode's return.
    last10_median, last10_low, last10_high : float
        The same for each trial's mean return over its last 10 episodes.
    threshold : float
    first_episode_at_threshold : int or None
        First 1-based episode whose median return is >= threshold; None if never.
    compute_time_s : float
        Sum of the episode wall times of all trials [s].
    mean_trial_time_s : float
        compute_time_s / trials [s].
    paper_final_median : float or None
    optimal, do_nothing : float or None
        Reference returns of the agent's task.
    gap_to_optimal : float or None
        optimal - final_median (>= 0 unless the optimiser failed).
    normalised_score : float or None
        (final_median - do_nothing) / (optimal - do_nothing).
    """

    agent: str
    trials: int
    failed: int
    episodes: int
    final_median: float
    final_low: float
    final_high: float
    last10_median: float
    last10_low: float
    last10_high: float
    threshold: float
    first_episode_at_threshold: int | None
    compute_time_s: float
    mean_trial_time_s: float
    paper_final_median: float | None
    optimal: float | None
    do_nothing: float | None
    gap_to_optimal: float | None
    normalised_score: float | None


def _task_key(env_id: str, env_kwargs: Mapping[str, Any]) -> str:
    return json.dumps({"id": env_id, "kwargs": dict(env_kwargs)}, sort_keys=True)


def compute_bounds(results_dir: str | os.PathLike[str], *, force: bool = False) -> dict[str, Any]:
    """Reference returns of every task in a study, cached in ``bounds.json``.

    Parameters
    ----------
    results_dir : path-like
        A results directory with ``config.toml``.
    force : bool
        Recompute even if ``bounds.json`` holds the task.

    Returns
    -------
    dict
        ``{"tasks": {task key: TaskBounds.to_dict() or {"error": message}}}``; the key is the
        JSON of the env id and kwargs.
    """
    from flexhdp.optimal_control import exploration_reference, task_bounds

    root = Path(results_dir)
    study = _results.read_study_config(root / _results.CONFIG)
    path = root / _results.BOUNDS
    cached: dict[str, Any] = {"tasks": {}}
    if path.is_file() and not force:
        cached = _results.read_bounds(path)
        cached.setdefault("tasks", {})
    changed = False
    for cfg in study["agents"].values():
        env_id = cfg["env"]["id"]
        kwargs = cfg["env"].get("kwargs", {})
        key = _task_key(env_id, kwargs)
        if key in cached["tasks"]:
            continue
        try:
            cached["tasks"][key] = task_bounds(env_id, kwargs).to_dict()
        except ValueError as exc:  # e.g. a non-quadratic reward: no reference, but a report
            cached["tasks"][key] = {"error": str(exc)}
        changed = True
    explore = cached.setdefault("exploration", {})
    for agent, cfg in study["agents"].items():
        b = cached["tasks"].get(_task_key(cfg["env"]["id"], cfg["env"].get("kwargs", {})), {})
        settings = _final_exploration(cfg)
        if "pd_gains" not in b or explore.get(agent, {}).get("settings") == settings:
            continue
        try:
            ref = exploration_reference(
                cfg["env"]["id"],
                cfg["env"].get("kwargs", {}),
                pd_gains=tuple(b["pd_gains"]),
                interval=settings["interval"],
                exploration_fraction=settings["exploration_fraction"],
                active_actions=settings["actions"],
            )
        except ValueError as exc:
            ref = {"error": str(exc)}
        explore[agent] = {"settings": settings, **ref}
        changed = True
    if changed:
        _results.write_bounds(path, cached)
    return cached


def _final_exploration(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Exploration interval j, fraction and active actions of a config's last phase."""
    cur = cfg["curriculum"]
    interval = int(cur.get("exploration_interval", 2))
    actions = list(cur["actions"])
    for phase in cur.get("phases", []):
        if phase.get("exploration_interval") is not None:
            interval = int(phase["exploration_interval"])
        for change in phase.get("changes", []):
            if change["op"] == "add_action" and change["variable"] not in actions:
                actions.append(change["variable"])
            elif change["op"] == "remove_action" and change["variable"] in actions:
                actions.remove(change["variable"])
    return {
        "interval": interval,
        "exploration_fraction": float(cfg["agent"].get("exploration_fraction", 1.0 / 3.0)),
        "actions": actions,
    }


def summarize(
    results_dir: str | os.PathLike[str],
    *,
    threshold: float = DEFAULT_THRESHOLD,
    bounds: Mapping[str, Any] | None = None,
) -> list[AgentSummary]:
    """Headline numbers of every agent, from ``curves.csv`` (and ``bounds``).

    Parameters
    ----------
    results_dir : path-like
    threshold : float
        Return the median curve must reach (see :class:`AgentSummary`).
    bounds : mapping, optional
        As returned by :func:`compute_bounds`; None leaves the references empty.

    Returns
    -------
    list of AgentSummary
        In the order of the agents in the study.
    """
    if not isinstance(threshold, int | float) or isinstance(threshold, bool):
        raise TypeError(f"The 'threshold' parameter must be a float. Got {threshold!r} instead.")
    root = Path(results_dir)
    curves = _results.read_curves(root / _results.CURVES)
    study = _results.read_study_config(root / _results.CONFIG)
    failed: dict[str, int] = {}
    manifest_path = root / _results.MANIFEST
    if manifest_path.is_file():
        for f in _results.read_json(manifest_path).get("failures", []):
            failed[f["agent"]] = failed.get(f["agent"], 0) + 1
    out = []
    nan = float("nan")
    for agent in study["study"]["agents"]:
        if agent not in curves.agents:  # every trial failed (or none has finished yet)
            cfg = study["agents"][agent]
            out.append(
                AgentSummary(
                    agent,
                    0,
                    failed.get(agent, 0),
                    int(cfg["episodes"]),
                    nan,
                    nan,
                    nan,
                    nan,
                    nan,
                    nan,
                    float(threshold),
                    None,
                    0.0,
                    nan,
                    paper_final_median(agent),
                    None,
                    None,
                    None,
                    None,
                )
            )
            continue
        returns = curves.matrix(agent, "return")
        wall = curves.matrix(agent, "wall_time_s")
        n_trials, n_episodes = returns.shape
        final = returns[:, -1]
        last = returns[:, -min(LAST_EPISODES, n_episodes) :].mean(axis=1)
        f_lo, f_hi = np.percentile(final, BAND_PERCENTILES)
        l_lo, l_hi = np.percentile(last, BAND_PERCENTILES)
        med_curve, _, _ = band(returns)
        reached = np.flatnonzero(med_curve >= threshold)
        episodes = curves.episodes(agent)
        first = int(episodes[reached[0]]) if reached.size else None
        cfg = study["agents"][agent]
        ref: Mapping[str, Any] = {}
        if bounds is not None:
            ref = bounds.get("tasks", {}).get(
                _task_key(cfg["env"]["id"], cfg["env"].get("kwargs", {})), {}
            )
        optimal = ref.get("optimal")
        nothing = ref.get("do_nothing")
        final_median = float(np.median(final))
        score = None
        if optimal is not None and nothing is not None and optimal != nothing:
            score = (final_median - nothing) / (optimal - nothing)
        compute = float(math.fsum(wall.ravel()))
        out.append(
            AgentSummary(
                agent=agent,
                trials=n_trials,
                failed=failed.get(agent, 0),
                episodes=n_episodes,
                final_median=final_median,
                final_low=float(f_lo),
                final_high=float(f_hi),
                last10_median=float(np.median(last)),
                last10_low=float(l_lo),
                last10_high=float(l_hi),
                threshold=float(threshold),
                first_episode_at_threshold=first,
                compute_time_s=compute,
                mean_trial_time_s=compute / n_trials,
                paper_final_median=paper_final_median(agent),
                optimal=optimal,
                do_nothing=nothing,
                gap_to_optimal=None if optimal is None else optimal - final_median,
                normalised_score=score,
            )
        )
    return out


def cost_breakdown(flight: Flight, reward: Mapping[str, Any]) -> dict[str, float]:
    """Split a flight's return into the terms of eq. 18, one per weighted variable.

    Parameters
    ----------
    flight : Flight
    reward : mapping
        ``s_desired``, ``Ws``, ``Wa``, ``state_names``, ``action_names`` (as in ``bounds.json``).

    Returns
    -------
    dict of str to float
        Variable name -> sum over the steps of -1/2 W_i e_i^2 (states) or -1/2 W_j a_j^2
        (actions, the policy's unperturbed actions as in the training return); variables with
        zero weight are left out. The values add up to the flight's return.
    """
    s_names = list(reward["state_names"])
    a_names = list(reward["action_names"])
    states = flight.states[: flight.policy_actions.shape[0]]
    idx_s = [list(flight.state_names).index(n) for n in s_names]
    idx_a = [list(flight.action_names).index(n) for n in a_names]
    err = np.asarray(reward["s_desired"])[None, :] - states[:, idx_s]
    out: dict[str, float] = {}
    for i, name in enumerate(s_names):
        if reward["Ws"][i] != 0.0:
            out[name] = float(-0.5 * reward["Ws"][i] * np.sum(err[:, i] ** 2))
    acts = flight.policy_actions[:, idx_a]
    for j, name in enumerate(a_names):
        if reward["Wa"][j] != 0.0:
            out[name] = float(-0.5 * reward["Wa"][j] * np.sum(acts[:, j] ** 2))
    return out


def _band(median: float, low: float, high: float) -> str:
    return f"{format_return(median)} [{format_return(low)}, {format_return(high)}]"


def _duration(seconds: float | None) -> str:
    if seconds is None or math.isnan(seconds):
        return "—"
    if seconds < 120:
        return f"{seconds:.1f} s"
    return f"{seconds / 60:.1f} min"


def _figure(root: Path, stem: str, caption: str) -> str:
    png = Path(_results.FIGURES_DIR) / f"{stem}.png"
    if not (root / png).is_file():
        return ""
    pdf = png.with_suffix(".pdf")
    link = f" ([PDF]({pdf.as_posix()}))" if (root / pdf).is_file() else ""
    return f"![{caption}]({png.as_posix()})\n\n*{caption}*{link}\n\n"


def write_report(
    results_dir: str | os.PathLike[str],
    *,
    threshold: float = DEFAULT_THRESHOLD,
    bounds: bool | Mapping[str, Any] = True,
) -> Path:
    """Write ``report.md`` (and ``summary.json``) into a results directory.

    Parameters
    ----------
    results_dir : path-like
        A results directory (``config.toml``, ``curves.csv``, optionally ``manifest.json``,
        ``bounds.json`` and ``figures/``).
    threshold : float
        See :func:`summarize`.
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
    summaries = summarize(root, threshold=threshold, bounds=refs)
    manifest: dict[str, Any] = {}
    if (root / _results.MANIFEST).is_file():
        manifest = _results.read_json(root / _results.MANIFEST)
    study = _results.read_study_config(root / _results.CONFIG)
    text = _render(root, study, manifest, summaries, refs, threshold)
    _results.write_json(
        root / SUMMARY,
        {"threshold": threshold, "agents": [asdict(s) for s in summaries]},
    )
    path = root / _results.REPORT
    _results.atomic_write_text(path, text)
    return path


def _render(
    root: Path,
    study: Mapping[str, Any],
    manifest: Mapping[str, Any],
    summaries: Sequence[AgentSummary],
    refs: Mapping[str, Any] | None,
    threshold: float,
) -> str:
    s = study["study"]
    env = manifest.get("environment", {})
    git = env.get("git") or {}
    host = env.get("host", {})
    sessions = manifest.get("timings", {}).get("sessions", [])
    wall = sum(float(x.get("wall_time_s", 0.0)) for x in sessions) if sessions else None
    last = sessions[-1] if sessions else {}
    episodes = {a.agent: a.episodes for a in summaries}
    lines = [
        "# Reproduction report: flexible vs static MLAC on the 2D quadrotor hover task",
        "",
        "Helmer, de Visser & van Kampen, *Flexible Heuristic Dynamic Programming for "
        "Reinforcement Learning in Quad-Rotors*, AIAA 2018-2134, Section VI and Figures 6-9.",
        "",
        f"- Agents: {', '.join(s['agents'])}; {s['trials']} trials each; episodes: "
        + ", ".join(f"{a} {e}" for a, e in episodes.items()),
        f"- Root seed {s['root_seed']}; {s.get('seed_scheme', '')}",
        f"- flexhdp {env.get('packages', {}).get('flexhdp', '?')}, git "
        f"{git.get('commit', 'unknown')[:12]}{' (modified)' if git.get('dirty') else ''}; "
        f"Python {env.get('python', '?')}, numpy {env.get('packages', {}).get('numpy', '?')}",
        f"- Host {host.get('name', '?')} ({host.get('cpu_count', '?')} CPUs); last run: "
        f"{last.get('backend', '?')} backend, n_jobs = {last.get('n_jobs', '?')}, "
        f"finished {last.get('finished', '?')}",
        f"- Study wall time (all runs of this directory): {_duration(wall)}",
        "",
        "## Headline numbers",
        "",
        "Episode return = sum of rho(s_t, a_t) over the episode (paper eq. 18); medians and "
        "[32nd, 68th] percentiles over trials (the band of the paper's Figures 6-7).",
        "",
        "| Agent | Trials (failed) | Final episode | Last 10 episodes | Paper (final median) "
        f"| First episode with median >= {threshold:g} | Gap to optimal | Normalised score "
        "| Compute time |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for a in summaries:
        paper = format_return(a.paper_final_median)
        if a.paper_final_median is not None and a.trials:
            paper += f" (study - paper: {a.final_median - a.paper_final_median:+.1f})"
        first = (
            "never" if a.first_episode_at_threshold is None else str(a.first_episode_at_threshold)
        )
        score = "—" if a.normalised_score is None else f"{a.normalised_score:.3f}"
        lines.append(
            f"| {a.agent} | {a.trials} ({a.failed}) "
            f"| {_band(a.final_median, a.final_low, a.final_high)} "
            f"| {_band(a.last10_median, a.last10_low, a.last10_high)} "
            f"| {paper} | {first} | {format_return(a.gap_to_optimal)} | {score} "
            f"| {_duration(a.compute_time_s)} ({_duration(a.mean_trial_time_s)} per trial) |"
        )
    lines += _milestones(root, summaries)
    lines += ["", "## Reference returns of the task", ""]
    if refs:
        lines += [
            "Same plant, reward, start state and episode length as the training episodes "
            "(quadrotor: s0 = [0, -9, 0, 0, 0, 0], 150 steps), computed by stepping the "
            "environment:",
            "",
            "| Task | Do nothing (a = 0) | Best PD altitude controller | Optimal control "
            "(open loop, L-BFGS-B) |",
            "|---|---|---|---|",
        ]
        for key, b in refs.get("tasks", {}).items():
            task = json.loads(key)
            name = task["id"] + (f" {task['kwargs']}" if task["kwargs"] else "")
            if "error" in b:
                lines.append(f"| {name} | — | — | not available: {b['error']} |")
                continue
            kp, kd = b["pd_gains"]
            lines.append(
                f"| {name} | {format_return(b['do_nothing'])} "
                f"| {format_return(b['pd'])} (k_p = {kp:g}, k_d = {kd:g}) "
                f"| {format_return(b['optimal'])} "
                f"({'stays in bounds' if b['optimal_in_bounds'] else 'LEAVES THE BOUNDS'}) |"
            )
            failed = [k for k, ok in b.get("checks", {}).items() if not ok]
            if failed:
                lines.append(f"| WARNING: optimiser check failed: {', '.join(failed)} | | | |")
        explore = refs.get("exploration", {})
        if explore:
            lines += [
                "",
                "The training returns are earned with exploration: every j-th action is "
                "perturbed by N(0, (fraction x limit)^2) (Section V.D). What the PD controller "
                "above (with a pitch-attitude term, gains tuned on the noisy task) earns under "
                "each agent's final exploration, over 64 noisy episodes, with the same return "
                "convention (rho of the controller's own action):",
                "",
                "| Agent | Exploration (final phase) | PD under that exploration: median "
                "[32nd, 68th] | Gains (k_p, k_d, k_theta, k_thetadot) |",
                "|---|---|---|---|",
            ]
            for agent, e in explore.items():
                st = e["settings"]
                where = f"j = {st['interval']}, {', '.join(st['actions'])} perturbed"
                if "error" in e:
                    lines.append(f"| {agent} | {where} | not available: {e['error']} | — |")
                    continue
                gains = ", ".join(f"{g:g}" for g in e["gains"])
                lines.append(
                    f"| {agent} | {where} | {_band(e['median'], e['low'], e['high'])} | {gains} |"
                )
        lines += [
            "",
            "The optimal return is the best found by L-BFGS-B over the whole action sequence "
            "(adjoint gradient), started from the do-nothing and the PD sequences; since the "
            "plant is deterministic and the start fixed, no policy can earn more than the true "
            "optimum, and the value shown is a tight lower estimate of it (restarts from "
            "perturbed optima do not improve it).",
            "",
        ]
    else:
        lines += ["Not computed.", ""]
    lines += _breakdown_section(root, study, refs)
    lines += _attitude_section(root, study, summaries)
    lines += ["## Figures", ""]
    lines.append(
        _figure(
            root,
            "learning_curves",
            "All agents: median episode return and 32-68 percentile band (Figures 6-7).",
        )
    )
    for a in summaries:
        lines.append(
            _figure(
                root,
                f"learning_curve_{a.agent}",
                f"{a.agent}: median and 32-68 percentile band over {a.trials} trials; the "
                "dashed line marks a phase change.",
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
    lines.insert(
        lines.index("## Figures") + 2,
        _figure(
            root,
            "learning_curves_references",
            "Medians and bands on a symmetric-log axis against do nothing, the PD controller "
            "under the training's exploration and optimal control.",
        ),
    )
    lines.append(_figure(root, "memory_sizes", "Samples in each memory (median over trials)."))
    failures = manifest.get("failures", [])
    if failures:
        lines += ["## Failed trials", ""]
        for f in failures:
            lines.append(f"- {f['agent']} trial {f['trial']}: {f['error_type']}: {f['message']}")
        lines.append("")
    lines += [
        "## How the numbers are computed",
        "",
        f"All numbers come from `{_results.CURVES}` (one row per agent, trial and episode). "
        "'Final episode' is the return of the last training episode; 'Last 10 episodes' the "
        "median over trials of each trial's mean return over its last 10 episodes; percentiles "
        "use numpy's linear interpolation. 'Normalised score' = (final median - do nothing) / "
        "(optimal - do nothing). 'Compute time' sums the trials' episode wall times (divide by "
        "the number of workers for the elapsed time). The training returns include the "
        "exploration perturbations, as in the paper's figures.",
        "",
    ]
    return "\n".join(line for line in lines if line is not None).rstrip() + "\n"


#: Episodes at which the median is tabulated: the paper's landmarks (a decent FFA policy after
#: about 20 episodes, the expansion after 75, the hold 76-78, recovery by about 105-110).
MILESTONES = (1, 10, 20, 50, 75, 76, 78, 90, 110, 130, 150)


def _milestones(root: Path, summaries: Sequence[AgentSummary]) -> list[str]:
    curves = _results.read_curves(root / _results.CURVES)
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


def _breakdown_section(
    root: Path, study: Mapping[str, Any], refs: Mapping[str, Any] | None
) -> list[str]:
    """Where the stored flights (and the optimal one) lose their reward."""
    path = root / _results.TRAJECTORIES
    if not refs or not path.is_file():
        return []
    rows: list[tuple[str, float, dict[str, float]]] = []
    optimal_rows: list[tuple[str, float, dict[str, float]]] = []
    seen: set[str] = set()
    names: list[str] = []
    for flight in _results.read_trajectories(path):
        cfg = study["agents"].get(flight.agent)
        if cfg is None:
            continue
        b = refs.get("tasks", {}).get(_task_key(cfg["env"]["id"], cfg["env"].get("kwargs", {})))
        if not b or "reward" not in b:
            continue
        terms = cost_breakdown(flight, b["reward"])
        names = list(terms)
        label = f"{flight.agent}, trial {flight.trial}, episode {flight.episode}"
        rows.append((label, flight.episode_return, terms))
        key = _task_key(cfg["env"]["id"], cfg["env"].get("kwargs", {}))
        if "optimal_states" in b and key not in seen:
            seen.add(key)
            acts = np.asarray(b["optimal_actions"], dtype=np.float64)
            best = Flight(
                "optimal",
                0,
                0,
                np.asarray(b["optimal_states"], dtype=np.float64),
                acts,
                acts,
                tuple(b["reward"]["state_names"]),
                tuple(b["reward"]["action_names"]),
                flight.dt,
                float(b["optimal"]),
            )
            optimal_rows.append(
                (
                    f"optimal control ({cfg['env']['id']})",
                    best.episode_return,
                    cost_breakdown(best, b["reward"]),
                )
            )
    rows += optimal_rows
    if not rows:
        return []
    lines = [
        "## Where the reward is lost",
        "",
        "The return of each stored flight split into the terms of eq. 18 (sum over the steps "
        "of -1/2 W e^2 per state, -1/2 W a^2 per action with the policy's actions); the terms "
        "add up to the return.",
        "",
        "| Flight | Return | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for label, ret, terms in rows:
        cells = " | ".join(format_return(terms.get(n)) for n in names)
        lines.append(f"| {label} | {format_return(ret)} | {cells} |")
    lines.append("")
    return lines


#: A final flight that pitched beyond this [rad] went (near) vertical or flipped.
STEEP_PITCH = float(np.radians(80.0))


def _episode_length(cfg: Mapping[str, Any]) -> int | None:
    """Steps of an episode that stays in bounds: the env's ``max_episode_steps``.

    An episode that leaves the bounds learns from the step at the out-of-bounds state as well
    (:func:`flexhdp.training.train`), so it has at most one step more than this, when it leaves
    at the last transition; any other count means it ended early.
    """
    from flexhdp import envs

    steps = cfg["env"].get("kwargs", {}).get("max_episode_steps")
    if steps is None:
        try:
            steps = envs.find_spec(cfg["env"]["id"]).max_episode_steps
        except (TypeError, ValueError):
            return None
    return None if steps is None else int(steps)


def _attitude_section(
    root: Path, study: Mapping[str, Any], summaries: Sequence[AgentSummary]
) -> list[str]:
    """How many final flights pitched the vehicle beyond 80 degrees, and what it cost.

    A hovering policy needs a few degrees of pitch at most; a flight that goes (near) vertical
    loses altitude control and pays W_theta theta^2 on a large angle. With the env's default
    unwrapped pitch such a vehicle can keep rotating; with the original implementation's folded
    pitch (``pitch = "folded"``, the paper presets) theta is folded back at 90 degrees.
    """
    path = root / _results.FLIGHT_STATS
    if not path.is_file():
        return []
    stats = _results.read_flight_stats(path)
    if "max_abs_theta" not in stats:
        return []
    lines = [
        "## Flights that pitch past 80 degrees",
        "",
        "Final training episode of every trial (from `flight_stats.csv`): how many pitched the "
        "vehicle beyond |theta| = 80 degrees at some step (near vertical or flipped; a hover "
        "needs a few degrees), and the median return of those and of the others.",
        "",
        "| Agent | Trials | Beyond 80 degrees | Median return, those | Median return, others "
        "| Ended early (out of bounds) |",
        "|---|---|---|---|---|---|",
    ]
    for a in summaries:
        mask = (stats["agent"] == a.agent) & (stats["episode"] == a.episodes)
        if not np.any(mask):
            continue
        flipped = stats["max_abs_theta"][mask] > STEEP_PITCH
        ret = stats["return"][mask]
        length = _episode_length(study["agents"][a.agent])
        steps = stats["steps"][mask]
        # without a known episode length, the longest flight of the agent stands in for it
        early = int(np.sum(steps != (length if length is not None else np.max(steps))))
        med_f = float(np.median(ret[flipped])) if flipped.any() else None
        med_n = float(np.median(ret[~flipped])) if (~flipped).any() else None
        lines.append(
            f"| {a.agent} | {int(mask.sum())} | {int(flipped.sum())} | {format_return(med_f)} "
            f"| {format_return(med_n)} | {early} |"
        )
    lines.append("")
    return lines
