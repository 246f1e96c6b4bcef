"""``flexhdp fly``: fly a saved agent greedily and print how it did, start by start.

The agent is a saved MLAC agent (``.npz``, from ``train``, ``--save-agents`` or
``MLAC.save``) or a baseline's Stable-Baselines3 model (``.zip``); both fly the same starts
(:mod:`flexhdp.flying`). The starts are s0 (default), ``--starts N`` drawn from a stated
distribution (the ``[evaluation]`` table's, :func:`flexhdp.held_out.held_out_starts`: around
s0 with the env's ``start_std`` unless ``--spread`` says otherwise, from ``--start-seed``), or
``--state`` one given state. The table has each flight's return, steps, whether it left the
bounds, and its ratio to the PD law's and the open-loop optimum's return from the same start.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.argtypes import int_at_least
from flexhdp.cli.commands import help_of
from flexhdp.errors import InputError

__all__ = ["DESCRIPTION", "add_fly"]

DESCRIPTION = (
    "Fly a saved agent greedily (learning and exploration off): a saved MLAC agent (.npz) or a "
    "baseline's Stable-Baselines3 model (.zip), from s0, from --starts N drawn from a stated "
    "distribution, or from --state. Prints each flight's return, steps, whether it left the "
    "bounds, and its ratio to the PD law's and the open-loop optimum's return from the same "
    "start (a ratio of 2 costs twice as much); --video records the flights (.gif, or .mp4 "
    "with the [render] extra)."
)


def add_fly(sub: Any) -> None:
    """Add ``flexhdp fly``."""
    p = sub.add_parser("fly", help=help_of("fly"), description=DESCRIPTION)
    p.add_argument("path", type=Path, metavar="PATH", help="saved agent (.npz) or SB3 model (.zip)")
    p.add_argument(
        "--config",
        metavar="CONFIG",
        help="the configuration of an SB3 model saved by SB3 itself (flexhdp's keep theirs)",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--starts", type=int_at_least(1), metavar="N", help="fly from N starts drawn around s0"
    )
    where.add_argument(
        "--state", metavar="V,V,...", help="fly from this state (one value per state variable)"
    )
    p.add_argument(
        "--distribution",
        choices=("normal", "uniform"),
        default="normal",
        help="of --starts: s0 + spread * N(0, 1), or s0 + spread * U(-1, 1) (default normal)",
    )
    p.add_argument(
        "--spread",
        metavar="V,V,...",
        help="of --starts: one spread per state (default: the env's start_std; for the 2D "
        "quadrotor 0.5, 0.5, 0.2, 0.2, 0.05, 0.1)",
    )
    p.add_argument(
        "--start-seed", type=int_at_least(0), default=0, help="seed of --starts (default 0)"
    )
    p.add_argument(
        "--no-optimum",
        action="store_true",
        help="leave out the open-loop optimum (about 2 s per start on the 2D quadrotor)",
    )
    p.add_argument("--video", type=Path, metavar="FILE", help="record the flights (.gif or .mp4)")
    p.set_defaults(func=_cmd_fly)


def _values(text: str, n: int, option: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError as exc:
        raise InputError(f"{option} takes {n} comma-separated numbers. Got {text!r}.") from exc
    if len(values) != n:
        raise InputError(
            f"{option} takes {n} comma-separated numbers (one per state). Got {text!r}."
        )
    return values


def _starts(args: argparse.Namespace, pilot: Any) -> tuple[np.ndarray, str]:
    """The starts and how they were chosen, in words."""
    from flexhdp.config import EvaluationConfig
    from flexhdp.held_out import held_out_starts, start_distribution

    env = pilot.env
    names = tuple(env.unwrapped.state_names)
    if args.state is not None:
        state = np.array(_values(args.state, len(names), "--state"))
        return state[None, :], "the given state " + _state_text(names, state)
    if args.starts is None:
        s0 = np.asarray(env.unwrapped.initial_state, dtype=np.float64)
        return s0[None, :], "s0 " + _state_text(names, s0)
    spread = None if args.spread is None else _values(args.spread, len(names), "--spread")
    try:
        table = EvaluationConfig(
            starts=args.starts, distribution=args.distribution, spread=spread, seed=args.start_seed
        )
        dist = start_distribution(env, table)
        starts = held_out_starts(env, table)
    except ValueError as exc:
        raise InputError(str(exc)) from exc
    law = "N(0, 1)" if args.distribution == "normal" else "U(-1, 1)"
    text = (
        f"{args.starts} starts s0 + spread * {law} (seed {args.start_seed}; out-of-bounds draws "
        f"redrawn), s0 {_state_text(names, dist.center)}, spread {_state_text(names, dist.spread)}"
    )
    return starts, text


def _state_text(names: tuple[str, ...], values: np.ndarray) -> str:
    return "(" + ", ".join(f"{n} = {v:g}" for n, v in zip(names, values, strict=True)) + ")"


def _cmd_fly(args: argparse.Namespace) -> int:
    from flexhdp.flying import fly, load_pilot, references, write_video

    config = None
    if args.config is not None:
        from flexhdp.config import load_config

        try:
            config = load_config(args.config)
        except (ValueError, TypeError) as exc:
            raise InputError(str(exc)) from exc
    from flexhdp.results import ResultsFileError

    try:
        pilot = load_pilot(args.path, config)
    except ResultsFileError:
        raise  # a damaged or foreign file: exit 3
    except (ValueError, TypeError, ImportError) as exc:
        raise InputError(str(exc)) from exc
    try:
        starts, how = _starts(args, pilot)
        flights = fly(pilot, starts, record_states=args.video is not None)
        refs = references(pilot, starts, optimal=not args.no_optimum)
        _print_table(pilot, how, flights, refs)
        if args.video is not None:
            try:
                print(f"video: {write_video(args.video, flights, pilot)}")
            except (ValueError, ImportError) as exc:
                raise InputError(str(exc)) from exc
    finally:
        pilot.close()
    return 0


def _print_table(pilot: Any, how: str, flights: Any, refs: Any) -> None:
    from flexhdp.flying import ratios

    pd = ratios(flights.returns, None if refs is None else refs.pd)
    opt = ratios(flights.returns, None if refs is None else refs.optimal)
    print(f"{pilot.label}, greedy, from {how}")
    head = f"{'start':>5} {'return':>10} {'steps':>5} {'out of bounds':>13}"
    print(f"{head} {'x PD':>7} {'x optimum':>9}")
    for i in range(flights.returns.shape[0]):
        print(
            f"{i + 1:5d} {flights.returns[i]:10.1f} {flights.steps[i]:5d} "
            f"{'yes' if flights.out_of_bounds[i] else 'no':>13} {_ratio(pd[i]):>7} "
            f"{_ratio(opt[i]):>9}"
        )
    if flights.returns.shape[0] > 1:
        print(
            f"{'mean':>5} {flights.mean:10.1f} {'':5} {flights.out_of_bounds_share:12.0%} "
            f"{_ratio(float(np.nanmedian(pd)) if np.isfinite(pd).any() else np.nan):>7} "
            f"{_ratio(float(np.nanmedian(opt)) if np.isfinite(opt).any() else np.nan):>9}"
        )
        print(
            "(x PD, x optimum: the return over the reference's from the same start, 2 = "
            "twice the cost; on the mean line the median over the starts)"
        )
    if refs is None:
        print(
            "(no references: PD and the optimum are known for flexhdp's own envs)", file=sys.stderr
        )


def _ratio(value: float) -> str:
    return "-" if not np.isfinite(value) else f"{value:.2f}"
