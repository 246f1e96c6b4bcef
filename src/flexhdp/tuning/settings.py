"""The settings of a tuning run: what every agent of a run is tuned with.

:class:`TuningSettings` is the one record that :func:`~flexhdp.tuning.tune_config`,
:func:`~flexhdp.tuning.tune_fair` and ``flexhdp tune`` share: the objective, the budget
(evaluations, random initial points, trials per evaluation), the seed, the proposal settings
and where the trials run. It checks itself when built, so a bad value is refused before any
file is written or any trial trained.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from flexhdp._validation import check_choice, check_instance, check_int, check_real
from flexhdp.tuning.objective import ObjectiveSpec
from flexhdp.tuning.optimiser import WARPS

__all__ = ["TuningSettings"]


@dataclass(frozen=True)
class TuningSettings:
    """How a tuning run is run (the same for every agent of the fair protocol).

    Parameters
    ----------
    objective : ObjectiveSpec
        Default: the median over trials of the mean return over the last 20 episodes.
    evaluations : int
        Evaluations in the history when the run ends (>= 1; a resumed run adds the missing).
    initial : int
        Uniform random evaluations after the start point, before the Gaussian process (>= 0).
    trials : int
        Training trials per evaluation, on the seeds of
        :func:`~flexhdp.tuning.evaluation_seeds` (>= 1).
    seed : int
        The tuning seed: the trials' seeds and the proposals' (>= 0).
    use_start : bool
        Evaluate the configuration's own values first, when they lie inside the space.
    xi : float
        Expected improvement's exploration margin (>= 0).
    warp : str
        The objective's warp before the Gaussian process fits it (one of ``WARPS``).
    n_jobs, backend, scheduler
        Where the trials run (:func:`flexhdp.experiment.parallel.map_trials`).
    """

    objective: ObjectiveSpec = field(default_factory=ObjectiveSpec)
    evaluations: int = 30
    initial: int = 5
    trials: int = 4
    seed: int = 0
    use_start: bool = True
    xi: float = 0.01
    warp: str = "none"
    n_jobs: int = -1
    backend: str = "loky"
    scheduler: str | None = None

    def __post_init__(self) -> None:
        owner = "TuningSettings"
        check_instance(self.objective, "objective", owner, ObjectiveSpec)
        check_int(self.evaluations, "evaluations", owner, low=1)
        check_int(self.initial, "initial", owner, low=0)
        check_int(self.trials, "trials", owner, low=1)
        check_int(self.seed, "seed", owner, low=0)
        check_instance(self.use_start, "use_start", owner, bool)
        check_real(self.xi, "xi", owner, low=0.0)
        check_choice(self.warp, "warp", owner, WARPS)
