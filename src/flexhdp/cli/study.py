"""The sub-commands that run trials: ``reproduce``, ``experiment`` and ``train``.

Each loads its configurations (presets or TOML files, with ``--set`` overrides), runs them as
a study into a results directory with :func:`flexhdp.experiment.run_study` (so an interrupted
command resumes when run again), and then draws the figures and writes the report. Bad input
becomes an :class:`~flexhdp.errors.InputError` before anything is written; a damaged results
file is left to reach the entry point, which reports it as a file error.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flexhdp import results as _results
from flexhdp.agents.saving import SavingTrial
from flexhdp.argtypes import int_at_least, jobs
from flexhdp.cli.agents import continue_from, kept_agents, print_curve, report_agent
from flexhdp.cli.commands import help_of
from flexhdp.cli.results import add_threshold, print_headline, thresholds_of
from flexhdp.config import (
    ExperimentConfig,
    apply_overrides,
    config_to_dict,
    learner_table,
    list_presets,
    load_config,
)
from flexhdp.errors import InputError
from flexhdp.experiment import StudySummary, check_run, run_study

__all__ = [
    "BASELINE_PRESETS",
    "DEFAULT_OUT",
    "FRONTIER_PRESETS",
    "PAPER_PRESETS",
    "REPRODUCE_TRIALS",
    "add_experiment",
    "add_reproduce",
    "add_train",
]

#: Presets run by ``flexhdp reproduce``: the static (Figure 6) and flexible (Figure 7) agents.
PAPER_PRESETS = ("paper-sfa", "paper-ffa")
#: Presets ``flexhdp reproduce --baselines`` adds: Stable-Baselines3 on the same task and budget,
#: with SB3's defaults, the zoo's hyperparameters and those tuned from them.
BASELINE_PRESETS = (
    "sac-default",
    "td3-default",
    "ppo-default",
    "sac-zoo",
    "td3-zoo",
    "ppo-zoo",
    "sac-tuned",
    "td3-tuned",
    "ppo-tuned",
)
#: The frontier of sample efficiency on the same task and budget, in SBX (the ``[sbx]`` extra):
#: CrossQ, TQC and DroQ at their published settings. Not among ``--baselines``' defaults: they
#: need the extra, and a CrossQ or DroQ trial takes hours of a core (docs/baselines.md).
FRONTIER_PRESETS = ("crossq", "tqc", "droq")
#: Default trials of ``flexhdp reproduce``: the paper's 64 (about 3 min on 2 cores).
REPRODUCE_TRIALS = 64
DEFAULT_OUT = Path("results")

_positive_int = int_at_least(1)
_seed = int_at_least(0)


def _add_config_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a configuration value, e.g. --set agent.alpha_actor=0.2 "
        "--set agent.actor.capacity=500 (dotted keys, TOML values; repeatable; applies to "
        "every agent, a key inside [agent], [curriculum] or [baseline] to the agents that "
        "have that table)",
    )
    p.add_argument(
        "--episodes", type=_positive_int, help="episodes per trial (default: the config's)"
    )
    p.add_argument("--seed", type=_seed, help="root seed (default: the config's)")


def _add_run_options(p: argparse.ArgumentParser, *, default_trials: str) -> None:
    p.add_argument(
        "--trials",
        type=_positive_int,
        help=f"trials of every agent (default: {default_trials})",
    )
    p.add_argument(
        "--jobs",
        type=jobs,
        default=-1,
        help="parallel workers; -1 = all cores (default), 1 = in this process",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a dask.distributed cluster, e.g. tcp://10.0.0.1:8786 (needs flexhdp[dask])",
    )
    p.add_argument(
        "--retry-failed", action="store_true", help="run again trials that failed in an earlier run"
    )
    add_threshold(p)
    p.add_argument(
        "--no-report",
        action="store_true",
        help="only run the trials and write the result files (no figures, no report)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or messages")


def _load(
    names: Sequence[str], overrides: Sequence[str], episodes: int | None
) -> dict[str, ExperimentConfig]:
    """Load and override configurations; every error becomes an :class:`InputError`.

    In a study of MLAC agents and baselines, an override inside a learner's table (``agent.``,
    ``curriculum.``, ``baseline.``) applies to the configurations that have that table; one
    that no configuration has is refused by the first.
    """
    try:
        loaded = [load_config(name) for name in names]
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from exc
    held = [set(config_to_dict(cfg)) for cfg in loaded]
    configs: dict[str, ExperimentConfig] = {}
    for cfg, tables in zip(loaded, held, strict=True):
        mine = [
            o
            for o in overrides
            if learner_table(o) in (None, *tables) or not any(learner_table(o) in h for h in held)
        ]
        try:
            extra = [*mine, f"episodes={episodes}"] if episodes is not None else mine
            cfg = apply_overrides(cfg, extra)
        except (ValueError, TypeError) as exc:
            raise InputError(str(exc)) from exc
        if cfg.name in configs:
            raise InputError(
                f"Two configurations are named {cfg.name!r}; give each a distinct 'name' "
                "(e.g. --set name=...) or pass it once."
            )
        configs[cfg.name] = cfg
    return configs


def _study(configs: dict[str, ExperimentConfig], out: Path, **kwargs: Any) -> StudySummary:
    """:func:`run_study`, its refusals as :class:`InputError`; a damaged file is a file error."""
    try:
        return run_study(configs, out, **kwargs)
    except _results.ResultsFileError:
        raise
    except (ValueError, TypeError) as exc:  # StudyMismatchError included
        raise InputError(str(exc)) from exc
    except ImportError as exc:  # a baseline without the [baselines] extra: says what to install
        raise InputError(str(exc)) from exc


def _run(
    args: argparse.Namespace,
    configs: dict[str, ExperimentConfig],
    out: Path,
    trials: int | dict[str, int],
    seed: int,
    trial_fn: Any = None,
) -> int:
    """Run the study, then its figures and report, holding the directory's lock throughout."""
    try:
        with _results.directory_lock(out, f"flexhdp {args.command}"):
            return _run_locked(args, configs, out, trials, seed, trial_fn)
    except _results.DirectoryLockedError as exc:
        raise InputError(str(exc)) from exc


