"""The per-episode result of one trial: what every learner's trial returns.

:class:`TrialResult` is the contract between a learner's trial (MLAC's
:func:`flexhdp.training.run_trial`, a baseline's, or one's own ``trial_fn``) and the study
runner, the trial files, the report and ``compare``. A study's trial file holds one with the
identity of the trial it was made for (:class:`~flexhdp.results.trials.TrialRecord`). What a
learner does not have is absent, not faked: a learner without LLR memories has no
``memory_sizes``, one without a curriculum no ``phase``; what it did not measure (a greedy or
held-out return after an episode) is NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flexhdp.mlac.decision import Decision

__all__ = ["HELD_OUT_CURVES", "HELD_OUT_FIELDS", "HELD_OUT_FINAL", "TrialResult"]

#: The per-episode held-out arrays of a trial (NaN where not measured; absent in older files).
HELD_OUT_CURVES = ("held_out_mean", "held_out_worst", "held_out_out_of_bounds")
#: The final held-out flights' arrays (empty where none; absent in older files).
HELD_OUT_FINAL = ("held_out_starts", "held_out_returns", "held_out_crashes", "held_out_flights")
#: Every held-out field of a trial result.
HELD_OUT_FIELDS = (*HELD_OUT_CURVES, "evaluation_time", *HELD_OUT_FINAL)


@dataclass(frozen=True, eq=False)
class TrialResult:
    """Per-episode record of one trial.

    Attributes
    ----------
    returns : ndarray, shape (episodes,)
        Episode return: sum of rho(s_t, a_t) over the visited steps, with the unperturbed policy
        action a_t (spec mlac_llr.md section 4).
    steps : ndarray of int, shape (episodes,)
        Steps learned from in each episode. An episode that leaves the state bounds ends after
        the step taken at the out-of-bounds state (as in the original code), when the task has
        pure dynamics; otherwise at the transition that left the bounds.
    memory_sizes : dict of str to ndarray of int, shape (episodes,)
        Sizes of the "actor", "critic" and "model" memories after the end-of-episode purge;
        empty for a learner without LLR memories (a baseline).
    wall_time : ndarray, shape (episodes,)
        Wall-clock time of each episode [s], including its curriculum changes, purge and greedy
        evaluation.
    phase : ndarray of int, shape (episodes,), or None
        Curriculum phase of each episode (1 = the initial variable set); None for a learner
        without a curriculum (a baseline).
    trajectories : dict of int to dict of str to ndarray
        For each recorded 1-based episode: "states" (T + 1, n_s), "actions" (T, n_a) executed
        (with exploration), "policy_actions" (T, n_a) unperturbed, all over the full state and
        action vectors.
    state_names, action_names : tuple of str
        Names of the full state and action vectors.
    greedy_returns : ndarray, shape (episodes,)
        The greedy return measured after the episode (:mod:`flexhdp.greedy`), NaN after the
        episodes with no evaluation (all NaN when not given).
    decisions : tuple of Decision
        The automatic curriculum's decisions (:class:`flexhdp.mlac.decision.Decision`); empty
        for a scripted one.
    held_out_mean, held_out_worst, held_out_out_of_bounds : ndarray, shape (episodes,)
        The held-out evaluation after the episode (:mod:`flexhdp.held_out`): the mean return
        over the held-out starts, the worst start's and the share of flights out of bounds;
        NaN after the episodes with none (all NaN without an ``[evaluation]`` table).
    evaluation_time : ndarray, shape (episodes,)
        Seconds of each episode's ``wall_time`` spent on the held-out flights (zeros without).
    held_out_starts : ndarray, shape (M, n_s)
        The held-out starts; held_out_returns (M,) and held_out_crashes (M,) bool: the last
        evaluated policy's return and out-of-bounds flag from each (empty without);
        held_out_flights (M, T + 1, n_s): the final policy's flights, NaN after an early end.
    """

    returns: NDArray[np.float64]
    steps: NDArray[np.int64]
    wall_time: NDArray[np.float64]
    memory_sizes: dict[str, NDArray[np.int64]] = field(default_factory=dict)
    phase: NDArray[np.int64] | None = None
    trajectories: dict[int, dict[str, NDArray[np.float64]]] = field(default_factory=dict)
    state_names: tuple[str, ...] = ()
    action_names: tuple[str, ...] = ()
    greedy_returns: NDArray[np.float64] = None  # type: ignore[assignment]  # see __post_init__
    decisions: tuple[Decision, ...] = ()
    held_out_mean: NDArray[np.float64] = None  # type: ignore[assignment]  # see __post_init__
    held_out_worst: NDArray[np.float64] = None  # type: ignore[assignment]
    held_out_out_of_bounds: NDArray[np.float64] = None  # type: ignore[assignment]
    evaluation_time: NDArray[np.float64] = None  # type: ignore[assignment]
    held_out_starts: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0)))
    held_out_returns: NDArray[np.float64] = field(default_factory=lambda: np.empty(0))
    held_out_crashes: NDArray[np.bool_] = field(default_factory=lambda: np.empty(0, dtype=bool))
    held_out_flights: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0, 0)))

    def __post_init__(self) -> None:
        # a learner of its own (a trial_fn of the study runner) may measure no greedy return
        for name in ("greedy_returns", *HELD_OUT_CURVES):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(self.returns.shape, np.nan))
        if self.evaluation_time is None:
            object.__setattr__(self, "evaluation_time", np.zeros(self.returns.shape))

    @property
    def n_episodes(self) -> int:
        """Number of episodes."""
        return int(self.returns.shape[0])

    @property
    def has_held_out(self) -> bool:
        """Whether the trial measured a held-out return."""
        return bool(np.any(np.isfinite(self.held_out_mean)))
