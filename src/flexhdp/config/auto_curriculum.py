"""The ``[curriculum.auto]`` table: an agent that picks its own variables from a pool.

The paper's curricula are handpicked phases. Its future work asks for an algorithm that knows
"when it is not improving anymore", tries candidate variables "from a predefined pool" with a
heuristic "that quickly assesses the effect of a new variable", and forgets irrelevant ones
(Section VII). With this table the curriculum has no phases: it starts from ``states`` and
``actions`` of ``[curriculum]`` and changes the variable set itself
(:class:`flexhdp.mlac.auto_curriculum.AutoCurriculum`, docs/future-work.md)::

    [curriculum.auto]
    pool = ["theta", "thetadot", "a2", "x", "xdot"]
    assessment = "try"     # or "td_correlation"
    forget = true

Left out (every scripted preset), the curriculum is the list of phases.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, InitVar, dataclass, field

from flexhdp._validation import fail
from flexhdp.config._ranges import (
    Choice,
    Flag,
    Int,
    Items,
    Name,
    Real,
    Table,
    check_fields,
    ranged,
)

__all__ = ["ASSESSMENTS", "AutoCurriculumConfig"]

ASSESSMENTS: tuple[str, ...] = ("try", "td_correlation")
"""How a candidate is judged: tried for ``try_episodes`` on a copy of the agent and kept only if
it scores better than the unchanged agent over as many episodes ("try"), or ranked by the
correlation of the TD error with it and added when that is at least ``min_relevance``, without
a try ("td_correlation")."""

_MEMORIES = ("actor", "critic", "model")


@dataclass(frozen=True)
class AutoCurriculumConfig:
    """The pool, the stall test, the assessment of candidates and forgetting.

    Parameters
    ----------
    pool : tuple of str
        Candidate state and action names (of the environment, inactive at the start). A
        candidate is one action, one state unit (a position with its rate where the plant model
        needs rates, ``agent.model_inputs = "rates"``; a single state otherwise), or one action
        with one state unit.
    assessment : {"try", "td_correlation"}
        See :data:`ASSESSMENTS`.
    warmup : int
        Episodes before the first stall test, and after every change of the variable set.
    window : int
        Episode returns the stall test looks at (>= 3).
    alpha : float
        The stall test's level: learning has stalled when Kendall's tau of the last ``window``
        returns against their episode numbers is not significantly positive (one-sided p-value
        >= alpha).
    try_episodes : int
        Episodes a candidate is tried for, its hold episodes included.
    score_episodes : int
        A try's score is the mean return of its last ``score_episodes`` (<= try_episodes and
        <= window).
    max_tries : int
        Additions tried at one stall, best ranked first, after the control: the agent as it
        is, trained for ``try_episodes`` too, which a candidate must beat.
    margin : float
        An addition is kept when its score beats the control's by more than ``margin`` times
        |control|; a removal when it costs at most that.
    min_relevance : float
        The smallest |Spearman correlation| of the TD error with a candidate that
        ``"td_correlation"`` acts on, in [0, 1].
    forget : bool
        At a stall, first try removing each unit the curriculum added; a removal is kept when
        the score without the unit is at least the baseline.
    hold_episodes : int
        Episodes with the policy held at the start of each addition (Section IV.B).
    exploration_interval : int or None
        Exploration interval j from the first addition on; None keeps the curriculum's.
    k, capacity : dict of str to int
        Memory settings ("actor", "critic", "model") applied at every addition, as a phase
        sets them.
    spread : dict of str to float
        The spread of a new variable's column per name: a state's clones draw its key value
        (x / w) from N(0, spread^2) (``n_clones`` per sample), an action's actor outputs from
        N(0, spread^2). Names not listed use ``state_spread`` and ``action_spread``.
    state_spread, action_spread : float
        The default spreads (key units, action units).
    n_clones : int
        Clones per sample of an added state (Section IV.A).
    owner : str, keyword-only
        What error messages name as the owner of a bad value.
    """

    pool: tuple[str, ...] = field(metadata=ranged(Items(Name(), non_empty=True, distinct=True)))
    assessment: str = field(default="try", metadata=ranged(Choice(ASSESSMENTS)))
    warmup: int = field(default=30, metadata=ranged(Int(low=1)))
    window: int = field(default=10, metadata=ranged(Int(low=3)))
    alpha: float = field(
        default=0.05, metadata=ranged(Real(low=0.0, high=1.0, low_inclusive=False))
    )
    try_episodes: int = field(default=20, metadata=ranged(Int(low=1)))
    score_episodes: int = field(default=5, metadata=ranged(Int(low=1)))
    max_tries: int = field(default=3, metadata=ranged(Int(low=1)))
    margin: float = field(default=0.05, metadata=ranged(Real(low=0.0)))
    min_relevance: float = field(default=0.1, metadata=ranged(Real(low=0.0, high=1.0)))
    forget: bool = field(default=False, metadata=ranged(Flag()))
    hold_episodes: int = field(default=3, metadata=ranged(Int(low=0)))
    exploration_interval: int | None = field(
        default=None, metadata=ranged(Int(low=1, optional=True))
    )
    k: dict[str, int] = field(
        default_factory=dict, metadata=ranged(Table(Int(low=1), keys=_MEMORIES))
    )
    capacity: dict[str, int] = field(
        default_factory=dict, metadata=ranged(Table(Int(low=1), keys=_MEMORIES))
    )
    spread: dict[str, float] = field(default_factory=dict, metadata=ranged(Table(Real(low=0.0))))
    state_spread: float = field(default=0.1, metadata=ranged(Real(low=0.0)))
    action_spread: float = field(default=1.0 / 30.0, metadata=ranged(Real(low=0.0)))
    n_clones: int = field(default=3, metadata=ranged(Int(low=1)))
    _: KW_ONLY
    owner: InitVar[str] = "AutoCurriculumConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
        limit = min(self.try_episodes, self.window)
        if self.score_episodes > limit:
            expected = f"an int <= min(try_episodes, window) = {limit}"
            fail("score_episodes", owner, expected, self.score_episodes)
        if self.hold_episodes >= self.try_episodes:
            expected = f"an int < try_episodes = {self.try_episodes} (a try must learn)"
            fail("hold_episodes", owner, expected, self.hold_episodes)
        for name, cap in self.capacity.items():
            if name in self.k and self.k[name] > cap:
                fail(f"k.{name}", owner, f"an int <= capacity.{name} = {cap}", self.k[name])

    def spread_of(self, name: str, *, is_state: bool) -> float:
        """The spread of variable ``name``'s new column (:attr:`spread` or the default)."""
        default = self.state_spread if is_state else self.action_spread
        return float(self.spread.get(name, default))
