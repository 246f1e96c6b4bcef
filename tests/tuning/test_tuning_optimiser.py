"""GP + expected improvement on a cheap synthetic objective with a known optimum."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tuning_helpers import synthetic, synthetic_optimum

from flexhdp.tuning import tune_function
from flexhdp.tuning.optimiser import (
    optimiser_random_state,
    propose_expected_improvement,
    propose_random,
)

#: Budget and tolerance of the convergence test: 30 evaluations (5 random), seed 3; the best
#: value must be within 1.5 of the integer-constrained optimum (-0.432). The objective spans
#: about [-330, -0.43] and the random points of this seed reach -7 at best. Over seeds 0-7 the
#: best after 30 evaluations was -0.47 to -1.87 (6 of 8 within 0.5 of the optimum).
BUDGET, INITIAL, TOLERANCE = 30, 5, 1.5


def test_gets_close_to_the_known_optimum_within_the_budget(tmp_path, synthetic_space):
    result = tune_function(
        synthetic, synthetic_space, tmp_path, evaluations=BUDGET, initial=INITIAL, seed=3
    )
    assert len(result.records) == BUDGET
    best = result.best
    assert best is not None
    assert best.objective >= synthetic_optimum() - TOLERANCE
    assert isinstance(best.params["x2"], int) and best.params["x2"] in (2, 3)
    assert 1e-3 < best.params["x3"] < 1e-2  # the log-scale bowl at 3e-3
    # Expected improvement beats the random phase by a wide margin.
    assert best.objective > max(r.objective for r in result.records[:INITIAL]) + 5.0
    assert [r.source for r in result.records[:INITIAL]] == ["random"] * INITIAL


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
    from flexhdp.tuning import Parameter, SearchSpace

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
