"""The checks of a tuning run, before its first trial and before its first file.

Validating a search space's keys (:meth:`~flexhdp.tuning.SearchSpace.validate_for`) says that
each can be set; it does not build what a trial builds. A space that sets a variable the
environment lacks, an env keyword it does not take or a scale key nobody reads would then
fail every evaluation in training, and the run's history would already tie its directory to
those settings. :func:`check_tuning` builds the configurations at the corners of the space
(every parameter at its low bound, every one at its high bound: choices at their first and
last) and the start, through the study runner's own :func:`~flexhdp.experiment.check_run`,
with the objective's state where the objective reads one.
"""

from __future__ import annotations

from typing import Any

from flexhdp.config import ExperimentConfig
from flexhdp.experiment import check_run
from flexhdp.tuning.objective import ObjectiveSpec
from flexhdp.tuning.space import SearchSpace

__all__ = ["check_tuning"]


def check_tuning(
    config: ExperimentConfig,
    space: SearchSpace,
    objective: ObjectiveSpec,
    *,
    n_jobs: Any = 1,
    backend: Any = "loky",
    scheduler: Any = None,
    connect: bool = True,
) -> None:
    """Check a tuning run of ``config`` over ``space`` before anything is trained or written.

    Raises
    ------
    ValueError, TypeError
        Naming the parameter (a space key, the objective's state, an execution setting); a
        message of a configuration built at a corner says which corner.
    ConnectionError
        If the scheduler cannot be reached.
    """
    space.validate_for(config)
    bounds = space.bounds
    corners = {"low": bounds[:, 0], "high": bounds[:, 1]}
    states = (objective.state,) if objective.metric == "abs_error" else ()
    for i, (corner, x) in enumerate(corners.items()):
        params = space.from_coordinates(x)
        shown = ", ".join(f"{k}={v!r}" for k, v in params.items())
        try:
            check_run(
                {config.name: space.apply(config, params)},
                owner="tune",
                n_jobs=n_jobs,
                backend=backend,
                scheduler=scheduler,
                states=states,
                connect=connect and i == 0,
            )
        except (ValueError, TypeError) as exc:
            raise type(exc)(f"{exc} (search space at its {corner} bounds: {shown})") from exc
