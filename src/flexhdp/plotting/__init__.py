"""Figures of a study, from its result files only (paper Section VI, Figures 6-9).

* :mod:`~flexhdp.plotting.curves`: the learning curves of Figures 6 and 7 (median and
  32nd-68th percentile band over trials), against the task's reference returns, and the
  memory sizes;
* :mod:`~flexhdp.plotting.flights`: one flight's motion (Figure 8) and time histories
  (Figure 9);
* :mod:`~flexhdp.plotting.animation`: a flight's GIF, drawn by the environment's rendering
  code;
* :mod:`~flexhdp.plotting.study`: every figure of a results directory (:func:`plot_study`);
* :mod:`~flexhdp.plotting.files`: writing a figure atomically, without timestamps.

The paper's constants drawn here (its final medians, the y-range of its figures, the band's
percentiles) live in :mod:`flexhdp.paper`.
"""

from __future__ import annotations

from flexhdp.paper import BAND_PERCENTILES, PAPER_FINAL_MEDIAN, PAPER_YLIM, paper_final_median
from flexhdp.plotting.animation import animation_frames, flight_scene, plot_animation
from flexhdp.plotting.curves import (
    band,
    plot_against_references,
    plot_greedy_against_references,
    plot_learning_curves,
    plot_memory_sizes,
)
from flexhdp.plotting.files import save_figure
from flexhdp.plotting.flights import (
    motion_figure,
    plot_motion,
    plot_time_histories,
    time_histories_figure,
)
from flexhdp.plotting.study import plot_study

__all__ = [
    "BAND_PERCENTILES",
    "PAPER_FINAL_MEDIAN",
    "PAPER_YLIM",
    "animation_frames",
    "band",
    "flight_scene",
    "motion_figure",
    "paper_final_median",
    "plot_against_references",
    "plot_animation",
    "plot_greedy_against_references",
    "plot_learning_curves",
    "plot_memory_sizes",
    "plot_motion",
    "plot_study",
    "plot_time_histories",
    "save_figure",
    "time_histories_figure",
]
