"""The ``flexhdp tune`` sub-command: its options and what it runs (paper Section V.C).

``flexhdp.cli`` registers the sub-command with :func:`add_arguments` and calls :func:`run`;
everything specific to the tuning command line lives here, the tuning itself in
:mod:`flexhdp.tuning`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flexhdp.argtypes import int_at_least, jobs
from flexhdp.cli.commands import help_of
from flexhdp.config import ExperimentConfig, apply_overrides, load_config
from flexhdp.errors import InputError
from flexhdp.results import ResultsFileError, directory_lock
from flexhdp.tuning import (
    WARPS,
    AgentSetup,
    ObjectiveSpec,
    SearchSpace,
    TuningSettings,
    default_space,
    load_space,
    tune_config,
    tune_fair,
)

__all__ = ["DESCRIPTION", "add_arguments", "add_tune", "run"]

DEFAULT_EVALUATIONS = 30
DEFAULT_INITIAL = 5
DEFAULT_TRIALS = 4

DESCRIPTION = (
    "Tune the learning parameters of a preset or TOML configuration by Bayesian optimisation "
    "(Gaussian process, expected improvement; paper Section V.C). Each evaluation trains "
    "--trials trials on the same seeds, in parallel; the objective is by default the median "
    "over trials of the mean return over the last 20 episodes. The run writes history.jsonl "
    "after every evaluation and resumes from it when the same command is run again; it exports "
    "the best parameters as best.toml (a full preset for `flexhdp experiment`), summary.md and "
    "convergence.png. With --protocol fair --agents A B, both agents are tuned with the same "
    "objective, budget and seeds and compared in comparison.md."
)


def add_tune(sub: Any) -> None:
    """Add ``flexhdp tune``."""
    p = sub.add_parser("tune", help=help_of("tune"), description=DESCRIPTION)
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``flexhdp tune`` on parser ``p``."""
    p.add_argument(
        "config",
        nargs="?",
        metavar="CONFIG",
        help="preset name (paper-sfa, paper-ffa, ...) or TOML file; omit with --agents",
    )
    p.add_argument(
        "--space",
        action="append",
        metavar="SPACE",
        help="search-space TOML file or preset name; repeat once per agent with --agents "
        "(default: the preset's space in flexhdp/presets/spaces/)",
    )
    p.add_argument(
        "--evaluations",
        type=int_at_least(1),
        default=DEFAULT_EVALUATIONS,
        help=f"total evaluations per agent, incl. start and random ones (default "
        f"{DEFAULT_EVALUATIONS}); raise it to extend a finished run",
    )
    p.add_argument(
        "--initial",
        type=int_at_least(0),
        default=DEFAULT_INITIAL,
        help=f"random evaluations before expected improvement (default {DEFAULT_INITIAL})",
    )
    p.add_argument(
        "--trials",
        type=int_at_least(1),
        default=DEFAULT_TRIALS,
        help=f"training trials per evaluation, on the same seeds for every candidate "
        f"(default {DEFAULT_TRIALS})",
    )
    p.add_argument(
        "--episodes", type=int_at_least(1), help="episodes per trial (default: the config's)"
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a configuration value (dotted key, TOML value; repeatable)",
    )
    p.add_argument(
        "--objective",
        default="return",
        metavar="SPEC",
        help="'return' (default), 'greedy' (the greedy return after each episode), "
        "'held_out' or 'held_out_worst' (the mean or worst start's greedy return over the "
        "held-out starts of [evaluation], docs/generalisation.md) or "
        "'abs_error:z=-10' (the original code's |z| error), with options "
        "',window=20,trial_statistic=mean,statistic=median'",
    )
    p.add_argument(
        "--xi", type=float, default=0.01, help="expected-improvement margin (default 0.01)"
    )
    p.add_argument(
        "--warp",
        choices=WARPS,
        default="none",
        help="fit the Gaussian process to the objective itself ('none', default) or to "
        "sign(y) log(1 + |y|) ('symlog'), for heavy-tailed returns",
    )
    p.add_argument(
        "--no-start",
        action="store_true",
        help="do not evaluate the configuration's own values first",
    )
    p.add_argument(
        "--protocol",
        choices=("single", "fair"),
        default="single",
        help="'fair': tune every --agents agent with the same goal, budget and seeds",
    )
    p.add_argument("--agents", nargs="+", metavar="CONFIG", help="agents of --protocol fair")
    p.add_argument(
        "--jobs", type=jobs, default=-1, help="parallel workers; -1 = all cores (default)"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the trials on a dask.distributed cluster (needs flexhdp[dask])",
    )
    p.add_argument("--out", type=Path, help="output directory (default: results/tune-<name>)")
    p.add_argument(
        "--seed",
        type=int_at_least(0),
        help="root seed of the trial seeds and the proposals (default: the config's)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def _load(
    name: str, overrides: list[str], episodes: int | None
) -> tuple[ExperimentConfig, ExperimentConfig]:
    """(evaluated config, export base): the export keeps the preset's own episode count."""
    try:
        base = apply_overrides(load_config(name), overrides)
        evaluated = apply_overrides(base, [f"episodes={episodes}"]) if episodes else base
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from exc
    return evaluated, base


