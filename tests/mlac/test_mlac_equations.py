"""The pure functions of the MLAC step, each against numbers worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.mlac.equations import (
    model_sample_needed,
    policy_gradient,
    squared_norm,
    td_error,
    with_index,
)


def test_td_error_is_reward_plus_discounted_next_value_minus_value() -> None:
    assert td_error(-1.0, 0.5, 4.0, 3.0) == -1.0 + 0.5 * 4.0 - 3.0
    # the order of operations is r + gamma V' - V: (r + gamma V') first
    r, gamma, v_next, v_t = 1e16, 1.0, 1.0, 1e16
    assert td_error(r, gamma, v_next, v_t) == (r + gamma * v_next) - v_t == 0.0


def test_policy_gradient_by_hand() -> None:
    # g_j = rg_j + gamma sum_i dV_i G_ij
    g = policy_gradient(
        np.array([0.5, -1.0]),
        0.9,
        np.array([2.0, -3.0]),
        np.array([[1.0, 0.0], [0.5, 2.0]]),
    )
    np.testing.assert_array_equal(g, [0.5 + 0.9 * (2.0 - 1.5), -1.0 + 0.9 * (-6.0)])


def test_policy_gradient_takes_a_column_slice_of_the_jacobian() -> None:
    # the agent passes jacobian[:, n_m:], a non-contiguous view
    jac = np.array([[9.0, 1.0, 2.0], [9.0, 3.0, 4.0]])
    g = policy_gradient(np.zeros(2), 1.0, np.array([1.0, 10.0]), jac[:, 1:])
    np.testing.assert_array_equal(g, [31.0, 42.0])


def test_squared_norm() -> None:
    assert squared_norm(np.array([3.0, -4.0])) == 25.0
    assert squared_norm(np.zeros(0)) == 0.0


@pytest.mark.parametrize(
    ("error", "eps", "n", "k", "expected"),
    [
        ([0.0, 0.0], 1e-6, 2, 3, True),  # fewer than k samples: always
        ([0.0, 0.0], 1e-6, 3, 3, False),  # an exact prediction is not inserted
        ([1e-3, 0.0], 1e-6, 3, 3, False),  # ||e||^2 = eps: not above it
        ([1e-3, 1e-4], 1e-6, 3, 3, True),
    ],
)
def test_model_sample_needed(
    error: list[float], eps: float, n: int, k: int, expected: bool
) -> None:
    assert model_sample_needed(np.array(error), eps, n, k) is expected


def test_with_index_appends_without_changing_the_input() -> None:
    idx = np.array([4, 1, 7], dtype=np.int64)
    out = with_index(idx, 9)
    assert out.dtype == np.int64
    np.testing.assert_array_equal(out, [4, 1, 7, 9])
    np.testing.assert_array_equal(idx, [4, 1, 7])