def _run_locked(
    args: argparse.Namespace,
    configs: dict[str, ExperimentConfig],
    out: Path,
    trials: int | dict[str, int],
    seed: int,
    trial_fn: Any,
) -> int:
    # Deferred: matplotlib, scipy.optimize and the compiled plants (about 2 s), which
    # `--no-report` never needs.
    from flexhdp.plotting import plot_study
    from flexhdp.report import compute_bounds, start_references_cached, write_report

    backend = "dask" if args.scheduler else "loky"
    if args.scheduler and importlib.util.find_spec("distributed") is None:
        raise InputError("--scheduler needs dask.distributed: pip install 'flexhdp[dask]'")
    if not args.no_report:
        # the report's checks, before the trials (the study's own are in run_study)
        try:
            check_run(thresholds=thresholds_of(args), owner=f"flexhdp {args.command}")
        except (ValueError, TypeError) as exc:
            raise InputError(str(exc)) from exc
    summary = _study(
        configs,
        out,
        trials=trials,
        root_seed=seed,
        n_jobs=args.jobs,
        backend=backend,
        scheduler=args.scheduler,
        progress=not args.quiet,
        retry_failed=args.retry_failed,
        trial_fn=trial_fn,
    )
    _say(
        args,
        f"{summary.n_run} trial(s) run, {summary.n_reused} reused, in {summary.wall_time:.1f} s",
    )
    if trial_fn is not None:
        _say(args, kept_agents(out))
    if args.no_report:
        _print_failures(summary)
        return summary.exit_code
    _say(args, "reference returns (do nothing, PD, optimal control) ...")
    compute_bounds(out)
    # the references from the held-out starts, for the figures too (none without a table)
    start_references_cached(out)
    _say(args, "figures ...")
    plot_study(out)
    _say(args, "report ...")
    report = write_report(out, thresholds=thresholds_of(args))
    print_headline(out, thresholds_of(args))
    print(f"report: {report}")
    _print_failures(summary)
    return summary.exit_code


def _print_failures(summary: StudySummary) -> None:
    """List the failed trials of the study on stderr (with or without a report)."""
    if summary.failures:
        print(f"{len(summary.failures)} trial(s) failed:", file=sys.stderr)
        for f in summary.failures:
            print(f"  {f.agent} trial {f.trial}: {f.error_type}: {f.message}", file=sys.stderr)


def _say(args: argparse.Namespace, text: str) -> None:
    if not args.quiet:
        print(text, file=sys.stderr)