def _space(name: str, config: ExperimentConfig, given: str | None) -> SearchSpace:
    try:
        if given is not None:
            space = load_space(given)
        else:
            candidates = [name, config.name, config.name.removesuffix("-tuned")]
            for candidate in candidates[:-1]:
                try:
                    space = default_space(candidate)
                    break
                except FileNotFoundError:
                    continue
            else:
                # An exported best.toml is named "<preset>-tuned": fall back to the preset's.
                space = default_space(candidates[-1])
        space.validate_for(config)
    except (ValueError, TypeError, FileNotFoundError, KeyError) as exc:
        raise InputError(str(exc)) from exc
    return space


def _tune(
    protocol: str,
    setups: dict[str, AgentSetup],
    out: Path,
    settings: TuningSettings,
    log: Callable[[str], None],
) -> dict[str, Any]:
    """Tune under the output directory's lock; bad input (raised before the first trial of
    any agent and before any file) as an :class:`InputError`, a damaged history as itself."""
    try:
        with directory_lock(out, "flexhdp tune"):
            if protocol == "fair":
                return tune_fair(setups, out, settings, log=log)
            name, setup = next(iter(setups.items()))
            return {
                name: tune_config(
                    setup.config, setup.space, out, settings, export_config=setup.export_config,
                    log=log,
                )
            }  # fmt: skip
    except ResultsFileError:
        raise  # a file error (exit 3), though a ValueError
    except (ValueError, TypeError) as exc:  # DirectoryLockedError included
        raise InputError(str(exc)) from exc


def _agent_names(args: argparse.Namespace) -> list[str]:
    """The agents to tune: CONFIG alone, or the ``--agents`` of ``--protocol fair``."""
    if args.protocol == "fair":
        if args.config is not None:
            raise InputError("--protocol fair takes the agents from --agents, not CONFIG.")
        names = list(args.agents or [])
        if len(names) < 2:
            raise InputError(
                "--protocol fair needs at least two --agents, e.g. --agents paper-sfa paper-ffa."
            )
        return names
    if args.agents:
        raise InputError("--agents needs --protocol fair.")
    if args.config is None:
        raise InputError("give a CONFIG (preset name or TOML file) to tune.")
    return [args.config]


def _objective(args: argparse.Namespace) -> ObjectiveSpec:
    """``--objective``, parsed (and ``--xi`` checked beside it, before any config is loaded)."""
    try:
        objective = ObjectiveSpec.parse(args.objective)
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from exc
    if args.xi < 0:
        raise InputError(f"--xi must be a float >= 0. Got {args.xi} instead.")
    return objective


def _setups(args: argparse.Namespace, names: list[str]) -> dict[str, AgentSetup]:
    """Each agent's evaluated configuration, search space and export base, by its name."""
    spaces_given = list(args.space or [])
    if spaces_given and len(spaces_given) != len(names):
        raise InputError(
            f"--space must give one search space per agent ({len(names)}). "
            f"Got {len(spaces_given)} instead."
        )
    setups: dict[str, AgentSetup] = {}
    for i, name in enumerate(names):
        evaluated, base = _load(name, args.overrides, args.episodes)
        space = _space(name, evaluated, spaces_given[i] if spaces_given else None)
        if evaluated.name in setups:
            raise InputError(f"Two agents are named {evaluated.name!r}.")
        setups[evaluated.name] = AgentSetup(evaluated, space, base)
    return setups


def _settings(args: argparse.Namespace, objective: ObjectiveSpec, seed: int) -> TuningSettings:
    """The run's :class:`TuningSettings` from the options."""
    try:
        return TuningSettings(
            objective=objective,
            evaluations=args.evaluations,
            initial=args.initial,
            trials=args.trials,
            seed=seed,
            use_start=not args.no_start,
            xi=args.xi,
            warp=args.warp,
            n_jobs=args.jobs,
            backend="dask" if args.scheduler else "loky",
            scheduler=args.scheduler,
        )
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from exc


def _print_results(protocol: str, results: dict[str, Any], out: Path) -> int:
    """One line per agent (its best, or that every evaluation failed); 1 if one failed all."""
    for name, result in results.items():
        where = result.out_dir if protocol == "single" else out / name
        if result.best is None:
            print(f"{name}: every evaluation failed; see {where}/history.jsonl")
            continue
        print(
            f"{name}: best objective {result.best.objective:.6g} at evaluation "
            f"#{result.best.index} of {len(result.records)} "
            f"({result.new_evaluations} new); preset: {where}/best.toml"
        )
    if protocol == "fair":
        print(f"comparison: {out}/comparison.md")
    return 0 if all(r.best is not None for r in results.values()) else 1


def run(args: argparse.Namespace) -> int:
    """Run ``flexhdp tune``; returns 0, or 1 when every evaluation failed.

    Raises
    ------
    flexhdp.errors.InputError
        On bad input, before any training.
    """
    names = _agent_names(args)
    objective = _objective(args)
    setups = _setups(args, names)
    first = next(iter(setups.values())).config
    settings = _settings(args, objective, args.seed if args.seed is not None else int(first.seed))
    out = args.out or Path("results") / ("tune-" + "-".join(setups))

    def log(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    results = _tune(args.protocol, setups, out, settings, log)
    return _print_results(args.protocol, results, out)
