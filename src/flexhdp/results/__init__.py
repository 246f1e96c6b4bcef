"""Result files of a study: written atomically, read back by the figures and the report.

A results directory holds (paper Section VI: the learning curves of Figures 6-7 and the single
flight of Figures 8-9 are computed from these files only, never by re-running training):

==========================  ==================================================================
``config.toml``             the resolved configuration of every agent and the study settings
``trials/<agent>/``         one file per finished trial: ``trial-0007.npz`` (success) or
                            ``trial-0007.failed.json`` (the error); this is what makes a study
                            resumable
``curves.csv``              tidy learning curves: one row per (agent, trial, episode); a
                            committed study may keep it gzip-compressed as ``curves.csv.gz``,
                            which every reader reads the same (:func:`curves_file`)
``decisions.csv``           the automatic curriculum's decisions, one row each (only where an
                            agent's curriculum is automatic)
``trajectories.npz``        compressed state/action histories of the chosen flights
``flight_stats.csv``        per recorded episode of every trial: return, steps, and the
                            largest |value| and final value of every state
``manifest.json``           package versions, git commit, host, seeds, timings, failures, and
                            the machine of each run (:mod:`flexhdp.provenance`)
``bounds.json``             reference returns of the task (do nothing, PD, optimal control)
``held_out.npz``            the final greedy flights from the held-out starts (an
                            ``[evaluation]`` table): per agent each trial's return and crash
                            flag per start, and one trial's flights
``start_references.json``   the references from the held-out starts (do nothing, PD, optimum)
``figures/``, ``report.md`` made by :mod:`flexhdp.plotting` and :mod:`flexhdp.report`
==========================  ==================================================================

Every file is written to a temporary file in the same directory and moved into place with
:func:`os.replace`, so a reader (or a study killed at any instant) sees either the old file or
the complete new one, never a partial file.

The modules: :mod:`~flexhdp.results.layout` (the names above), :mod:`~flexhdp.results.files`
(atomic writing, JSON, the errors of a damaged file), :mod:`~flexhdp.results.trial_result`
(``TrialResult``, what every learner's trial returns), :mod:`~flexhdp.results.trials` (one file
per trial: ``TrialRecord``, a result with its identity) with :mod:`~flexhdp.results.identity`
(the study trial a file was made for; the files' versions are :mod:`flexhdp.formats`),
:mod:`~flexhdp.results.lock` (one writer per directory), :mod:`~flexhdp.results.curves`,
:mod:`~flexhdp.results.flights` (flight statistics and trajectories),
:mod:`~flexhdp.results.held_out` (the flights from the held-out starts) and
:mod:`~flexhdp.results.study_files` (``config.toml``, ``bounds.json``).
The software and machine recorded in ``manifest.json`` come from :mod:`flexhdp.provenance`.
"""

from flexhdp.provenance import environment_info
from flexhdp.results.curves import CURVE_COLUMNS, Curves, curves_file, read_curves, write_curves
from flexhdp.results.decisions import (
    DECISION_COLUMNS,
    active_at,
    active_label,
    active_names,
    read_decisions,
    write_decisions,
)
from flexhdp.results.files import (
    TEMP_FILE,
    DamagedFileWarning,
    ResultsFileError,
    atomic_write,
    atomic_write_text,
    read_json,
    remove_temp_files,
    set_aside,
    write_json,
)
from flexhdp.results.flights import (
    Flight,
    read_flight_stats,
    read_trajectories,
    write_flight_stats,
    write_trajectories,
)
from flexhdp.results.held_out import HeldOutResults, read_held_out, write_held_out
from flexhdp.results.identity import TRIAL_FORMAT_VERSION, TrialIdentity
from flexhdp.results.layout import (
    BOUNDS,
    CONFIG,
    CURVES,
    DECISIONS,
    FIGURES_DIR,
    FLIGHT_STATS,
    HELD_OUT,
    MANIFEST,
    REPORT,
    START_REFERENCES,
    TRAJECTORIES,
    TRIALS_DIR,
)
from flexhdp.results.lock import (
    LOCK_FILE,
    DirectoryLockedError,
    StaleLockWarning,
    directory_lock,
)
from flexhdp.results.study_files import (
    read_bounds,
    read_start_references,
    read_study_config,
    write_bounds,
    write_start_references,
    write_study_config,
)
from flexhdp.results.trial_result import TrialResult
from flexhdp.results.trials import (
    FailureRecord,
    TrialRecord,
    failure_path,
    read_failure,
    read_trial,
    trial_path,
    write_failure,
    write_trial,
)

__all__ = [
    "BOUNDS",
    "CONFIG",
    "CURVES",
    "CURVE_COLUMNS",
    "DECISIONS",
    "DECISION_COLUMNS",
    "FIGURES_DIR",
    "FLIGHT_STATS",
    "HELD_OUT",
    "LOCK_FILE",
    "MANIFEST",
    "REPORT",
    "START_REFERENCES",
    "TEMP_FILE",
    "TRAJECTORIES",
    "TRIALS_DIR",
    "TRIAL_FORMAT_VERSION",
    "Curves",
    "DamagedFileWarning",
    "DirectoryLockedError",
    "FailureRecord",
    "Flight",
    "HeldOutResults",
    "ResultsFileError",
    "StaleLockWarning",
    "TrialIdentity",
    "TrialRecord",
    "TrialResult",
    "active_at",
    "active_label",
    "active_names",
    "atomic_write",
    "atomic_write_text",
    "curves_file",
    "directory_lock",
    "environment_info",
    "failure_path",
    "read_bounds",
    "read_curves",
    "read_decisions",
    "read_failure",
    "read_flight_stats",
    "read_held_out",
    "read_json",
    "read_start_references",
    "read_study_config",
    "read_trajectories",
    "read_trial",
    "remove_temp_files",
    "set_aside",
    "trial_path",
    "write_bounds",
    "write_curves",
    "write_decisions",
    "write_failure",
    "write_flight_stats",
    "write_held_out",
    "write_json",
    "write_start_references",
    "write_study_config",
    "write_trajectories",
    "write_trial",
]
