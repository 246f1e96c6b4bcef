"""The stall test of the automatic curriculum: has learning stopped improving?

Paper Section VII asks for an algorithm that "is able to know when it is not improving anymore".
The test is Kendall's rank correlation between the last ``window`` episode returns and their
episode numbers, one-sided (Mann-Kendall's trend test, :func:`scipy.stats.kendalltau` with
``alternative="greater"``):

    stalled  <=>  p(tau > 0) >= alpha.

Ranks make it indifferent to the scale of the returns and to the rare diverged episode whose
return is thousands of times the typical one; a steady climb of ``window`` returns is
significant at ``alpha = 0.05`` from ``window = 4`` on (exact p = 1 / window!), a flat or falling
stretch is not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from flexhdp._validation import check_real, fail

__all__ = ["StallTest", "stall_test"]


@dataclass(frozen=True)
class StallTest:
    """The outcome of :func:`stall_test`.

    Attributes
    ----------
    stalled : bool
        Whether the returns show no significant upward trend.
    tau : float
        Kendall's tau of the returns against the episode numbers (0 for constant returns).
    p_value : float
        One-sided p-value of tau > 0 (1 for constant returns).
    """

    stalled: bool
    tau: float
    p_value: float


def stall_test(returns: ArrayLike, alpha: float = 0.05) -> StallTest:
    """Test the returns of consecutive episodes for an upward trend.

    Parameters
    ----------
    returns : array_like, shape (n,)
        The last n >= 3 episode returns, oldest first (finite).
    alpha : float, default 0.05
        The level in (0, 1).

    Returns
    -------
    StallTest

    Examples
    --------
    >>> stall_test([-900.0, -700.0, -500.0, -300.0, -200.0, -150.0]).stalled
    False
    >>> stall_test([-150.0, -160.0, -140.0, -155.0, -150.0, -145.0]).stalled
    True
    """
    y = np.asarray(returns, dtype=np.float64)
    owner = "stall_test"
    if y.ndim != 1 or y.shape[0] < 3 or not np.all(np.isfinite(y)):
        fail("returns", owner, "a 1-D array of at least 3 finite returns", y.tolist())
    check_real(alpha, "alpha", owner, low=0.0, high=1.0, low_inclusive=False, high_inclusive=False)
    if np.all(y == y[0]):
        return StallTest(stalled=True, tau=0.0, p_value=1.0)
    from scipy import stats  # here, not at import: scipy.stats takes a second to import

    result = stats.kendalltau(np.arange(y.shape[0]), y, alternative="greater")
    tau, p = float(result.statistic), float(result.pvalue)
    return StallTest(stalled=bool(p >= alpha), tau=tau, p_value=p)
