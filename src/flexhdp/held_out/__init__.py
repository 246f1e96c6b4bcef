"""Held-out evaluation: the greedy policy judged on starts it did not train from.

* :mod:`~flexhdp.held_out.starts`: :func:`held_out_starts`, the M starts of an ``[evaluation]``
  table (:class:`flexhdp.config.EvaluationConfig`), drawn once from its own seed;
* :mod:`~flexhdp.held_out.flights`: :func:`fly_from_starts`, a policy's greedy flights from
  given starts, and their record :class:`StartFlights` (per-start return, steps, out of
  bounds; the held-out mean, the worst start and the share out of bounds);
* :mod:`~flexhdp.held_out.log`: :class:`HeldOutLog`, a trial's held-out curves (what the
  training loop and the baselines' callback record after each evaluated episode).

The references from the same starts (do nothing, PD, the optimum per start) are
:func:`flexhdp.reference.start_references`.
"""

from __future__ import annotations

from flexhdp.held_out.flights import StartFlights, fly_from_starts
from flexhdp.held_out.log import HeldOutLog
from flexhdp.held_out.starts import (
    MAX_REDRAWS,
    StartDistribution,
    held_out_starts,
    start_distribution,
)

__all__ = [
    "MAX_REDRAWS",
    "HeldOutLog",
    "StartDistribution",
    "StartFlights",
    "fly_from_starts",
    "held_out_starts",
    "start_distribution",
]
