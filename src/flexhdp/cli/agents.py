"""The command line's saved agents: ``train --save`` and ``--from``, ``experiment --save-agents``.

A study's trials keep their final agents through :class:`flexhdp.agents.saving.SavingTrial`;
this module reports where they are and how large, copies one to ``--save``, and continues a
saved agent (``train --from``), refusing a configuration that contradicts the saved one with
the keys that differ.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.errors import InputError
from flexhdp.results.trial_result import TrialResult

__all__ = ["continue_from", "kept_agents", "print_curve", "report_agent"]


def print_curve(result: TrialResult, first: int = 1) -> None:
    """One line per episode of ``result``: return, steps, phase, memory sizes and seconds."""
    print(
        f"{'episode':>7} {'return':>12} {'steps':>5} {'phase':>5} "
        f"{'actor':>6} {'critic':>6} {'model':>6} {'time_s':>7}"
    )
    names = ("actor", "critic", "model")
    sizes_of, phase = result.memory_sizes, result.phase
    for e in range(result.n_episodes):
        # a baseline has no memories and no phases: its cells stay empty
        sizes = " ".join(f"{sizes_of[n][e]:6d}" if n in sizes_of else " " * 6 for n in names)
        phase_cell = " " * 5 if phase is None else f"{phase[e]:5d}"
        print(
            f"{first + e:7d} {result.returns[e]:12.1f} {result.steps[e]:5d} {phase_cell} "
            f"{sizes} {result.wall_time[e]:7.3f}"
        )


def _size(n_bytes: int) -> str:
    return f"{n_bytes / 1e6:.2f} MB" if n_bytes >= 1e5 else f"{n_bytes / 1e3:.1f} kB"


def kept_agents(out: Path) -> str:
    """``"N agent(s) kept in out/agents: X MB (Y per agent)"``."""
    from flexhdp.agents.saving import AGENTS_DIR

    files = [f for f in (out / AGENTS_DIR).rglob("trial-*") if f.is_file()]
    total = sum(f.stat().st_size for f in files)
    each = _size(total // len(files)) if files else "-"
    return f"{len(files)} agent(s) kept in {out / AGENTS_DIR}: {_size(total)} ({each} per agent)"


def report_agent(out: Path, name: str, baseline: bool, save: Path | None) -> None:
    """Print the path of the trial's saved agent and copy it to ``save``."""
    from flexhdp.agents.saving import agent_path

    path = agent_path(out, name, 0, baseline=baseline)
    if not path.exists():
        print(
            f"no saved agent in {path.parent}: the trial was run before agents were kept; "
            "train it again in a new --out to keep it",
            file=sys.stderr,
        )
        return
    print(f"agent: {path} ({_size(path.stat().st_size)})")
    if save is not None:
        save.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, save)
        print(f"saved: {save}")


def _check_agrees(args: argparse.Namespace, saved: Any) -> None:
    """Refuse a CONFIG or ``--set`` that contradicts the saved configuration."""
    from flexhdp.agents.differences import config_differences
    from flexhdp.config import apply_overrides, load_config

    if args.config is None and not args.overrides:
        return
    try:
        given = load_config(args.config) if args.config is not None else saved
        given = apply_overrides(given, args.overrides)
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from exc
    differences = config_differences(saved, given)
    if differences:
        shown = "; ".join(f"{k}: saved {a!r}, given {b!r}" for k, a, b in differences)
        raise InputError(
            f"--from {args.from_path}: the configuration contradicts the saved agent's in "
            f"{len(differences)} key(s): {shown}. Leave CONFIG and --set out to continue with "
            "the saved configuration."
        )


def continue_from(args: argparse.Namespace) -> int:
    """``flexhdp train --from PATH``: load, check, learn on, print the curve, save."""
    from flexhdp.agents.checkpoint import read_header
    from flexhdp.agents.learner import MLAC
    from flexhdp.config import config_from_dict

    header, _ = read_header(args.from_path)  # a damaged or foreign file: exit 3
    saved = config_from_dict(header["config"])
    _check_agrees(args, saved)
    from flexhdp.results import ResultsFileError

    try:
        agent = MLAC.load(args.from_path)
    except ResultsFileError:
        raise  # a damaged file: exit 3
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from exc
    first = agent.episodes_done + 1
    try:
        result = agent.learn(args.episodes)
        print_curve(result, first=first)
        out = args.save
        if out is None:
            folder = args.out or Path("results") / f"train-{saved.name}"
            out = folder / "agents" / saved.name / f"continued-{agent.episodes_done:04d}.npz"
        agent.save(out)
    finally:
        agent.close()
    greedy = result.greedy_returns[np.isfinite(result.greedy_returns)]
    if greedy.size:
        print(f"greedy return after episode {agent.episodes_done}: {greedy[-1]:.1f}")
    print(f"agent: {out} (episodes {first}-{agent.episodes_done} continued from {args.from_path})")
    return 0