def add_reproduce(sub: Any) -> None:
    """Add ``flexhdp reproduce``."""
    p = sub.add_parser(
        "reproduce",
        help=help_of("reproduce"),
        description="Run the paper's study (Helmer et al. 2018, Section VI): the static (SFA) "
        "and flexible (FFA) agents of Tables 1-2, each for --trials trials of 150 episodes; "
        "then draw Figures 6-9 and write report.md with the paper's numbers, the do-nothing "
        "return and the optimal-control bound. Interrupted runs resume where they stopped when "
        "the same command is run again.",
    )
    _add_config_options(p)
    _add_run_options(p, default_trials=str(REPRODUCE_TRIALS))
    for role, preset in zip(("sfa", "ffa"), PAPER_PRESETS, strict=True):
        p.add_argument(
            f"--{role}",
            default=preset,
            metavar="CONFIG",
            help=f"preset name or TOML file for the {role.upper()} agent (default: {preset}), "
            "e.g. the best.toml that `flexhdp tune` exports",
        )
    p.add_argument(
        "--baselines",
        nargs="*",
        metavar="CONFIG",
        help="also run Stable-Baselines3 baselines on the same task, budget and seeds (needs "
        f"flexhdp[baselines]): the named presets or TOML files, or with no names "
        f"{', '.join(BASELINE_PRESETS)}; each runs its own config's trials (16 for these "
        "presets) unless --trials is given. A SAC or TD3 trial takes minutes on one core.",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT / "reproduce",
        help="results directory (default: results/reproduce)",
    )
    p.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    baselines = [] if args.baselines is None else list(args.baselines or BASELINE_PRESETS)
    configs = _load([args.sfa, args.ffa, *baselines], args.overrides, args.episodes)
    slots = (("--sfa", args.sfa), ("--ffa", args.ffa))
    for (option, given), cfg in zip(slots, list(configs.values())[: len(slots)], strict=True):
        if cfg.baseline is not None:
            raise InputError(
                f"{option} must name an MLAC agent (a configuration with [agent] and "
                f"[curriculum]). Got {given!r} instead, a Stable-Baselines3 baseline: give it "
                "with --baselines."
            )
    seed = args.seed if args.seed is not None else next(iter(configs.values())).seed
    trials: int | dict[str, int] = args.trials or {
        name: REPRODUCE_TRIALS if i < len(PAPER_PRESETS) else cfg.trials
        for i, (name, cfg) in enumerate(configs.items())
    }
    return _run(args, configs, args.out, trials, seed)


def add_experiment(sub: Any) -> None:
    """Add ``flexhdp experiment``."""
    p = sub.add_parser(
        "experiment",
        help=help_of("experiment"),
        description="Run trials of one or more agents, given as preset names "
        f"({', '.join(list_presets())}) or TOML files, into a results directory; then draw "
        "the figures and write the report.",
    )
    p.add_argument("configs", nargs="+", metavar="CONFIG", help="preset name or TOML file")
    _add_config_options(p)
    _add_run_options(p, default_trials="each config's own")
    p.add_argument("--out", type=Path, help="results directory (default: results/<name>)")
    p.add_argument(
        "--save-agents",
        action="store_true",
        help="keep each trial's final agent in <out>/agents/<name>/trial-NNNN.npz (a baseline's "
        "SB3 model as .zip): 1.5 MB per flexhdp-ffa trial of 150 episodes, 3.1 MB per "
        "sac-tuned trial",
    )
    p.set_defaults(func=_cmd_experiment)


def _cmd_experiment(args: argparse.Namespace) -> int:
    configs = _load(args.configs, args.overrides, args.episodes)
    first = next(iter(configs.values()))
    trials: int | dict[str, int] = args.trials or {n: c.trials for n, c in configs.items()}
    seed = args.seed if args.seed is not None else first.seed
    out = args.out or DEFAULT_OUT / "-".join(configs)
    return _run(args, configs, out, trials, seed, SavingTrial(out) if args.save_agents else None)


def add_train(sub: Any) -> None:
    """Add ``flexhdp train``."""
    p = sub.add_parser(
        "train",
        help=help_of("train"),
        description="Train one agent for one trial (trial 0 of the root seed) and print each "
        "episode's return, steps, phase and memory sizes; the results directory gets the same "
        "files as a study.",
    )
    p.add_argument(
        "config",
        nargs="?",
        metavar="CONFIG",
        help="preset name or TOML file (with --from: optional, checked against the saved one)",
    )
    _add_config_options(p)
    p.add_argument("--out", type=Path, help="results directory (default: results/train-<name>)")
    p.add_argument(
        "--save",
        type=Path,
        metavar="PATH",
        help="also write the final agent to PATH (the results directory keeps it in "
        "agents/<name>/trial-0000.npz anyway; a baseline's SB3 model is a .zip)",
    )
    p.add_argument(
        "--from",
        dest="from_path",
        type=Path,
        metavar="PATH",
        help="continue training the agent saved at PATH for --episodes more episodes (default: "
        "to the end of its trial, or another trial's worth); a CONFIG or --set must agree with "
        "the saved configuration, except for the run's name, sizes and seeds",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_train)


def _cmd_train(args: argparse.Namespace) -> int:
    if args.from_path is not None:
        return continue_from(args)
    if args.config is None:
        raise InputError("train needs a CONFIG (a preset name or TOML file), or --from PATH.")
    configs = _load([args.config], args.overrides, args.episodes)
    name, cfg = next(iter(configs.items()))
    out = args.out or DEFAULT_OUT / f"train-{name}"
    seed = args.seed if args.seed is not None else cfg.seed
    summary = _study(
        configs,
        out,
        trials=1,
        root_seed=seed,
        n_jobs=1,
        progress=not args.quiet,
        trial_fn=SavingTrial(out),
    )
    if summary.failures:
        f = summary.failures[0]
        print(f"trial failed: {f.error_type}: {f.message}", file=sys.stderr)
        return 1
    rec = _results.read_trial(_results.trial_path(out, name, 0))
    print_curve(rec.result)
    print(f"results: {out}")
    report_agent(out, name, cfg.baseline is not None, args.save)
    return 0
