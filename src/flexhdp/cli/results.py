"""The sub-commands that read a results directory: ``plot``, ``report`` and ``compare``.

Each works on the files a study wrote (:mod:`flexhdp.results`) and never runs training; a
directory without ``config.toml`` and ``curves.csv`` is refused as bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from flexhdp import comparison
from flexhdp import results as _results
from flexhdp.argtypes import float_between, int_at_least
from flexhdp.cli.commands import help_of
from flexhdp.errors import EXIT_DIFFER, InputError
from flexhdp.experiment import assemble_study, check_run, check_study_files
from flexhdp.paper import PAPER_YLIM

__all__ = ["add_compare", "add_plot", "add_report", "print_headline", "require_results"]


def require_results(path: Path, names: tuple[str, ...] | None = None) -> None:
    """Refuse a directory that lacks one of the study files ``names`` (an :class:`InputError`;
    default: ``config.toml`` and ``curves.csv``)."""
    for name in names or (_results.CONFIG, _results.CURVES):
        file = _results.curves_file(path / name) if name == _results.CURVES else path / name
        if not file.is_file():
            hint = ""
            if name == _results.CURVES and (path / _results.TRIALS_DIR).is_dir():
                hint = (
                    f" It holds {_results.TRIALS_DIR}/ of a study still running or interrupted: "
                    "`flexhdp report --assemble` reports the trials finished so far."
                )
            raise InputError(f"'{path}' is not a results directory: {name} is missing.{hint}")


def print_headline(out: Path, thresholds: tuple[float, ...] | None = None) -> None:
    """Print each agent's final-episode median and interval, next to the paper's."""
    # Deferred: flexhdp.report imports scipy.optimize and the compiled plants (about 2 s),
    # which `flexhdp --help` and the commands that report nothing do not need.
    from flexhdp.report import format_return, summarize

    for s in summarize(out, thresholds=thresholds):
        paper = "" if s.paper_final_median is None else f" (paper {s.paper_final_median:.0f})"
        print(
            f"{s.agent}: final-episode median {format_return(s.final_median)} "
            f"[{format_return(s.final_low)}, {format_return(s.final_high)}]{paper} "
            f"over {s.trials} trials"
        )


def add_threshold(p: argparse.ArgumentParser) -> None:
    """The repeatable ``--threshold`` option of the commands that write a report."""
    p.add_argument(
        "--threshold",
        type=float,
        action="append",
        metavar="RETURN",
        help="the report gives the first episode at which the median return reaches this; "
        "repeatable (default: -1000 and -300)",
    )


def thresholds_of(args: argparse.Namespace) -> tuple[float, ...] | None:
    """The thresholds given, or None for the report's defaults (``DEFAULT_THRESHOLDS``)."""
    return tuple(args.threshold) if args.threshold else None


@contextlib.contextmanager
def _locked(path: Path, command: str) -> Iterator[None]:
    """The results directory's lock, refused as bad input while another run holds it."""
    if not path.is_dir():
        yield  # require_results names what is wrong
        return
    try:
        with _results.directory_lock(path, f"flexhdp {command}"):
            yield
    except _results.DirectoryLockedError as exc:
        raise InputError(str(exc)) from exc


def add_plot(sub: Any) -> None:
    """Add ``flexhdp plot``."""
    p = sub.add_parser(
        "plot",
        help=help_of("plot"),
        description="Draw the learning curves (Figures 6-7), the flight's motion (Figure 8) and "
        "time histories (Figure 9), and an animation (GIF) of each agent's flight, from the "
        "files of a results directory, into its figures/.",
    )
    p.add_argument("results", type=Path, metavar="RESULTS_DIR")
    p.add_argument(
        "--ylim",
        type=float,
        nargs=2,
        metavar=("LOW", "HIGH"),
        default=PAPER_YLIM,
        help="y-range of the learning curves (default: the paper's {:g} {:g})".format(*PAPER_YLIM),
    )
    p.add_argument("--auto-ylim", action="store_true", help="fit the y-range to the data")
    p.add_argument(
        "--formats", default="png,pdf", help="comma-separated: png, pdf, svg (default png,pdf)"
    )
    p.add_argument(
        "--no-animations", action="store_true", help="skip the flights' GIFs (flight_AGENT.gif)"
    )
    p.set_defaults(func=_cmd_plot)


def _cmd_plot(args: argparse.Namespace) -> int:
    # Deferred: matplotlib takes about 0.5 s to import.
    from flexhdp.plotting import plot_study

    require_results(args.results)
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
    with _locked(args.results, "plot"):
        check_study_files(args.results)
        paths = plot_study(
            args.results, ylim=ylim, formats=formats, animations=not args.no_animations
        )
    for path in paths:
        print(path)
    return 0


