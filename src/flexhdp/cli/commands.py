"""The sub-commands of ``flexhdp``: each one's name, one-line help and the function adding it.

Kept apart from the commands' modules, which import what their command runs (the study
runner, the tuner, the plotting), so that ``flexhdp --help`` lists every command without
importing any of them, and ``flexhdp <command>`` imports only its own (:func:`flexhdp.cli.
build_parser`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["COMMANDS", "Command", "help_of"]


@dataclass(frozen=True)
class Command:
    """A sub-command: ``adder`` is ``"module:function"``, the ``add_<name>(subparsers)`` that
    declares its parser (with ``help=help_of(name)``) and sets ``func``."""

    name: str
    help: str
    adder: str

    def add(self, sub: Any) -> None:
        """Import the command's module and add its full parser to ``sub``."""
        module, _, function = self.adder.partition(":")
        add: Callable[[Any], None] = getattr(importlib.import_module(module), function)
        add(sub)


#: The sub-commands in help order.
COMMANDS: tuple[Command, ...] = (
    Command(
        "reproduce",
        "the paper's study: SFA and FFA agents, Figures 6-9, report",
        "flexhdp.cli.study:add_reproduce",
    ),
    Command(
        "experiment", "a study of any preset(s) or TOML file(s)", "flexhdp.cli.study:add_experiment"
    ),
    Command(
        "train",
        "one trial, or more episodes of a saved agent (--from); prints the per-episode returns",
        "flexhdp.cli.study:add_train",
    ),
    Command("fly", "fly a saved agent or SB3 model greedily", "flexhdp.cli.fly:add_fly"),
    Command("plot", "figures of a results directory", "flexhdp.cli.results:add_plot"),
    Command("report", "report of a results directory", "flexhdp.cli.results:add_report"),
    Command(
        "compare",
        "whether two results directories agree, agent by agent",
        "flexhdp.cli.results:add_compare",
    ),
    Command(
        "tune",
        "Bayesian optimisation of the learning parameters (GP + expected improvement)",
        "flexhdp.cli.tune:add_tune",
    ),
)


def help_of(name: str) -> str:
    """The one-line help of the sub-command ``name``."""
    return next(c.help for c in COMMANDS if c.name == name)
