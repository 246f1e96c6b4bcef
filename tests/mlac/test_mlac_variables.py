"""The index masks of an active variable set (Section IV.A): indices, model inputs, predictions."""

from __future__ import annotations

import numpy as np
import pytest
from _mlac_helpers import make_config, make_task

from flexhdp.mlac.variables import ActiveVariables, check_known, model_states, scales


def test_indices_limits_and_spreads() -> None:
    v = ActiveVariables.of(make_task(), make_config(), ["v", "p"], ["b"])
    np.testing.assert_array_equal(v.s_idx, [1, 0])
    np.testing.assert_array_equal(v.a_idx, [1])
    # the toy task's rate_of is {p: v}: the incremental model sees the rate v only
    np.testing.assert_array_equal(v.m_idx, [1])
    assert v.n_model_states == 1
    np.testing.assert_array_equal((v.a_low, v.a_high, v.a_center), ([-0.5], [0.5], [0.0]))
    np.testing.assert_allclose(v.sigma_init, [0.5 / 30])
    np.testing.assert_allclose(v.a_half, [0.5])


def test_model_inputs_rates_or_states() -> None:
    task = make_task()
    assert model_states(["p", "v"], task, "rates") == ["v"]
    assert model_states(["p", "v"], task, "states") == ["p", "v"]
    v = ActiveVariables.of(task, make_config(model_inputs="states"), ["p", "v"], ["u"])
    np.testing.assert_array_equal(v.m_idx, [0, 1])


def test_full_action_and_model_input() -> None:
    v = ActiveVariables.of(make_task(), make_config(), ["p", "v"], ["b"])
    np.testing.assert_array_equal(v.full_action(np.array([0.25])), [0.0, 0.25])
    s_t = np.array([0.3, -0.2, 0.7])
    x1 = v.model_input(s_t, np.array([0.1]))
    np.testing.assert_array_equal(x1, [-0.2, 0.1])
    x2 = v.model_input(s_t, np.array([0.4]))
    assert x1[1] == 0.1  # a new array per call
    np.testing.assert_array_equal(x2, [-0.2, 0.4])


def test_next_state_saturates_the_increment_and_wraps() -> None:
    task = make_task()
    plain = ActiveVariables.of(task, make_config(), ["p", "v"], ["u"])
    np.testing.assert_allclose(
        plain.next_state(np.array([0.5, 0.1]), np.array([0.8, -0.1])), [1.3, 0.0]
    )
    bounded = ActiveVariables.of(
        task, make_config(model_bounds={"p": (-0.1, 0.2)}), ["p", "v"], ["u"]
    )
    assert bounded.bounded and not plain.bounded
    np.testing.assert_allclose(
        bounded.next_state(np.array([0.5, 0.1]), np.array([0.8, -5.0])), [0.7, -4.9]
    )
    # p with period 2: 0.5 + 0.8 = 1.3 is wrapped to -0.7
    periodic = ActiveVariables.of(task, make_config(periodic={"p": 2.0}), ["p", "v"], ["u"])
    np.testing.assert_allclose(
        periodic.next_state(np.array([0.5, 0.1]), np.array([0.8, -0.1])), [-0.7, 0.0]
    )
    d = np.array([-1.5, 3.0])
    assert periodic.wrap(d) is d  # in place
    np.testing.assert_allclose(d, [0.5, 3.0])


def test_checks_name_the_parameter() -> None:
    unknown = r"^The 'actions' parameter of MLACAgent must be one of the environment's actions"
    with pytest.raises(ValueError, match=unknown + r" \(u, b\)\. Got 'q' instead\.$"):
        check_known("q", ("u", "b"), "actions", "action")
    check_known("u", ("u", "b"), "actions", "action")
    with pytest.raises(ValueError, match=r"'agent.scales' parameter .*\(none for q, r\)"):
        scales(make_config(), ["p", "q", "r"])
    np.testing.assert_array_equal(scales(make_config(scales={"p": 2.0}), ["p"]), [2.0])