def add_report(sub: Any) -> None:
    """Add ``flexhdp report``."""
    p = sub.add_parser(
        "report",
        help=help_of("report"),
        description="Write report.md (and summary.json) of a results directory: the headline "
        "numbers per agent next to the paper's, the do-nothing return and the optimal-control "
        "bound (computed once and cached in bounds.json).",
    )
    p.add_argument("results", type=Path, metavar="RESULTS_DIR")
    add_threshold(p)
    p.add_argument(
        "--no-bounds", action="store_true", help="skip the reference returns (no optimisation)"
    )
    p.add_argument(
        "--assemble",
        action="store_true",
        help="first rebuild curves.csv, the flights and manifest.json from the trial files "
        "finished so far: the report of an interrupted study (or of a copy of a running one; "
        "the running study's own directory is refused), which says how many trials it lacks "
        "(the study's own command, run again, adds the rest)",
    )
    p.set_defaults(func=_cmd_report)


def _cmd_report(args: argparse.Namespace) -> int:
    # Deferred: flexhdp.report imports scipy.optimize and the compiled plants (about 2 s).
    from flexhdp.report import write_report

    thresholds = thresholds_of(args)
    try:
        check_run(thresholds=thresholds, owner="flexhdp report")
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from exc
    require_results(args.results, (_results.CONFIG,) if args.assemble else None)
    with _locked(args.results, "report"):
        if args.assemble:
            assemble_study(args.results)
        require_results(args.results)
        check_study_files(args.results)
        path = write_report(args.results, thresholds=thresholds, bounds=not args.no_bounds)
        print_headline(args.results, thresholds)
    print(f"report: {path}")
    return 0


def add_compare(sub: Any) -> None:
    """Add ``flexhdp compare``."""
    p = sub.add_parser(
        "compare",
        help=help_of("compare"),
        description="Compare the learning curves of two results directories (e.g. the "
        "committed study and a rerun), per agent present in both: the final-episode return, "
        "the mean of the last 10 episodes and, where both measured it, the greedy return "
        "after the final episode of each trial, by a two-sided Mann-Whitney U test, "
        "Holm-corrected over all agents and metrics, with bootstrap intervals of the medians "
        "and of their difference; whether the returns are bit-identical (at any number of "
        "trials, also when there are too few for the test); and the "
        "recorded machine and package differences of the two manifests.",
        epilog="Exit codes: 0 all agents agree (or, with too few trials for the test or with "
        "--bits, are bit-identical), 4 some agent differs (is not bit-identical), 2 bad input "
        "(not a results directory, no common agent), 3 a damaged results file (such as a "
        "curves.csv that lacks trials the manifest counts).",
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
    p.add_argument(
        "--seed", type=int_at_least(0), default=0, help="seed of the bootstrap (default 0)"
    )
    p.add_argument("--json", type=Path, metavar="PATH", help="also write the comparison as JSON")
    p.add_argument(
        "--bits",
        action="store_true",
        help="only check whether the returns are bit-identical, at any number of trials "
        "(exit 0 identical, 4 not); without it a study with too few trials for the test gets "
        "this check alone",
    )
    p.set_defaults(func=_cmd_compare)


def _cmd_compare(args: argparse.Namespace) -> int:
    for path in (args.dir_a, args.dir_b):
        require_results(path)
        check_study_files(path)  # a curves.csv cut at a row boundary is a damaged file too
    if args.dir_a.resolve() == args.dir_b.resolve():
        print(
            f"flexhdp compare: warning: '{args.dir_a}' and '{args.dir_b}' are the same "
            "directory; they agree (and are bit-identical) by construction.",
            file=sys.stderr,
        )
    if args.bits:
        return _compare_bits(args, None)
    try:
        result = comparison.compare_directories(
            args.dir_a,
            args.dir_b,
            alpha=args.alpha,
            confidence=args.confidence,
            n_resamples=args.resamples,
            seed=args.seed,
        )
    except comparison.TooFewTrialsError as exc:
        return _compare_bits(args, str(exc))
    except comparison.ComparisonError as exc:
        raise InputError(str(exc)) from exc
    print(comparison.format_comparison(result))
    if args.json is not None:
        _results.write_json(args.json, result.to_dict())  # an OSError exits 3, as elsewhere
        print(f"json: {args.json}")
    return 0 if result.verdict == "agree" else EXIT_DIFFER


def _compare_bits(args: argparse.Namespace, why: str | None) -> int:
    """The bit-identity check alone: exit 0 when every common agent is identical, else 4."""
    agents, only_a, only_b = comparison.compare_bits(args.dir_a, args.dir_b)
    if not agents:
        raise InputError(
            f"'{args.dir_a}' and '{args.dir_b}' have no agent in common: nothing to compare."
        )
    print(f"A: {args.dir_a}")
    print(f"B: {args.dir_b}")
    if why is not None:
        print(f"No statistical test: {why}")
    print("Bit identity of the training and greedy returns of every trial:")
    for line in comparison.format_bits(agents):
        print(f"  {line}")
    for side, names in (("A", only_a), ("B", only_b)):
        if names:
            print(f"  only in {side} (not compared): {', '.join(names)}")
    same = all(b.identical for b in agents)
    if args.json is not None:
        _results.write_json(
            args.json,
            {
                "dir_a": str(args.dir_a),
                "dir_b": str(args.dir_b),
                "test": None,
                "reason": why,
                "verdict": "identical" if same else "not identical",
                "agents": {b.agent: {**vars(b), "identical": b.identical} for b in agents},
            },
        )
        print(f"json: {args.json}")
    return 0 if same else EXIT_DIFFER
