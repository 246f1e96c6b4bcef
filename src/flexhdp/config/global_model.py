"""The ``[agent.global_model]`` table: a parametric plant model in place of the LLR one.

The paper's plant model is a third LLR memory, emptied at every expansion and refilled during
hold episodes (Section IV.B). Its future work suggests a parametric, global approximator that
keeps what it knew when the agent gains a variable (Section VII). With this table the agent's
plant model is recursive least squares on a feature basis of its inputs
(:class:`flexhdp.mlac.global_model.GlobalPlantModel`)::

    [agent.global_model]
    basis = "quadratic"   # or "linear"
    forgetting = 1.0      # RLS forgetting factor in (0, 1]
    prior = 1e3           # initial covariance of every weight, P_0 = prior I

Left out (every paper preset), the plant model is the LLR memory of ``[agent.model]``.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, InitVar, dataclass, field

from flexhdp.config._ranges import Choice, Real, check_fields, ranged

__all__ = ["GLOBAL_BASES", "GlobalModelConfig"]

GLOBAL_BASES: tuple[str, ...] = ("linear", "quadratic")
"""The feature bases: [x, 1], or [x, x_i x_j (i <= j), 1], of the scaled inputs x / w."""


@dataclass(frozen=True)
class GlobalModelConfig:
    """The recursive-least-squares plant model's basis, forgetting and prior.

    Parameters
    ----------
    basis : {"linear", "quadratic"}
        Features of the scaled inputs x / w (the keys' scales of ``[agent] scales``): affine, or
        affine plus every product of two inputs.
    forgetting : float
        RLS forgetting factor lambda in (0, 1]: the weight of a sample n steps old is lambda^n
        (1: no forgetting, ordinary least squares over every sample).
    prior : float
        The initial covariance of every weight, ``P_0 = prior I`` (> 0): large is a weak prior
        towards zero weights. A weight a new variable brings starts from it too.
    owner : str, keyword-only
        What error messages name as the owner of a bad value.
    """

    basis: str = field(default="quadratic", metadata=ranged(Choice(GLOBAL_BASES)))
    forgetting: float = field(
        default=1.0, metadata=ranged(Real(low=0.0, high=1.0, low_inclusive=False))
    )
    prior: float = field(default=1e3, metadata=ranged(Real(low=0.0, low_inclusive=False)))
    _: KW_ONLY
    owner: InitVar[str] = "GlobalModelConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
