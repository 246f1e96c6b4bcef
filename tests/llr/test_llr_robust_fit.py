"""The robustness switches of the local fit: tricube weights, the nearest-neighbour mode outside
the neighbours' box, and the conditioning guard. Each is checked against its definition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexhdp.llr import LLR, Rule
from flexhdp.llr._linalg import affine_fit, centred_fit
from flexhdp.llr._local_model import neighbour_weights
from flexhdp.llr.records import LINEAR, NEAREST, TRICUBE, UNIFORM
from flexhdp.llr.settings import EXTRAPOLATION_CODES, WEIGHTING_CODES

SETTINGS = settings(max_examples=25, deadline=None)


def test_the_codes_of_the_names() -> None:
    assert WEIGHTING_CODES == {"uniform": UNIFORM, "tricube": TRICUBE}
    assert EXTRAPOLATION_CODES == {"linear": LINEAR, "nearest": NEAREST}
    # every switch has codes of its own, so one given for the other is caught
    assert not set(WEIGHTING_CODES.values()) & set(EXTRAPOLATION_CODES.values())


def test_tricube_weights() -> None:
    dist = np.array([0.0, 0.5, 0.8, 1.6])
    got = neighbour_weights(dist, 4, TRICUBE) ** 2
    u = dist / 1.6
    np.testing.assert_allclose(got, (1 - u**3) ** 3, rtol=1e-15, atol=0)
    assert got[0] == 1.0 and got[-1] == 0.0  # LOESS: the k-th neighbour weighs 0
    np.testing.assert_array_equal(neighbour_weights(dist, 4, UNIFORM), np.ones(4))
    # all neighbours at distance 0: no radius, equal weights
    np.testing.assert_array_equal(neighbour_weights(np.zeros(3), 3, TRICUBE), np.ones(3))


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 5), m=st.integers(1, 3))
def test_weighted_fit_is_weighted_least_squares(seed: int, n: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    k = n + 1 + int(rng.integers(2, 20))
    x = rng.normal(size=(k, n)) * rng.uniform(0.1, 5, n)
    y = rng.normal(size=(k, m))
    sqrt_w = np.sqrt(rng.uniform(0.05, 1.0, k))
    a = np.hstack([x, np.ones((k, 1))]) * sqrt_w[:, None]
    want = np.linalg.lstsq(a, y * sqrt_w[:, None], rcond=None)[0].T
    # both are backward-stable solutions of a well-conditioned problem (a random design with
    # k >= n + 3 rows): they agree to a few thousand ulps of the coefficients
    np.testing.assert_allclose(affine_fit(x, y, 0.0, sqrt_w), want, rtol=1e-9, atol=1e-10)
    # the centred fit solves the same problem when nothing is truncated
    got = centred_fit(x, y, 0.0, sqrt_w, rng.uniform(0.2, 3, n), 1e12)
    np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-9)


def test_unit_weights_leave_the_fit_of_eq_10_bit_for_bit() -> None:
    """Multiplying by 1.0 is exact: the weighted code path with ones is the paper's fit."""
    rng = np.random.default_rng(4)
    x, y = rng.normal(size=(30, 4)), rng.normal(size=(30, 2))
    a = LLR(4, 2, k=30, capacity=100, scales=np.ones(4))
    b = LLR(4, 2, k=30, capacity=100, scales=np.ones(4), weighting="uniform")
    for xi, yi in zip(x, y, strict=True):
        a.add(xi, yi, rule=Rule.NEW_KEY)
        b.add(xi, yi, rule=Rule.NEW_KEY)
    q = rng.normal(size=4)
    np.testing.assert_array_equal(a.query(q).value, b.query(q).value)
    np.testing.assert_array_equal(a.query(q).jacobian, b.query(q).jacobian)


