"""The tuning objective: one number per candidate from a few training trials (paper Section V.C).

The paper optimised both agents "using the same goal". By default that goal is the median over
the trials of the mean episode return over the last 20 episodes, maximised. The author's own
set-up minimised the cumulative ``|z - z_desired|`` over the last 20 episodes instead; the
``"abs_error"`` metric reproduces it from recorded trajectories (see :class:`ObjectiveSpec`).

A failed trial (an exception inside training, or a non-finite return) scores ``-inf``. The
statistic over trials propagates it: the mean of any set with a failure is ``-inf``; the median
stays finite while fewer than half of the trials failed. An evaluation whose objective is not
finite is registered with the optimiser as the worst finite objective seen so far (see
:mod:`flexhdp.tuning.optimiser`), so a crash makes a candidate look bad without distorting the
Gaussian process with an arbitrary penalty.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexhdp._validation import check_choice, check_int, check_name, check_real
from flexhdp.results.trial_result import TrialResult

__all__ = ["EvaluationOutcome", "ObjectiveSpec"]

_METRICS = ("return", "abs_error", "greedy", "held_out", "held_out_worst")
#: The held-out metrics and the TrialResult field each reads.
_HELD_OUT = {"held_out": "held_out_mean", "held_out_worst": "held_out_worst"}
_STATISTICS = ("mean", "median")


@dataclass(frozen=True)
class ObjectiveSpec:
    """How the trials of one candidate are turned into one maximised number.

    Parameters
    ----------
    metric : {"return", "abs_error", "greedy", "held_out", "held_out_worst"}
        ``"return"``: the episode return (sum of rho(s_t, a_t), spec §4).
        ``"held_out"`` (``"held_out_worst"``): the mean (worst start's) greedy return over the
        held-out starts (:mod:`flexhdp.held_out`, docs/generalisation.md), after the
        evaluated episodes of the window (every ``[evaluation] interval``-th and the last);
        the tuner adds the default ``[evaluation]`` table where the config has none.
        ``"greedy"``: the greedy return measured after the episode (:mod:`flexhdp.greedy`),
        the policy's own quality; the tuner then measures it after every episode.
        ``"abs_error"``: minus the cumulative ``|s_t[state] - target|`` over the visited
        states of an episode (the author's BO objective with ``state="z"``); needs the window's
        trajectories, which the tuner asks training to record.
    window : int
        Number of last episodes scored (20 in the paper's and the author's set-up).
    trial_statistic : {"mean", "median"}
        Statistic over the window's episodes of one trial.
    statistic : {"median", "mean"}
        Statistic over the trials of one evaluation.
    state : str
        State variable of the ``"abs_error"`` metric.
    target : float
        Desired value of ``state`` [SI unit of the state], e.g. -10.0 m for the quadrotor's z.
    """

    metric: str = "return"
    window: int = 20
    trial_statistic: str = "mean"
    statistic: str = "median"
    state: str = "z"
    target: float = -10.0

    def __post_init__(self) -> None:
        owner = "ObjectiveSpec"
        check_choice(self.metric, "metric", owner, _METRICS)
        object.__setattr__(self, "window", check_int(self.window, "window", owner, low=1))
        check_choice(self.trial_statistic, "trial_statistic", owner, _STATISTICS)
        check_choice(self.statistic, "statistic", owner, _STATISTICS)
        check_name(self.state, "state", owner)
        object.__setattr__(self, "target", check_real(self.target, "target", owner))

    # -- (de)serialisation -----------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form, part of the history's fingerprint."""
        out: dict[str, Any] = {
            "metric": self.metric,
            "window": self.window,
            "trial_statistic": self.trial_statistic,
            "statistic": self.statistic,
        }
        if self.metric == "abs_error":
            out.update(state=self.state, target=self.target)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ObjectiveSpec:
        """Inverse of :meth:`to_dict`."""
        return cls(**dict(data))

    @classmethod
    def parse(cls, text: str) -> ObjectiveSpec:
        """Parse the command-line form ``"metric[:state=target],key=value,..."``.

        Examples: ``"return"``, ``"return,window=10,statistic=mean"``,
        ``"abs_error:z=-10,window=20"``.
        """
        head, *rest = [part.strip() for part in text.split(",")]
        kwargs: dict[str, Any] = {}
        metric, _, state_part = head.partition(":")
        kwargs["metric"] = metric
        if state_part:
            state, eq, target = state_part.partition("=")
            kwargs["state"] = state
            if eq:
                kwargs["target"] = _number(target, "target")
        for item in rest:
            key, eq, value = item.partition("=")
            if not eq or key not in {"window", "trial_statistic", "statistic", "state", "target"}:
                raise ValueError(
                    f"The objective option {item!r} must be one of window=INT, "
                    f"trial_statistic=mean|median, statistic=mean|median, state=NAME, "
                    f"target=FLOAT."
                )
            if key == "window":
                try:
                    kwargs[key] = int(value)
                except ValueError:
                    raise ValueError(
                        f"The 'window' objective option must be an int >= 1. Got {value!r} instead."
                    ) from None
            elif key == "target":
                kwargs[key] = _number(value, key)
            else:
                kwargs[key] = value
        return cls(**kwargs)

    def describe(self) -> str:
        """One line for summaries, e.g. 'median over trials of the mean return, last 20 ep.'."""
        what = {
            "return": "return",
            "greedy": "greedy return (after each episode)",
            "held_out": "held-out mean return (after the evaluated episodes)",
            "held_out_worst": "worst held-out start's return (after the evaluated episodes)",
        }.get(self.metric, f"-sum |{self.state} - ({self.target:g})| per episode")
        return (
            f"{self.statistic} over trials of the {self.trial_statistic} {what} "
            f"over the last {self.window} episodes (maximised)"
        )

    # -- scoring ---------------------------------------------------------------------------

    def record_episodes(self, episodes: int) -> tuple[int, ...]:
        """1-based episodes whose trajectories the metric needs in a trial of ``episodes``."""
        if self.metric != "abs_error":
            return ()
        return tuple(range(max(1, episodes - self.window + 1), episodes + 1))

    def episode_scores(self, result: TrialResult) -> np.ndarray:
        """Per-episode scores of the window, shape (min(window, episodes),); larger is better."""
        returns = np.asarray(result.returns, dtype=np.float64)
        n = returns.shape[0]
        if self.metric == "return":
            return returns[max(0, n - self.window) :]
        if self.metric in _HELD_OUT:
            held = np.asarray(getattr(result, _HELD_OUT[self.metric]), dtype=np.float64)
            held = held[max(0, n - self.window) :]
            if not np.any(np.isfinite(held)):
                raise ValueError(
                    f"The {self.metric!r} objective needs a held-out evaluation (an "
                    f"[evaluation] table) in the last {self.window} episodes; the trial "
                    "measured none."
                )
            return held[np.isfinite(held)]
        if self.metric == "greedy":
            greedy = np.asarray(result.greedy_returns, dtype=np.float64)[max(0, n - self.window) :]
            if np.isnan(greedy).any():
                raise ValueError(
                    "The 'greedy' objective needs a greedy return after each of the last "
                    f"{self.window} episodes; the trial measured none after some "
                    "(evaluation_interval must be 1)."
                )
            return greedy
        # TrialResult.trajectories is keyed by 1-based episode numbers.
        episodes = range(max(1, n - self.window + 1), n + 1)
        names = tuple(result.state_names)
        if self.state not in names:
            raise ValueError(
                f"The objective state {self.state!r} is not a state of this task; "
                f"states are {list(names)}."
            )
        column = names.index(self.state)
        scores = []
        for episode in episodes:
            trajectory = result.trajectories.get(episode)
            if trajectory is None:
                raise ValueError(
                    f"The 'abs_error' objective needs the trajectory of episode {episode}, "
                    "which the trial did not record."
                )
            # states holds s_0..s_T; the reward counts s_0..s_{T-1}, so does the error.
            states = np.asarray(trajectory["states"], dtype=np.float64)[:-1, column]
            scores.append(-float(np.abs(states - self.target).sum()))
        return np.asarray(scores, dtype=np.float64)

    def trial_score(self, result: TrialResult) -> float:
        """The ``trial_statistic`` of :meth:`episode_scores`; ``-inf`` if any is not finite."""
        scores = self.episode_scores(result)
        if scores.size == 0 or not np.all(np.isfinite(scores)):
            return -math.inf
        return float(_statistic(self.trial_statistic, scores))

    def combine(self, trial_scores: Sequence[float]) -> float:
        """The ``statistic`` over trials; failed trials enter as ``-inf``."""
        values = np.asarray(trial_scores, dtype=np.float64)
        if values.size == 0:
            raise ValueError("The objective needs at least one trial score. Got none.")
        values = np.where(np.isnan(values), -np.inf, values)
        if self.statistic == "mean" and np.any(np.isinf(values)):
            return -math.inf
        # Sorting handles -inf exactly, where np.median would average -inf with a number.
        ordered = np.sort(values)
        m = ordered.size
        if self.statistic == "median":
            lo, hi = ordered[(m - 1) // 2], ordered[m // 2]
            if np.isinf(lo) or np.isinf(hi):
                return -math.inf
            return float(0.5 * (lo + hi))
        return float(ordered.mean())


def _statistic(name: str, values: np.ndarray) -> float:
    return float(np.median(values) if name == "median" else np.mean(values))


def _number(text: str, name: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(
            f"The '{name}' objective option must be a float. Got {text!r} instead."
        ) from None


@dataclass(frozen=True)
class EvaluationOutcome:
    """The result of evaluating one candidate.

    Parameters
    ----------
    objective : float
        The maximised objective; ``-inf`` when the evaluation failed as a whole.
    trial_scores : tuple of float
        Per-trial scores (``-inf`` for a failed trial), in trial order.
    failures : tuple of str
        One message per failed trial, ``"trial <i>: <error>"``.
    earlier_wall_time : float
        Seconds that earlier, killed processes spent on this evaluation, whose finished trials
        it kept (:mod:`flexhdp.tuning.evaluator`); the history's wall time includes them.
    """

    objective: float
    trial_scores: tuple[float, ...] = ()
    failures: tuple[str, ...] = ()
    earlier_wall_time: float = 0.0

    @classmethod
    def from_value(cls, value: float) -> EvaluationOutcome:
        """Outcome of a plain objective function returning one number (NaN counts as failure)."""
        v = float(value)
        if math.isnan(v):
            return cls(-math.inf, (-math.inf,), ("objective returned NaN",))
        return cls(v, (v,), ())
