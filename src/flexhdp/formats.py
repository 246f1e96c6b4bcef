"""The version of every file format flexhdp writes, in one place.

Each writer records its format's version in the file, and each reader compares it with the one
here: a file of an older version is read as that version wrote it (or refused with a message
that says why), one of a newer version is refused, since its fields may mean something else.
A change to what a file holds raises its version here, and a line below says what changed.
"""

from __future__ import annotations

__all__ = [
    "HELD_OUT_FLIGHTS",
    "MANIFEST",
    "SAVED_AGENT",
    "START_REFERENCES",
    "STUDY_CONFIG",
    "TRIAL_FILE",
    "TUNING_HISTORY",
]

#: A study's trial files, ``trials/<agent>/trial-NNNN.npz`` and ``.failed.json``
#: (:mod:`flexhdp.results.trials`). 1: agent, trial and seed as the identity; 2: the episodes
#: and the agent's configuration fingerprint too. Within 2, arrays added later (greedy and
#: held-out returns) and ``phase`` (absent: a learner without a curriculum) may be absent.
TRIAL_FILE = 2

#: The ``[study]`` table of a study's ``config.toml`` (:mod:`flexhdp.experiment.directory`),
#: part of the study's fingerprint.
STUDY_CONFIG = 1

#: A study's ``manifest.json`` (:mod:`flexhdp.experiment.assembly`).
MANIFEST = 1

#: ``held_out.npz``, the held-out flights of a study (:mod:`flexhdp.results.held_out`);
#: files written before the version was recorded are version 1.
HELD_OUT_FLIGHTS = 1

#: ``start_references.json``, the cached reference returns from the held-out starts
#: (:mod:`flexhdp.results.study_files`); a cache without a version is version 1, one of
#: another version is computed again.
START_REFERENCES = 1

#: A saved agent's ``.npz`` (:mod:`flexhdp.agents.file`), read only at exactly this version.
SAVED_AGENT = 1

#: A tuning run's ``history.jsonl`` (:mod:`flexhdp.tuning.history`), read only at exactly
#: this version.
TUNING_HISTORY = 1