@pytest.mark.parametrize(
    "options",
    [
        {"weighting": "tricube"},
        {"max_condition": 1e6},
        {"weighting": "tricube", "max_condition": 1e6},
    ],
)
def test_an_affine_map_is_still_recovered(options: dict) -> None:
    """Any weights and any untruncated fit reproduce exactly affine data."""
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(2, 3)), rng.normal(size=2)
    llr = LLR(3, 2, k=12, capacity=200, scales=np.array([0.5, 2.0, 1.0]), **options)
    for _ in range(60):
        x = rng.uniform(-3, 3, 3)
        llr.add(x, a @ x + b, rule=Rule.NEW_KEY)
    for _ in range(5):
        xq = rng.uniform(-2, 2, 3)
        q = llr.query(xq)
        np.testing.assert_allclose(q.value, a @ xq + b, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(q.jacobian, a, rtol=1e-8, atol=1e-8)


def test_nearest_outside_the_neighbours_box_and_linear_inside() -> None:
    xs = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]])
    ys = xs @ np.array([2.0, -1.0]) + 3.0
    robust = LLR(2, 1, k=5, capacity=10, scales=np.ones(2), extrapolation="nearest")
    plain = LLR(2, 1, k=5, capacity=10, scales=np.ones(2))
    for x, y in zip(xs, ys, strict=True):
        robust.add(x, [y], rule=Rule.NEW_KEY)
        plain.add(x, [y], rule=Rule.NEW_KEY)
    inside = np.array([0.3, 0.6])
    np.testing.assert_array_equal(robust.query(inside).value, plain.query(inside).value)
    np.testing.assert_array_equal(robust.query(inside).jacobian, plain.query(inside).jacobian)
    outside = np.array([1.4, 0.9])  # beyond x0's range [0, 1]; nearest sample [1, 1]
    q = robust.query(outside)
    assert q.value[0] == ys[3]
    np.testing.assert_array_equal(q.jacobian, 0.0)
    np.testing.assert_allclose(plain.query(outside).value, [2.0 * 1.4 - 0.9 + 3.0])
    # the nearest value is saturated like any prediction
    clipped = LLR(
        2,
        1,
        k=5,
        capacity=10,
        scales=np.ones(2),
        extrapolation="nearest",
        output_bounds=[[-10.0, 4.0]],
    )
    for x, y in zip(xs, ys, strict=True):
        clipped.add(x, [y], rule=Rule.NEW_KEY)
    assert clipped.query(outside).value[0] == 4.0


def test_the_guard_gives_no_slope_along_a_direction_the_neighbours_do_not_span() -> None:
    """x1 varies by 1e-6 of its scale only: without the guard its slope is noise / 1e-6."""
    rng = np.random.default_rng(7)
    k = 20
    x = np.column_stack([rng.uniform(-1, 1, k), 0.3 + 1e-6 * rng.standard_normal(k)])
    y = (1.5 * x[:, 0] + 0.01 * rng.standard_normal(k))[:, None]
    plain = affine_fit(x, y, 0.0, np.ones(k))
    guarded = centred_fit(x, y, 0.0, np.ones(k), np.ones(2), 1e4)
    assert abs(plain[0, 1]) > 1e3  # the unidentifiable slope blows up
    # the kept singular direction is x0 up to the sample's tiny x0-x1 correlation, so the x1
    # slope is that correlation times 1.5 (here 8e-7), not noise / 1e-6
    assert abs(guarded[0, 1]) < 1e-3
    np.testing.assert_allclose(guarded[0, 0], 1.5, atol=0.02)
    # the guarded model still passes through the neighbours' mean
    np.testing.assert_allclose(
        guarded[0, :2] @ x.mean(axis=0) + guarded[0, 2], y.mean(), atol=1e-12
    )


def test_bad_settings_name_the_parameter() -> None:
    with pytest.raises(ValueError, match=r"weighting.*'uniform', 'tricube'.*'gauss'"):
        LLR(1, 1, k=1, capacity=2, scales=[1.0], weighting="gauss")
    with pytest.raises(ValueError, match=r"extrapolation.*'robust'"):
        LLR(1, 1, k=1, capacity=2, scales=[1.0], extrapolation="robust")
    with pytest.raises(ValueError, match=r"max_condition.*> 1.*1\.0"):
        LLR(1, 1, k=1, capacity=2, scales=[1.0], max_condition=1.0)
    llr = LLR(1, 1, k=1, capacity=2, scales=[1.0], max_condition=math.inf)
    assert llr.max_condition == math.inf and llr.weighting == "uniform"


def test_the_switches_survive_a_structural_change() -> None:
    rng = np.random.default_rng(0)
    llr = LLR(
        1,
        1,
        k=4,
        capacity=50,
        scales=[1.0],
        extrapolation="nearest",
        weighting="tricube",
        max_condition=1e5,
    )
    for _ in range(20):
        x = rng.uniform(-1, 1, 1)
        llr.add(x, [2.0 * x[0]], rule=Rule.NEW_KEY)
    llr.add_input("x1", scale=1.0, method="zero")
    assert (llr.weighting, llr.extrapolation, llr.max_condition) == ("tricube", "nearest", 1e5)
    q = llr.query(np.array([5.0, 0.0]))  # far outside: the nearest sample's value, no slope
    np.testing.assert_array_equal(q.jacobian, 0.0)
