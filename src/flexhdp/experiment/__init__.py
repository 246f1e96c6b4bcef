"""Experiment runner: many independent trials of several agents, in parallel, resumable.

The paper evaluates each agent by the distribution of its learning curve over 64 independent
trials (Section V.C, "both agents are trained 64 times"; Section VI, Figures 6-7). This package
runs such studies:

* :func:`trial_seeds` gives every (agent, trial) its own :class:`numpy.random.SeedSequence`,
  derived from one root seed, so that a trial's result depends on nothing but its configuration
  and its seed: not on the number of workers, the order of execution or the other trials
  (:mod:`flexhdp.seeds`, which states the seed scheme).
* :func:`map_trials` runs (configuration, seed) tasks through joblib, with local processes
  (loky, the default; no server) or on a ``dask.distributed`` cluster (joblib's Dask backend,
  the ``[dask]`` extra), and yields the results as they finish
  (:mod:`~flexhdp.experiment.parallel`).
* :func:`run_study` runs N trials x agents into a results directory
  (:mod:`~flexhdp.experiment.study`). Every finished trial is written at once, atomically, to
  ``trials/<agent>/``; a study that is killed (even with SIGKILL) and started again with the
  same arguments runs only the missing trials (:mod:`~flexhdp.experiment.directory`) and ends
  with the same files. It then assembles ``curves.csv``, ``trajectories.npz`` and
  ``manifest.json`` (:mod:`~flexhdp.experiment.assembly`; the files are described in
  :mod:`flexhdp.results`).
"""

from flexhdp.experiment.assembly import assemble_study, choose_flight
from flexhdp.experiment.directory import StudyMismatchError, agent_trials, study_fingerprint
from flexhdp.experiment.integrity import check_study_files
from flexhdp.experiment.parallel import BACKENDS, TrialFailure, map_trials
from flexhdp.experiment.preflight import check_run
from flexhdp.experiment.study import StudySummary, run_study
from flexhdp.seeds import SEED_SCHEME, agent_seed_key, trial_seeds

__all__ = [
    "BACKENDS",
    "SEED_SCHEME",
    "StudyMismatchError",
    "StudySummary",
    "TrialFailure",
    "agent_seed_key",
    "agent_trials",
    "assemble_study",
    "check_run",
    "check_study_files",
    "choose_flight",
    "map_trials",
    "run_study",
    "study_fingerprint",
    "trial_seeds",
]
