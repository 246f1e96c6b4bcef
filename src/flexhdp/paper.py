"""What the paper reports, in one place: the numbers a reproduction is compared with.

Helmer, de Visser & van Kampen, *Flexible Heuristic Dynamic Programming for Reinforcement
Learning in Quad-Rotors*, AIAA 2018-2134. Section VI reports the final median episode returns
of the static (SFA) and flexible (FFA) agents after 150 episodes over 64 trials; Figures 6 and 7
draw the median learning curves with a band between the 32nd and 68th percentiles on a fixed
y-range, Figure 8 the motion of one flight every 3rd time step. The report and the figures take
these values from here, so that a reader checks them against the paper in one file.
"""

from __future__ import annotations

__all__ = [
    "BAND_PERCENTILES",
    "CITATION",
    "MILESTONES",
    "MOTION_EVERY",
    "PAPER_FINAL_MEDIAN",
    "PAPER_YLIM",
    "paper_final_median",
]

#: The paper, as the report cites it.
CITATION = (
    "Helmer, de Visser & van Kampen, *Flexible Heuristic Dynamic Programming for "
    "Reinforcement Learning in Quad-Rotors*, AIAA 2018-2134"
)

#: The paper's final median episode returns (Section VI, read from Figures 6-7 and the text).
PAPER_FINAL_MEDIAN: dict[str, float] = {"paper-sfa": -800.0, "paper-ffa": -240.0}

#: Percentiles of the band around the median (the original plots' "1 sigma conf.", spec
#: mlac_llr.md §9).
BAND_PERCENTILES = (32.0, 68.0)

#: y-range of the paper's Figures 6 and 7 (cumulative reward per episode).
PAPER_YLIM = (-12000.0, 0.0)

#: Figure 8 draws the quadrotor every 3rd time step.
MOTION_EVERY = 3

#: Episodes at which the report tabulates the median: the paper's landmarks (a decent FFA
#: policy after about 20 episodes, the expansion after 75, the hold 76-78, recovery by about
#: 105-110).
MILESTONES = (1, 10, 20, 50, 75, 76, 78, 90, 110, 130, 150)


def paper_final_median(agent: str) -> float | None:
    """The paper's final median for a paper preset or a variant named after it.

    ``paper-ffa`` and, for example, ``paper-ffa-tuned`` (the preset ``flexhdp tune`` exports)
    both compare with the paper's FFA value; any other agent has no paper value.
    """
    for preset, value in PAPER_FINAL_MEDIAN.items():
        if agent == preset or agent.startswith(preset + "-"):
            return value
    return None
