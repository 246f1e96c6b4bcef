"""Whether two results directories hold the same returns to the last bit, at any size.

The statistical test of :func:`~flexhdp.comparison.compare_directories` needs enough trials to
reach its corrected level; a rerun of two trials on the same machine and seeds is still
either bit-identical or not, and that is exactly what a user checking a reproduction wants to
know. :func:`compare_bits` answers it for every agent present in both directories, whatever
their trial counts: the training returns and the greedy returns of every common trial,
compared by their IEEE-754 bit patterns.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexhdp.comparison.statistics import identical_trials
from flexhdp.results import CURVES, read_curves

__all__ = ["BitIdentity", "compare_bits", "format_bits"]


@dataclass(frozen=True)
class BitIdentity:
    """One agent present in both directories, compared bit for bit.

    Attributes
    ----------
    agent : str
    trials_a, trials_b : int
        Trials of the agent in each directory.
    common_trials : int
        Trials (by index) present in both.
    identical_trials : int
        Of these, the trials whose training and greedy returns are bit-identical.
    """

    agent: str
    trials_a: int
    trials_b: int
    common_trials: int
    identical_trials: int

    @property
    def identical(self) -> bool:
        """Every trial is in both directories, with the same returns to the last bit."""
        return self.trials_a == self.trials_b == self.common_trials == self.identical_trials


def compare_bits(
    dir_a: str | os.PathLike[str], dir_b: str | os.PathLike[str]
) -> tuple[list[BitIdentity], list[str], list[str]]:
    """Bit-identity of every agent of both directories' ``curves.csv``.

    Returns
    -------
    agents : list of BitIdentity
        One per agent present in both, in the order of ``dir_a``.
    only_a, only_b : list of str
        Agents found in one directory only.
    """
    curves_a = read_curves(Path(dir_a) / CURVES)
    curves_b = read_curves(Path(dir_b) / CURVES)
    out = []
    for agent in (a for a in curves_a.agents if a in curves_b.agents):
        ta, tb = curves_a.trials(agent), curves_b.trials(agent)
        n_common, n_same = identical_trials(
            ta,
            _both(curves_a.matrix(agent), curves_a.matrix(agent, "greedy_return")),
            tb,
            _both(curves_b.matrix(agent), curves_b.matrix(agent, "greedy_return")),
        )
        out.append(BitIdentity(agent, int(ta.size), int(tb.size), n_common, n_same))
    only_a = [a for a in curves_a.agents if a not in curves_b.agents]
    only_b = [b for b in curves_b.agents if b not in curves_a.agents]
    return out, only_a, only_b


def _both(returns: np.ndarray, greedy: np.ndarray) -> np.ndarray:
    """Training and greedy returns side by side; a greedy return not measured is NaN on both
    sides of an identical pair (the same bits)."""
    return np.concatenate([returns, np.where(np.isnan(greedy), np.nan, greedy)], axis=1)


def format_bits(agents: list[BitIdentity]) -> list[str]:
    """One line per agent: ``<agent>: IDENTICAL`` or what differs."""
    lines = []
    for b in agents:
        if b.identical:
            lines.append(f"{b.agent}: IDENTICAL (all {b.common_trials} trials, every return)")
            continue
        note = f"{b.identical_trials} of {b.common_trials} common trials identical"
        if not b.trials_a == b.trials_b == b.common_trials:
            note += f"; A has {b.trials_a} trials, B {b.trials_b}"
        lines.append(f"{b.agent}: NOT IDENTICAL ({note})")
    return lines
