"""The ``[agent.imagination]`` table: Dyna-style imagined transitions through the plant model.

The agent's plant model predicts the next state of any state and action; after each real
learning step the agent can learn from transitions it imagines around the visited state
(:mod:`flexhdp.mlac.imagination`, Sutton's Dyna)::

    [agent.imagination]
    per_step = 4             # imagined transitions after each real learning step (0: off)
    spread = 0.1             # std of s~ - s_t, in key units (times each state's scale w)
    spread_by_state = {}     # per-state spreads in key units, e.g. {theta = 0.05}
    start_episode = 1        # the first (1-based) episode that imagines
    learn = "actor_critic"   # which memories learn from them: "actor_critic", "critic", "actor"
    at_target = 0            # further imagined transitions around the reward's target state

Left out (every preset before it), the agent learns from its real transitions only.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, InitVar, dataclass, field

from flexhdp.config._ranges import Choice, Int, Real, Table, check_fields, ranged

__all__ = ["IMAGINATION_LEARNERS", "ImaginationConfig"]

IMAGINATION_LEARNERS: tuple[str, ...] = ("actor_critic", "critic", "actor")
"""Which memories an imagined transition updates: both, the critic only, the actor only."""

_SPREAD = Real(low=0.0)


@dataclass(frozen=True)
class ImaginationConfig:
    """How many imagined transitions follow a real step, how far from it, and who learns.

    Parameters
    ----------
    per_step : int
        Imagined transitions after each real learning step (>= 0; 0: none, as with no table).
    spread : float
        The standard deviation of each imagined state around the visited one, in key units:
        s~_i = s_t,i + N(0, (spread_i w_i)^2) with w_i the state's scale of ``[agent] scales``
        (>= 0). The same for every active state not in ``spread_by_state``.
    spread_by_state : dict of str to float
        The spread of the states named, in key units (>= 0); the names must be states of the
        environment (checked when the agent is built).
    start_episode : int
        The first (1-based) episode whose steps imagine (>= 1): the plant model first learns
        from real transitions only.
    learn : {"actor_critic", "critic", "actor"}
        Which memories an imagined transition updates.
    at_target : int or None
        Further imagined transitions after each real step, drawn with the same spreads around
        the reward's target state (its ``s_desired``) instead of the visited one (>= 0; None
        or 0: none). A greedy policy comes to rest near the target, where the exploring
        trajectories seldom are.
    owner : str, keyword-only
        What error messages name as the owner of a bad value.
    """

    per_step: int = field(default=1, metadata=ranged(Int(low=0)))
    spread: float = field(default=0.1, metadata=ranged(_SPREAD))
    spread_by_state: dict[str, float] = field(default_factory=dict, metadata=ranged(Table(_SPREAD)))
    start_episode: int = field(default=1, metadata=ranged(Int(low=1)))
    learn: str = field(default="actor_critic", metadata=ranged(Choice(IMAGINATION_LEARNERS)))
    # Last, and omitted from the dict form when None, so that the tables before it keep their
    # dict and study fingerprints.
    at_target: int | None = field(default=None, metadata=ranged(Int(low=0, optional=True)))
    _: KW_ONLY
    owner: InitVar[str] = "ImaginationConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)

    @property
    def active(self) -> bool:
        """Whether any transition is imagined (``per_step`` or ``at_target`` > 0)."""
        return self.per_step > 0 or bool(self.at_target)
