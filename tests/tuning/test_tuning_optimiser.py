"""GP + expected improvement on a cheap synthetic objective with a known optimum."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tuning_helpers import synthetic, synthetic_optimum

from flexhdp.tuning import Parameter, SearchSpace, tune_function
from flexhdp.tuning.optimiser import (
    optimiser_random_state,
    propose_expected_improvement,
    propose_random,
)

#: Budget of the convergence test: 30 evaluations, the first 5 random.
BUDGET, INITIAL = 30, 5
#: Its seeds (disjoint from the seeds 1000-1199 its margins come from), how close to the
#: integer-constrained optimum (-0.432) a run must end, and how many runs must get that close.
CONVERGENCE_SEEDS, TOLERANCE, MIN_CLOSE = range(8), 1.5, 4


@pytest.mark.slow
def test_gets_close_to_the_known_optimum_within_the_budget(tmp_path, synthetic_space):
    """Over 8 seeds, expected improvement gets close to the optimum within 30 evaluations.

    The Gaussian-process fit runs through BLAS/LAPACK, whose results differ in the last bits
    across CPUs; a different fit proposes a different point, after which the run goes its own
    way. Which basin one seed ends in (x2 = 2, 3, 12 or 13, all near-optimal) and how close it
    gets are therefore not reproducible across machines, and the test asserts a count over
    ``n = 8`` runs (seeds 0-7). One run takes about 22 s (19-27 s), so the test (about 3 min)
    is marked slow.

    Measured distribution (seeds 1000-1199, 200 runs): the gap between the integer-constrained
    optimum and the best value after 30 evaluations has quantiles 5 %: 0.015, 25 %: 0.045,
    50 %: 0.13, 75 %: 0.29, 90 %: 0.72, 95 %: 1.20, 99 %: 2.3, max 23 (one run stuck at the x3
    bound). It is below 1.5 in 190 of 200 runs (p = 0.95; one-sided 99 % Clopper-Pearson lower
    bound 0.90). The best x2 was 2 in 115 runs, 12 in 44, 3 in 28, 13 in 11 and 11 in 2 (12 is
    the integer-constrained optimum, 2 is 0.03 worse, 3 and 13 are 0.2 worse).

    Assertion: at least 4 of the 8 runs end within 1.5 of the optimum. The count is
    Binomial(8, p): P(count < 4) is 2e-5 at p = 0.95, 4e-4 at the lower bound 0.90 and 5e-5
    under the beta-binomial posterior predictive (uniform prior on p); a bootstrap of 2,000,000
    sets of 8 runs drawn from the 200 gives 1e-5. Random search with the same 30 evaluations
    gets within 1.5 in 10 % of runs (20,000 simulated), so it passes this test with probability
    0.006: the test shows that the Gaussian process guides the search. (The gain of the best
    value over the 5 random points is not asserted: it measures how lucky the random phase was
    as much as the optimiser; its 5 % quantile is 2.8.)
    """
    optimum = synthetic_optimum()
    gaps = []
    for seed in CONVERGENCE_SEEDS:
        result = tune_function(
            synthetic,
            synthetic_space,
            tmp_path / f"seed-{seed}",
            evaluations=BUDGET,
            initial=INITIAL,
            seed=seed,
        )
        assert [r.source for r in result.records] == ["random"] * INITIAL + [
            "expected-improvement"
        ] * (BUDGET - INITIAL)
        best = result.best
        assert best is not None and isinstance(best.params["x2"], int)
        assert best.objective == synthetic(best.params)
        assert best.objective == max(r.objective for r in result.records)
        gaps.append(optimum - best.objective)
    assert sum(gap < TOLERANCE for gap in gaps) >= MIN_CLOSE, np.round(gaps, 3)


def test_proposals_are_pure_functions_of_history_seed_and_index(synthetic_space):
    observed = [propose_random(synthetic_space, optimiser_random_state(0, i)) for i in range(6)]
    values = [synthetic(p) for p in observed]
    a = propose_expected_improvement(
        synthetic_space, observed, values, optimiser_random_state(0, 6)
    )
    b = propose_expected_improvement(
        synthetic_space, observed, values, optimiser_random_state(0, 6)
    )
    c = propose_expected_improvement(
        synthetic_space, observed, values, optimiser_random_state(1, 6)
    )
    assert a == b
    assert a != c
    assert propose_random(synthetic_space, optimiser_random_state(0, 1)) == observed[1]
    for p in (a, c):
        synthetic_space.check_params(p)  # inside the bounds, integers are ints


def test_failed_evaluations_count_as_the_worst_seen(synthetic_space):
    observed = [propose_random(synthetic_space, optimiser_random_state(5, i)) for i in range(6)]
    values = [synthetic(p) for p in observed]
    # The best point failed: the GP must not be drawn to it as if it were good.
    best = int(np.argmax(values))
    failed = list(values)
    failed[best] = -math.inf
    proposal = propose_expected_improvement(
        synthetic_space, observed, failed, optimiser_random_state(5, 6)
    )
    synthetic_space.check_params(proposal)
    # With every evaluation failed there is nothing to model: a random point.
    all_failed = propose_expected_improvement(
        synthetic_space, observed, [-math.inf] * 6, optimiser_random_state(5, 6)
    )
    assert all_failed == propose_random(synthetic_space, optimiser_random_state(5, 6))
    with pytest.raises(ValueError, match="one value per observed point"):
        propose_expected_improvement(
            synthetic_space, observed, values[:2], optimiser_random_state(5, 6)
        )


def test_a_repeated_proposal_is_replaced_on_a_tiny_integer_space():
    space = SearchSpace((Parameter("k", ("k",), 1, 3, "int"),))
    observed = [{"k": 1}, {"k": 2}]
    values = [-1.0, 0.0]
    seen = set()
    for i in range(6):
        seen.add(
            propose_expected_improvement(space, observed, values, optimiser_random_state(0, i))["k"]
        )
    # k = 3 is the only unseen point; EI or the redraw must reach it.
    assert 3 in seen
