"""The ``[evaluation]`` table: the held-out starts every greedy policy is judged on.

The paper trains and evaluates from one start s0, so a policy can be a memorised trajectory
rather than a controller. The held-out evaluation flies the greedy policy from M starts drawn
once around s0 from a seed of their own (:func:`flexhdp.held_out.held_out_starts`): the same
starts for every trial and every agent (common random numbers), never used in training::

    [evaluation]
    starts = 32                 # M
    distribution = "normal"     # or "uniform": a box center +- spread
    spread = [0.5, 0.5, 0.2, 0.2, 0.3, 1.0]   # per state; left out: the env's start_std
    seed = 0
    interval = 10               # after every 10th episode and after the last

A configuration without the table measures no held-out return (and its dict form, with it the
fingerprint of a study directory, is what it was before the table existed).
"""

from __future__ import annotations

from dataclasses import KW_ONLY, InitVar, dataclass, field

from flexhdp._validation import check_vector, fail
from flexhdp.config._ranges import Choice, Int, check_fields, ranged

__all__ = ["DISTRIBUTIONS", "EvaluationConfig"]

#: The start distributions: a normal around the center, or a uniform box center +- spread.
DISTRIBUTIONS: tuple[str, ...] = ("normal", "uniform")


@dataclass(frozen=True)
class EvaluationConfig:
    """Where and how often the greedy policy is flown from held-out starts.

    Parameters
    ----------
    starts : int
        M >= 1, the number of held-out starts.
    distribution : {"normal", "uniform"}
        "normal": center + spread * N(0, 1) per state; "uniform": center + spread * U(-1, 1).
    spread : tuple of float or None
        One entry >= 0 per state of the env (a standard deviation or a half-width); None: the
        env's own ``start_std`` (the 2D and 3D quadrotor have one; the pendulum needs it given).
    center : tuple of float or None
        One entry per state; None: the env's start state s0 (``initial_state``).
    seed : int
        Seed of the draw, its own: the starts are the same for every trial and agent.
    interval : int
        n >= 1: fly the held-out starts after every n-th episode and after the last.
    owner : str, keyword-only
        What error messages name as the owner of a bad value.

    A start outside the env's bounds (one its termination test refuses) is redrawn
    (:func:`flexhdp.held_out.held_out_starts`); the dimensions of ``spread`` and ``center`` are
    checked against the env when a study is checked, before any trial starts.
    """

    starts: int = field(default=32, metadata=ranged(Int(low=1)))
    distribution: str = field(default="normal", metadata=ranged(Choice(DISTRIBUTIONS)))
    spread: tuple[float, ...] | None = None
    center: tuple[float, ...] | None = None
    seed: int = field(default=0, metadata=ranged(Int(low=0)))
    interval: int = field(default=10, metadata=ranged(Int(low=1)))
    _: KW_ONLY
    owner: InitVar[str] = "EvaluationConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
        for name in ("spread", "center"):
            value = getattr(self, name)
            if value is None:
                continue
            if not isinstance(value, tuple):
                fail(name, owner, "a list of real numbers, one per state", value, TypeError)
            check_vector(value, name, owner, nonnegative=name == "spread")
        spread, center = self.spread, self.center
        if spread is not None and center is not None and len(spread) != len(center):
            expected = f"one entry per state, as many as center ({len(center)})"
            fail("spread", owner, expected, list(spread))
