"""The ``flexhdp`` command line: reproduce the paper's study, run experiments, plot, report, tune.

Sub-commands (``flexhdp <command> --help`` for each)::

    flexhdp reproduce     both paper presets (Helmer et al. 2018, Section VI), figures, report
    flexhdp experiment    any preset(s) or TOML file(s), with --set key=value overrides
    flexhdp train         one trial; prints the per-episode returns
    flexhdp plot          the figures of a results directory
    flexhdp report        the report of a results directory
    flexhdp compare       whether two results directories agree, agent by agent (statistics)
    flexhdp tune          Bayesian optimisation of the learning parameters (flexhdp.tuning)

Exit codes: 0 success; 1 some trials failed (the others finished and were written); 2 bad
input (unknown preset or key, wrong value type, a results directory holding another study):
nothing was written; 3 a file could not be read or written (a read-only or full disk, ``--out``
under a regular file, a damaged results file such as a truncated ``curves.csv``) or the dask
scheduler could not be reached: trials finished before are kept; 4 (``compare`` only) the two
results directories differ at the chosen level.

Each sub-command is one ``_add_<name>(subparsers)`` function that declares its parser and sets
``func`` to the function that runs it; :data:`COMMANDS` lists them in help order.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flexhdp.argtypes import float_between, int_at_least, jobs

if TYPE_CHECKING:
    from flexhdp.config import ExperimentConfig

__all__ = ["COMMANDS", "InputError", "build_parser", "main"]

#: Presets run by ``flexhdp reproduce``: the static (Figure 6) and flexible (Figure 7) agents.
PAPER_PRESETS = ("paper-sfa", "paper-ffa")
#: Default trials of ``flexhdp reproduce``: the paper's 64 (about 3 min on 2 cores).
REPRODUCE_TRIALS = 64
DEFAULT_OUT = Path("results")


class InputError(Exception):
    """Bad command-line input; reported without a traceback, exit code 2."""


#: Exit code when a file could not be read or written (or the scheduler not reached).
EXIT_FILES = 3


# --------------------------------------------------------------------------------------------
# shared options and helpers
# --------------------------------------------------------------------------------------------
_positive_int = int_at_least(1)
_seed = int_at_least(0)
_jobs = jobs


def _add_config_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a configuration value, e.g. --set agent.alpha_actor=0.2 "
        "--set agent.actor.capacity=500 (dotted keys, TOML values; repeatable; applies to "
        "every agent)",
    )
    p.add_argument(
        "--episodes", type=_positive_int, help="episodes per trial (default: the config's)"
    )
    p.add_argument("--seed", type=_seed, help="root seed (default: the config's)")


def _add_run_options(p: argparse.ArgumentParser, *, default_trials: str) -> None:
    p.add_argument(
        "--trials", type=_positive_int, help=f"trials per agent (default: {default_trials})"
    )
    p.add_argument(
        "--jobs",
        type=_jobs,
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
    p.add_argument(
        "--threshold",
        type=float,
        default=-1000.0,
        help="the report gives the first episode whose median return reaches this (default -1000)",
    )
    p.add_argument(
        "--no-report",
        action="store_true",
        help="only run the trials and write the result files (no figures, no report)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or messages")


def _load(names: Sequence[str], overrides: Sequence[str], episodes: int | None) -> dict[str, Any]:
    """Load and override configurations; every error becomes an :class:`InputError`."""
    from flexhdp.config import apply_overrides, load_config

    configs: dict[str, ExperimentConfig] = {}
    for name in names:
        try:
            cfg = load_config(name)
            extra = [*overrides, f"episodes={episodes}"] if episodes is not None else overrides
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


def _run(
    args: argparse.Namespace,
    configs: dict[str, Any],
    out: Path,
    trials: int,
    seed: int,
) -> int:
    from flexhdp.experiment import StudyMismatchError, run_study
    from flexhdp.plotting import plot_study
    from flexhdp.report import compute_bounds, write_report

    backend = "dask" if args.scheduler else "loky"
    if args.scheduler and importlib.util.find_spec("distributed") is None:
        raise InputError("--scheduler needs dask.distributed: pip install 'flexhdp[dask]'")
    try:
        summary = run_study(
            configs,
            out,
            trials=trials,
            root_seed=seed,
            n_jobs=args.jobs,
            backend=backend,
            scheduler=args.scheduler,
            progress=not args.quiet,
            retry_failed=args.retry_failed,
        )
    except (StudyMismatchError, ValueError, TypeError) as exc:
        _reraise_file_error(exc)
        raise InputError(str(exc)) from exc
    _say(
        args,
        f"{summary.n_run} trial(s) run, {summary.n_reused} reused, in {summary.wall_time:.1f} s",
    )
    if args.no_report:
        return summary.exit_code
    _say(args, "reference returns (do nothing, PD, optimal control) ...")
    compute_bounds(out)
    _say(args, "figures ...")
    plot_study(out)
    _say(args, "report ...")
    report = write_report(out, threshold=args.threshold)
    _print_headline(out, args.threshold)
    print(f"report: {report}")
    if summary.failures:
        print(f"{len(summary.failures)} trial(s) failed:", file=sys.stderr)
        for f in summary.failures:
            print(f"  {f.agent} trial {f.trial}: {f.error_type}: {f.message}", file=sys.stderr)
    return summary.exit_code


def _reraise_file_error(exc: Exception) -> None:
    """A damaged results file is not bad input: let it reach :func:`main` (exit 3)."""
    from flexhdp.results import ResultsFileError

    if isinstance(exc, ResultsFileError):
        raise exc


def _say(args: argparse.Namespace, text: str) -> None:
    if not args.quiet:
        print(text, file=sys.stderr)


def _print_headline(out: Path, threshold: float) -> None:
    from flexhdp.report import format_return, summarize

    for s in summarize(out, threshold=threshold):
        paper = "" if s.paper_final_median is None else f" (paper {s.paper_final_median:.0f})"
        print(
            f"{s.agent}: final-episode median {format_return(s.final_median)} "
            f"[{format_return(s.final_low)}, {format_return(s.final_high)}]{paper} "
            f"over {s.trials} trials"
        )


# --------------------------------------------------------------------------------------------
# sub-commands
# --------------------------------------------------------------------------------------------
def _add_reproduce(sub: Any) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the paper's study: SFA and FFA agents, Figures 6-9, report",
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
        "--out",
        type=Path,
        default=DEFAULT_OUT / "reproduce",
        help="results directory (default: results/reproduce)",
    )
    p.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    configs = _load([args.sfa, args.ffa], args.overrides, args.episodes)
    seed = args.seed if args.seed is not None else next(iter(configs.values())).seed
    return _run(args, configs, args.out, args.trials or REPRODUCE_TRIALS, seed)


def _add_experiment(sub: Any) -> None:
    p = sub.add_parser(
        "experiment",
        help="a study of any preset(s) or TOML file(s)",
        description="Run trials of one or more agents, given as preset names "
        "(paper-sfa, paper-ffa, pendulum) or TOML files, into a results directory; then draw "
        "the figures and write the report.",
    )
    p.add_argument("configs", nargs="+", metavar="CONFIG", help="preset name or TOML file")
    _add_config_options(p)
    _add_run_options(p, default_trials="the config's")
    p.add_argument("--out", type=Path, help="results directory (default: results/<name>)")
    p.set_defaults(func=_cmd_experiment)


def _cmd_experiment(args: argparse.Namespace) -> int:
    configs = _load(args.configs, args.overrides, args.episodes)
    first = next(iter(configs.values()))
    trials = args.trials or max(c.trials for c in configs.values())
    seed = args.seed if args.seed is not None else first.seed
    out = args.out or DEFAULT_OUT / "-".join(configs)
    return _run(args, configs, out, trials, seed)


def _add_train(sub: Any) -> None:
    p = sub.add_parser(
        "train",
        help="one trial; prints the per-episode returns",
        description="Train one agent for one trial (trial 0 of the root seed) and print each "
        "episode's return, steps, phase and memory sizes; the results directory gets the same "
        "files as a study.",
    )
    p.add_argument("config", metavar="CONFIG", help="preset name or TOML file")
    _add_config_options(p)
    p.add_argument("--out", type=Path, help="results directory (default: results/train-<name>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_train)


def _cmd_train(args: argparse.Namespace) -> int:
    from flexhdp import results as _results
    from flexhdp.experiment import StudyMismatchError, run_study

    configs = _load([args.config], args.overrides, args.episodes)
    name, cfg = next(iter(configs.items()))
    out = args.out or DEFAULT_OUT / f"train-{name}"
    seed = args.seed if args.seed is not None else cfg.seed
    try:
        summary = run_study(
            configs, out, trials=1, root_seed=seed, n_jobs=1, progress=not args.quiet
        )
    except (StudyMismatchError, ValueError, TypeError) as exc:
        _reraise_file_error(exc)
        raise InputError(str(exc)) from exc
    if summary.failures:
        f = summary.failures[0]
        print(f"trial failed: {f.error_type}: {f.message}", file=sys.stderr)
        return 1
    rec = _results.read_trial(_results.trial_path(out, name, 0))
    print(
        f"{'episode':>7} {'return':>12} {'steps':>5} {'phase':>5} "
        f"{'actor':>6} {'critic':>6} {'model':>6} {'time_s':>7}"
    )
    for e in range(rec.n_episodes):
        m = rec.memory_sizes
        print(
            f"{e + 1:7d} {rec.returns[e]:12.1f} {rec.steps[e]:5d} {rec.phase[e]:5d} "
            f"{m['actor'][e]:6d} {m['critic'][e]:6d} {m['model'][e]:6d} {rec.wall_time[e]:7.3f}"
        )
    print(f"results: {out}")
    return 0


def _add_plot(sub: Any) -> None:
    p = sub.add_parser(
        "plot",
        help="figures of a results directory",
        description="Draw the learning curves (Figures 6-7), the flight's motion (Figure 8) and "
        "time histories (Figure 9) from the files of a results directory, into its figures/.",
    )
    p.add_argument("results", type=Path, metavar="RESULTS_DIR")
    p.add_argument(
        "--ylim",
        type=float,
        nargs=2,
        metavar=("LOW", "HIGH"),
        default=(-12000.0, 0.0),
        help="y-range of the learning curves (default: the paper's -12000 0)",
    )
    p.add_argument("--auto-ylim", action="store_true", help="fit the y-range to the data")
    p.add_argument(
        "--formats", default="png,pdf", help="comma-separated: png, pdf, svg (default png,pdf)"
    )
    p.set_defaults(func=_cmd_plot)


def _cmd_plot(args: argparse.Namespace) -> int:
    from flexhdp.plotting import plot_study

    _require_results(args.results)
    low, high = args.ylim
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise InputError(
            "--ylim must be LOW HIGH, two finite numbers with LOW < HIGH. "
            f"Got {low:g} {high:g} instead."
        )
    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    bad = [f for f in formats if f not in ("png", "pdf", "svg")]
    if bad or not formats:
        raise InputError(f"--formats must list png, pdf or svg. Got {args.formats!r} instead.")
    ylim = None if args.auto_ylim else tuple(args.ylim)
    for path in plot_study(args.results, ylim=ylim, formats=formats):
        print(path)
    return 0


def _add_report(sub: Any) -> None:
    p = sub.add_parser(
        "report",
        help="report of a results directory",
        description="Write report.md (and summary.json) of a results directory: the headline "
        "numbers per agent next to the paper's, the do-nothing return and the optimal-control "
        "bound (computed once and cached in bounds.json).",
    )
    p.add_argument("results", type=Path, metavar="RESULTS_DIR")
    p.add_argument(
        "--threshold",
        type=float,
        default=-1000.0,
        help="report the first episode at which the median return reaches this (default -1000)",
    )
    p.add_argument(
        "--no-bounds", action="store_true", help="skip the reference returns (no optimisation)"
    )
    p.set_defaults(func=_cmd_report)


def _cmd_report(args: argparse.Namespace) -> int:
    from flexhdp.report import write_report

    _require_results(args.results)
    path = write_report(args.results, threshold=args.threshold, bounds=not args.no_bounds)
    _print_headline(args.results, args.threshold)
    print(f"report: {path}")
    return 0


def _require_results(path: Path) -> None:
    from flexhdp import results as _results

    for name in (_results.CONFIG, _results.CURVES):
        if not (path / name).is_file():
            raise InputError(f"'{path}' is not a results directory: {name} is missing.")


#: Exit code of ``flexhdp compare`` when the directories differ.
EXIT_DIFFER = 4


def _add_compare(sub: Any) -> None:
    from flexhdp import comparison

    p = sub.add_parser(
        "compare",
        help="whether two results directories agree, agent by agent",
        description="Compare the learning curves of two results directories (e.g. the "
        "committed study and a rerun), per agent present in both: the final-episode return "
        "and the mean of the last 10 episodes of each trial, by a two-sided Mann-Whitney U "
        "test, Holm-corrected over all agents and both metrics, with bootstrap intervals of "
        "the medians and of their difference; whether the returns are bit-identical; and the "
        "recorded machine and package differences of the two manifests.",
        epilog="Exit codes: 0 all agents agree, 4 some agent differs, 2 bad input (not a "
        "results directory, no common agent, too few trials).",
    )
    p.add_argument("dir_a", type=Path, metavar="DIR_A", help="a results directory")
    p.add_argument("dir_b", type=Path, metavar="DIR_B", help="another results directory")
    p.add_argument(
        "--alpha",
        type=float_between(0.0, 1.0),
        default=comparison.DEFAULT_ALPHA,
        help="family-wise level of the verdict, over all agents and metrics (Holm); default "
        f"{comparison.DEFAULT_ALPHA:g}",
    )
    p.add_argument(
        "--confidence",
        type=float_between(0.0, 1.0),
        default=comparison.DEFAULT_CONFIDENCE,
        help=f"level of the bootstrap intervals (default {comparison.DEFAULT_CONFIDENCE:g})",
    )
    p.add_argument(
        "--resamples",
        type=int_at_least(100),
        default=comparison.DEFAULT_RESAMPLES,
        help=f"bootstrap resamples per interval (default {comparison.DEFAULT_RESAMPLES})",
    )
    p.add_argument("--seed", type=_seed, default=0, help="seed of the bootstrap (default 0)")
    p.add_argument("--json", type=Path, metavar="PATH", help="also write the comparison as JSON")
    p.set_defaults(func=_cmd_compare)


def _cmd_compare(args: argparse.Namespace) -> int:
    from flexhdp import comparison
    from flexhdp import results as _results

    for path in (args.dir_a, args.dir_b):
        _require_results(path)
    try:
        result = comparison.compare_directories(
            args.dir_a,
            args.dir_b,
            alpha=args.alpha,
            confidence=args.confidence,
            n_resamples=args.resamples,
            seed=args.seed,
        )
    except comparison.ComparisonError as exc:
        raise InputError(str(exc)) from exc
    print(comparison.format_comparison(result))
    if args.json is not None:
        _results.write_json(args.json, result.to_dict())  # an OSError exits 3, as elsewhere
        print(f"json: {args.json}")
    return 0 if result.verdict == "agree" else EXIT_DIFFER


def _add_tune(sub: Any) -> None:
    from flexhdp.tuning import command

    p = sub.add_parser(
        "tune",
        help="Bayesian optimisation of the learning parameters (GP + expected improvement)",
        description=command.DESCRIPTION,
    )
    command.add_arguments(p)
    p.set_defaults(func=command.run)


#: The sub-commands in help order; each adds its parser to the subparsers object.
COMMANDS: list[Callable[[Any], None]] = [
    _add_reproduce,
    _add_experiment,
    _add_train,
    _add_plot,
    _add_report,
    _add_compare,
    _add_tune,
]


# --------------------------------------------------------------------------------------------
# entry point
# --------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The ``flexhdp`` argument parser with every sub-command of :data:`COMMANDS`."""
    from flexhdp import __version__

    parser = argparse.ArgumentParser(
        prog="flexhdp",
        description="Flexible model-based RL (Helmer et al., AIAA 2018): reproduce the paper's "
        "quadrotor study, run and tune experiments, plot and report results.",
        epilog="Exit codes: 0 ok, 1 some trials failed, 2 bad input (nothing written), 3 a "
        "file could not be read or written.",
    )
    parser.add_argument("--version", action="version", version=f"flexhdp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``flexhdp`` command line; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    from flexhdp.results import DamagedFileWarning, ResultsFileError

    prefix = f"flexhdp {args.command}"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", DamagedFileWarning)
            warnings.showwarning = _show_warning(prefix, warnings.showwarning)
            return int(args.func(args))
    except InputError as exc:
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return 2
    except ResultsFileError as exc:
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return EXIT_FILES
    except OSError as exc:
        print(f"{prefix}: error: {_os_error_message(exc)}", file=sys.stderr)
        return EXIT_FILES
    except KeyboardInterrupt:
        print(
            f"flexhdp {args.command}: interrupted; finished trials are kept, run the same "
            "command again to resume.",
            file=sys.stderr,
        )
        return 130


def _os_error_message(exc: OSError) -> str:
    """``cannot read or write 'path': reason`` (the message itself when it names no file)."""
    if exc.filename is None:
        return str(exc)
    names = f"'{exc.filename}'" + (f" and '{exc.filename2}'" if exc.filename2 else "")
    return f"cannot read or write {names}: {exc.strerror or exc}."


def _show_warning(prefix: str, default: Callable[..., None]) -> Callable[..., None]:
    """A ``warnings.showwarning`` that prints flexhdp's own warnings as ``prefix: warning: ...``."""

    def show(message: Any, category: type[Warning], *args: Any, **kwargs: Any) -> None:
        if category.__module__.startswith("flexhdp"):
            print(f"{prefix}: warning: {message}", file=sys.stderr)
        else:
            default(message, category, *args, **kwargs)

    return show


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
