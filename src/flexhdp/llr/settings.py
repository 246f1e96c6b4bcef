"""The settings of an LLR: k, the capacity, the insertion tolerance and the fit's switches.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

:class:`Settings` is the part of an :class:`~flexhdp.llr.LLR` that holds them, checked once:
at construction, and when k, the capacity or the tolerance is set. The LLR turns them, with its
variables, into the kernels' records (:mod:`flexhdp.llr.records`); the names of the fit's
switches map to the records' codes here, in :data:`WEIGHTING_CODES` and
:data:`EXTRAPOLATION_CODES`.
"""

from __future__ import annotations

import math

from flexhdp._validation import check_choice, check_int, check_real, fail
from flexhdp.llr.records import LINEAR, NEAREST, TRICUBE, UNIFORM

__all__ = ["EXTRAPOLATIONS", "EXTRAPOLATION_CODES", "WEIGHTINGS", "WEIGHTING_CODES", "Settings"]

#: The fit's weightings and extrapolations by name, and their codes in the kernels' records.
WEIGHTING_CODES = {"uniform": UNIFORM, "tricube": TRICUBE}
EXTRAPOLATION_CODES = {"linear": LINEAR, "nearest": NEAREST}
WEIGHTINGS = tuple(WEIGHTING_CODES)
EXTRAPOLATIONS = tuple(EXTRAPOLATION_CODES)
#: What a query does with fewer than k samples: return zeros ([P]), or fit those there are.
FEWER_THAN_K = ("zero", "fit")

_OWNER = "LLR"


class Settings:
    """The checked settings of one LLR (parameters as :class:`~flexhdp.llr.LLR`'s).

    Read them as attributes; change k, the capacity and the tolerance through the ``set_``
    methods, which check the value (the others are fixed at construction).
    """

    def __init__(
        self,
        *,
        k: int,
        capacity: int,
        tolerance: float,
        ridge: float,
        weighting: str,
        extrapolation: str,
        max_condition: float,
        fewer_than_k: str,
    ) -> None:
        self.k = check_int(k, "k", _OWNER, low=1)
        self.capacity = check_int(capacity, "capacity", _OWNER, low=1)
        if self.capacity < self.k:
            fail("capacity", _OWNER, f"an int >= k = {self.k}", capacity)
        self.tolerance = check_real(tolerance, "tolerance", _OWNER, low=0.0)
        self.ridge = check_real(ridge, "ridge", _OWNER, low=0.0)
        self.weighting = check_choice(weighting, "weighting", _OWNER, WEIGHTINGS)
        self.extrapolation = check_choice(extrapolation, "extrapolation", _OWNER, EXTRAPOLATIONS)
        self.max_condition = check_real(
            max_condition, "max_condition", _OWNER, low=1.0, low_inclusive=False, allow_inf=True
        )
        self.fewer_than_k = check_choice(fewer_than_k, "fewer_than_k", _OWNER, FEWER_THAN_K)

    def set_k(self, value: int) -> None:
        """Set k (an int in [1, capacity])."""
        v = check_int(value, "k", _OWNER, low=1)
        if v > self.capacity:
            fail("k", _OWNER, f"an int in [1, capacity = {self.capacity}]", value)
        self.k = v

    def set_capacity(self, value: int) -> None:
        """Set the capacity (an int >= k)."""
        v = check_int(value, "capacity", _OWNER, low=1)
        if v < self.k:
            fail("capacity", _OWNER, f"an int >= k = {self.k}", value)
        self.capacity = v

    def set_tolerance(self, value: float) -> None:
        """Set the tolerance (a finite real >= 0)."""
        self.tolerance = check_real(value, "tolerance", _OWNER, low=0.0)

    def effective_tolerance(self, n_features: int) -> float:
        """``tolerance * sqrt(n_features)``, the tolerance rule's threshold on the mean
        neighbour distance ([P] Sec. III.D)."""
        return self.tolerance * math.sqrt(n_features)

    @property
    def weighting_code(self) -> int:
        """The weighting's code in the fit's record."""
        return WEIGHTING_CODES[self.weighting]

    @property
    def extrapolation_code(self) -> int:
        """The extrapolation's code in the fit's record."""
        return EXTRAPOLATION_CODES[self.extrapolation]
