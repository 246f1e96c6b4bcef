"""The reproduction report of a study: ``report.md`` with its figures and reference returns.

It puts side by side, per agent, what the paper reports in Section VI (final median episode
return: SFA about -800, FFA about -240, after 150 episodes and over 64 trials, see
:mod:`flexhdp.paper`) and what the study measured, read from ``curves.csv`` only:

* the median return of the final episode over the trials, with its 32nd-68th percentile band;
* the median over trials of each trial's mean return over its last 10 episodes, with its band;
* the first episode at which the median learning curve reaches a threshold (default -1000);
* the compute time (sum of the trials' episode wall times) and the study's wall time;

next to the task's reference returns from :mod:`flexhdp.reference` (``bounds.json``):
doing nothing (a = 0, about -750 on the quadrotor), the best PD altitude controller and the
optimal open-loop action sequence, the best return any controller can earn from the start state.
The *normalised score* (median - do-nothing) / (optimal - do-nothing) is 0 for doing nothing and
1 for optimal control.

* :mod:`~flexhdp.report.summary`: the headline numbers per agent (:func:`summarize`);
* :mod:`~flexhdp.report.bounds`: the reference returns, cached (:func:`compute_bounds`);
* :mod:`~flexhdp.report.generalisation`: the held-out table and the references from the
  held-out starts, cached (:func:`start_references_cached`);
* :mod:`~flexhdp.report.breakdown`: a flight's return split into the terms of eq. 18;
* :mod:`~flexhdp.report.flips`: the final flights that pitch past 80 degrees;
* :mod:`~flexhdp.report.document`: ``report.md`` itself (:func:`write_report`).
"""

from __future__ import annotations

from flexhdp.paper import PAPER_FINAL_MEDIAN
from flexhdp.report.bounds import compute_bounds
from flexhdp.report.breakdown import cost_breakdown
from flexhdp.report.document import write_report
from flexhdp.report.generalisation import generalisation_summary, start_references_cached
from flexhdp.report.summary import (
    DEFAULT_THRESHOLDS,
    LAST_EPISODES,
    AgentSummary,
    format_return,
    summarize,
)

__all__ = [
    "DEFAULT_THRESHOLDS",
    "LAST_EPISODES",
    "PAPER_FINAL_MEDIAN",
    "AgentSummary",
    "compute_bounds",
    "cost_breakdown",
    "format_return",
    "generalisation_summary",
    "start_references_cached",
    "summarize",
    "write_report",
]
