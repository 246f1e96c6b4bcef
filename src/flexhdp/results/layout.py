"""The names of the files and folders in a results directory.

The table in :mod:`flexhdp.results` says what each holds. They live apart from the code that
writes them because every part of the package that finds a file by name (the study runner,
the figures, the report, the comparison) needs them, and nothing else.
"""

from __future__ import annotations

__all__ = [
    "BOUNDS",
    "CONFIG",
    "CURVES",
    "DECISIONS",
    "FIGURES_DIR",
    "FLIGHT_STATS",
    "HELD_OUT",
    "MANIFEST",
    "REPORT",
    "START_REFERENCES",
    "TRAJECTORIES",
    "TRIALS_DIR",
]

CONFIG = "config.toml"
CURVES = "curves.csv"
DECISIONS = "decisions.csv"
TRAJECTORIES = "trajectories.npz"
FLIGHT_STATS = "flight_stats.csv"
MANIFEST = "manifest.json"
BOUNDS = "bounds.json"
HELD_OUT = "held_out.npz"
START_REFERENCES = "start_references.json"
REPORT = "report.md"
TRIALS_DIR = "trials"
FIGURES_DIR = "figures"
