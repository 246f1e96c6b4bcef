"""The ``flexhdp`` command line: reproduce the paper's study, run experiments, plot, report, tune.

Sub-commands (``flexhdp <command> --help`` for each)::

    flexhdp reproduce     both paper presets (Helmer et al. 2018, Section VI), figures, report
    flexhdp experiment    any preset(s) or TOML file(s), with --set key=value overrides
    flexhdp train         one trial (or --from a saved agent); prints the per-episode returns
    flexhdp fly           fly a saved agent or SB3 model greedily, against PD and the optimum
    flexhdp plot          the figures of a results directory
    flexhdp report        the report of a results directory
    flexhdp compare       whether two results directories agree, agent by agent (statistics)
    flexhdp tune          Bayesian optimisation of the learning parameters (flexhdp.tuning)

Exit codes: 0 success; 1 some trials failed (the others finished and were written); 2 bad
input (unknown preset or key, wrong value type, a results directory holding another study):
nothing was written; 3 a file could not be read or written (a read-only or full disk, ``--out``
under a regular file, a damaged results file such as a truncated ``curves.csv`` or
``config.toml``) or the dask scheduler could not be reached: trials finished before are kept;
4 (``compare`` only) the two results directories differ at the chosen level.

Each sub-command is one ``add_<name>(subparsers)`` function that declares its parser and sets
``func`` to the function that runs it: those that run trials are in :mod:`flexhdp.cli.study`,
those that read a results directory in :mod:`flexhdp.cli.results`. :data:`COMMANDS` lists them
in help order.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from flexhdp._version import __version__
from flexhdp.cli.commands import COMMANDS
from flexhdp.errors import EXIT_FILES, EXIT_INPUT, InputError

__all__ = ["COMMANDS", "InputError", "build_parser", "main"]


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``flexhdp`` argument parser with every sub-command of :data:`COMMANDS`.

    With ``command``, only that sub-command's module is imported and its full parser built; the
    others are listed by name and help alone (what ``flexhdp --help`` shows), so that a command
    never waits for the imports of another.
    """
    parser = argparse.ArgumentParser(
        prog="flexhdp",
        description="Flexible model-based RL (Helmer et al., AIAA 2018): reproduce the paper's "
        "quadrotor study, run and tune experiments, keep and fly trained agents, plot and "
        "report results.",
        epilog="Exit codes: 0 ok, 1 some trials failed, 2 bad input (nothing written), 3 a "
        "file could not be read or written.",
    )
    parser.add_argument("--version", action="version", version=f"flexhdp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for c in COMMANDS:
        if command is None or c.name == command:
            c.add(sub)
        else:
            sub.add_parser(c.name, help=c.help)
    return parser


def _command(argv: Sequence[str]) -> str | None:
    """The sub-command ``argv`` names (its first argument that is one), or None."""
    names = {c.name for c in COMMANDS}
    return next((a for a in argv if a in names), None)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``flexhdp`` command line; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    selected = _command(argv)
    # "" when no command is named: every command as a stub, for --help, --version or the error
    parser = build_parser(selected if selected is not None else "")
    args = parser.parse_args(argv)
    prefix = f"flexhdp {args.command}"
    from flexhdp.results import DamagedFileWarning, ResultsFileError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", DamagedFileWarning)
            warnings.showwarning = _show_warning(prefix, warnings.showwarning)
            return int(args.func(args))
    except InputError as exc:
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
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
