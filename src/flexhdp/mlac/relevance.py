"""A cheap relevance signal for candidate variables: the TD error's correlation with them.

Paper Section VII asks for "a heuristic that quickly assesses the effect of a new variable". The
critic's TD error delta_t is what the active variables fail to explain: a variable the agent
does not see, but whose excursions coincide with large TD errors, is a candidate worth adding.
Over the steps of the last episodes,

    relevance(v) = | Spearman rho( |delta_t|, |v_t - median(v)| ) |,

computed from the full state the environment returns, which holds the inactive variables too.
A variable that does not vary (an inactive action is sent as 0; a pitch that nothing excites
stays 0) has no evidence: its relevance is 0. Ranks make the signal indifferent to units and
to the rare diverged step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["candidate_relevance", "td_relevance"]


def td_relevance(
    td_errors: NDArray[np.float64],
    values: Mapping[str, NDArray[np.float64]],
) -> dict[str, float]:
    """The relevance of each variable of ``values`` to the TD errors.

    Parameters
    ----------
    td_errors : ndarray, shape (n,)
        TD errors delta_t of n steps (NaN where the critic did not learn: skipped).
    values : mapping of str to ndarray, shape (n,)
        Each candidate variable's value at the same steps.

    Returns
    -------
    dict of str to float
        |Spearman rho| in [0, 1] per name; 0 where the variable or the TD error is constant,
        or fewer than 3 steps are finite.
    """
    from scipy import stats  # here, not at import: scipy.stats takes a second to import

    delta = np.abs(np.asarray(td_errors, dtype=np.float64))
    keep = np.isfinite(delta)
    out: dict[str, float] = {}
    for name, v in values.items():
        x = np.asarray(v, dtype=np.float64)
        ok = keep & np.isfinite(x)
        d, x = delta[ok], x[ok]
        if x.shape[0] < 3 or np.ptp(x) == 0.0 or np.ptp(d) == 0.0:
            out[name] = 0.0
            continue
        rho = stats.spearmanr(d, np.abs(x - np.median(x))).statistic
        out[name] = 0.0 if not np.isfinite(rho) else float(abs(rho))
    return out


def candidate_relevance(relevance: Mapping[str, float], candidate: Sequence[str]) -> float:
    """A candidate's relevance: the largest of its variables'."""
    return max((relevance.get(name, 0.0) for name in candidate), default=0.0)
