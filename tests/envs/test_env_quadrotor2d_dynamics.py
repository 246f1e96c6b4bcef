"""The plant against the verification facts of spec quadrotor_plant.md §8 (items 1-8)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexhdp.envs.quadrotor2d_dynamics import (
    CL_TABLE,
    _lift_coefficient,
    derivative,
    derivative_kernel,
    rotor_speeds,
    step,
    step_kernel,
)
from flexhdp.envs.quadrotor2d_params import Quadrotor2DParams

P = Quadrotor2DParams()
P_NO_FLAP = Quadrotor2DParams(blade_flapping=False)
P_RK4 = Quadrotor2DParams(integrator="rk4")
S_HOVER = np.array([0.0, -10.0, 0.0, 0.0, 0.0, 0.0])
S0 = np.array([0.0, -9.0, 0.0, 0.0, 0.0, 0.0])
ZERO = np.zeros(2)


def rollout(s: np.ndarray, a: tuple[float, float], n: int, params: Quadrotor2DParams) -> np.ndarray:
    for _ in range(n):
        s = step(s, a, params)
    return s


# -- fact 1: hover is an equilibrium ------------------------------------------------------------
@pytest.mark.parametrize(("x", "z"), [(0.0, -10.0), (3.0, -9.0), (-120.0, -0.5), (1e3, -24.9)])
def test_hover_is_an_equilibrium_anywhere(x: float, z: float) -> None:
    f = derivative([x, z, 0, 0, 0, 0], ZERO, P)
    np.testing.assert_allclose(f, 0.0, atol=1e-12)


def test_state_stays_at_start_with_zero_action() -> None:
    for params in (P, P_RK4, P_NO_FLAP):
        s = rollout(S0, (0.0, 0.0), 500, params)
        np.testing.assert_allclose(s, S0, atol=1e-9)


# -- fact 2: rotor speeds -------------------------------------------------------------------------
def test_rotor_speeds() -> None:
    np.testing.assert_allclose(rotor_speeds((0, 0), P), 1922.547, atol=5e-4)
    np.testing.assert_allclose(rotor_speeds((1, 0), P), 3400.0, atol=1e-9)
    np.testing.assert_allclose(rotor_speeds((-1, 0), P), 445.095, atol=5e-4)
    w = rotor_speeds((1, 0.3), P)
    np.testing.assert_allclose(w[[0, 1, 3]], 3400.0, atol=1e-9)
    assert w[2] == pytest.approx(2956.764, abs=5e-4)
    # Unsaturated value of rotor 1 at (1, 0.3): 3843 RPM, clipped to the 3400 RPM limit.
    assert P.omega_lift_off + 1.3 * P.kappa == pytest.approx(3843.2, abs=0.1)


def test_rotor_saturation_at_both_limits() -> None:
    w = rotor_speeds((-2.0, 0.0), P)
    np.testing.assert_array_equal(w, 0.0)
    w = rotor_speeds((5.0, 0.5), P)
    np.testing.assert_array_equal(w, 3400.0)
    w = rotor_speeds((0.0, 2.0), P)
    assert w[0] == 3400.0 and w[2] == 0.0
    assert w[1] == w[3] == pytest.approx(P.omega_lift_off)


# -- fact 3: vertical acceleration ----------------------------------------------------------------
@pytest.mark.parametrize(("a1", "zdd"), [(-1.0, 9.281031), (1.0, -20.864103), (0.1, -1.565172)])
def test_vertical_acceleration(a1: float, zdd: float) -> None:
    f = derivative(S_HOVER, (a1, 0.0), P)
    assert f[3] == pytest.approx(zdd, abs=5e-7)
    np.testing.assert_allclose(f[[0, 1, 2, 4, 5]], 0.0, atol=1e-12)


@pytest.mark.parametrize("a1", np.linspace(-1.0, 1.0, 9))
def test_vertical_acceleration_formula(a1: float) -> None:
    w = P.omega_lift_off + P.kappa * a1
    expected = P.gravity * (1.0 - (w / P.omega_lift_off) ** 2)
    assert derivative(S_HOVER, (a1, 0.0), P)[3] == pytest.approx(expected, rel=1e-12, abs=1e-12)


# -- fact 4: pitch authority ----------------------------------------------------------------------
@pytest.mark.parametrize("a2", [-0.3, -0.2, -0.05, 0.0, 0.01, 0.1, 0.3])
def test_pitch_authority_is_linear(a2: float) -> None:
    gain = 4 * P.arm_length * P.k_T * P.omega_lift_off * P.kappa / P.inertia_yy
    assert gain == pytest.approx(211.0159, abs=5e-5)
    f = derivative(S_HOVER, (0.0, a2), P)
    assert f[5] == pytest.approx(gain * a2, rel=1e-12, abs=1e-12)
    # Collective thrust rises by 2 k_T (kappa a2)^2.
    expected_zdd = -2 * P.k_T * (P.kappa * a2) ** 2 / P.mass
    assert f[3] == pytest.approx(expected_zdd, rel=1e-9, abs=1e-12)


def test_pitch_authority_numbers() -> None:
    assert derivative(S_HOVER, (0, 0.3), P)[5] == pytest.approx(63.3048, abs=5e-5)
    assert derivative(S_HOVER, (0, -0.3), P)[5] == pytest.approx(-63.3048, abs=5e-5)
    assert derivative(S_HOVER, (0, 0.1), P)[3] == pytest.approx(-0.028958, abs=5e-7)


# -- fact 5: attitude coupling --------------------------------------------------------------------
def test_attitude_coupling() -> None:
    f = derivative([0, -10, 0, 0, 0.1, 0], ZERO, P)
    assert f[2] == pytest.approx(-0.979031, abs=5e-7)
    assert f[2] == pytest.approx(-P.gravity * math.sin(0.1), rel=1e-12)
    assert f[3] == pytest.approx(0.048992, abs=5e-7)


# -- fact 6: aerodynamics -------------------------------------------------------------------------
def test_forward_flight_with_and_without_flapping() -> None:
    s = [0, -10, 2.0, 0, 0, 0]
    f = derivative(s, ZERO, P)
    assert f[2] == pytest.approx(-0.319540, abs=5e-7)
    assert f[3] == pytest.approx(-0.071996, abs=5e-7)
    assert f[5] == pytest.approx(0.155140, abs=5e-7)
    g = derivative(s, ZERO, P_NO_FLAP)
    assert g[2] == pytest.approx(-0.233333, abs=5e-7)
    assert g[5] == 0.0
    # Flapping changes only the longitudinal force and the pitch moment.
    assert g[3] == pytest.approx(f[3], abs=1e-12)


@pytest.mark.parametrize(("zdot", "zdd"), [(2.0, -1.985994), (-2.0, 1.842003)])
def test_vertical_flight(zdot: float, zdd: float) -> None:
    f = derivative([0, -10, 0, zdot, 0, 0], ZERO, P)
    assert f[3] == pytest.approx(zdd, abs=5e-7)
    assert f[2] == pytest.approx(0.0, abs=1e-12)


def test_pitch_rate_damping() -> None:
    f = derivative([0, -10, 0, 0, 0, 1.0], ZERO, P)
    assert f[5] == pytest.approx(-1.029698, abs=5e-7)
    # Spec §4.3: the thrust-ratio law damps pitch rate by about -0.1 l^2 T q, T per rotor.
    approx = -0.1 * P.arm_length**2 * (P.mass * P.gravity / 4) / P.inertia_yy
    assert f[5] == pytest.approx(approx, rel=1e-4)


def test_zero_speed_guard_and_continuity() -> None:
    # V = 0 would be 0/0 in the drag direction; the force must vanish instead.
    f0 = derivative([0, -10, 0, 0, 0.3, 0], (0.2, 0.1), P)
    assert np.all(np.isfinite(f0))
    # Tiny airspeeds (below the 0.01 m/s angle-of-attack threshold) change the result smoothly.
    for v in (1e-300, 1e-12, 1e-8):
        fv = derivative([0, -10, v, -v, 0.3, 0], (0.2, 0.1), P)
        assert np.all(np.isfinite(fv))
        np.testing.assert_allclose(fv[2:], f0[2:], atol=1e-6)
    fv = derivative([0, -10, 0.005, -0.005, 0.3, 0], (0.2, 0.1), P)
    assert np.all(np.isfinite(fv))


def test_lift_coefficient_table_interpolation() -> None:
    angles = np.radians(np.linspace(0.0, 90.0, 271))
    table_angles = np.radians(np.arange(0.0, 92.0, 2.0))
    expected = np.interp(angles, table_angles, CL_TABLE)
    got = np.array([_lift_coefficient(x) for x in angles])
    np.testing.assert_allclose(got, expected, atol=1e-14)
    assert _lift_coefficient(math.radians(6.0)) == pytest.approx(0.60)
    assert _lift_coefficient(math.radians(5.0)) == pytest.approx(0.50)


def test_body_lift_is_perpendicular_to_airspeed() -> None:
    # Rotors off, flapping off, theta = 0: only drag, lift and gravity act. Drag is along
    # -(u, w); removing it must leave a force perpendicular to (u, w).
    # With a 4000 RPM limit, kappa = omega_lo and a1 = -1 stops every rotor.
    p = Quadrotor2DParams(blade_flapping=False, rotor_speed_max=4000.0)
    np.testing.assert_array_equal(rotor_speeds((-1.0, 0.0), p), 0.0)
    u, w = 3.0, -1.2  # alpha = -21.8 deg, inside the lift range
    f = derivative([0, -10, u, w, 0, 0], (-1.0, 0.0), p)
    fx = f[2] * p.mass
    fz = (f[3] - p.gravity) * p.mass
    v = math.hypot(u, w)
    alpha = math.asin(w / v)
    drag = (1.25 - 0.75 * math.cos(2 * alpha)) * p.air_density * v**2 * p.body_area
    lx, lz = fx + drag * u / v, fz + drag * w / v
    assert abs(lx * u + lz * w) < 1e-12
    assert math.hypot(lx, lz) > 1e-3


def test_pitch_is_not_wrapped() -> None:
    s = np.array([0, -10, 0, 0, math.pi - 0.01, 2.0])
    s1 = step(s, ZERO, P)
    assert s1[4] == pytest.approx(math.pi - 0.01 + 0.02 * 2.0, abs=1e-15)
    assert s1[4] > math.pi


# -- fact 7: Euler and RK4 over a few steps -------------------------------------------------------
def test_one_euler_step_full_thrust() -> None:
    s = step(S0, (1.0, 0.0), P)
    assert s[3] == pytest.approx(-0.417282, abs=5e-7)
    assert s[1] == -9.0  # explicit Euler: position lags by one step


def test_fifty_euler_and_rk4_steps_climbing() -> None:
    s = rollout(S0, (0.1, 0.0), 50, P)
    assert s[1] == pytest.approx(-9.619512, abs=5e-7)
    assert s[3] == pytest.approx(-1.109217, abs=5e-7)
    r = rollout(S0, (0.1, 0.0), 50, P_RK4)
    assert r[1] == pytest.approx(-9.627065, abs=5e-7)
    assert r[3] == pytest.approx(-1.103506, abs=5e-7)
    # Spec §7: Euler and RK4 differ by 7.6 mm in z over 1 s.
    assert abs(s[1] - r[1]) == pytest.approx(7.6e-3, abs=1e-4)


def test_fifty_euler_steps_falling() -> None:
    s = rollout(S0, (-1.0, 0.0), 50, P)
    assert s[1] == pytest.approx(-5.502749, abs=5e-7)
    assert s[3] == pytest.approx(5.651604, abs=5e-7)


def test_twenty_five_euler_steps_pitching() -> None:
    s = rollout(S0, (0.0, 0.05), 25, P)
    expected = [-0.182640, -8.960199, -1.522634, 0.532915, 1.084479, 4.126436]
    np.testing.assert_allclose(s, expected, atol=5e-7)


def test_rk4_differs_from_euler_with_flapping_and_pitch() -> None:
    e = rollout(S0, (0.05, 0.05), 25, P)
    r = rollout(S0, (0.05, 0.05), 25, P_RK4)
    assert not np.allclose(e, r, atol=1e-3)
    # Halving the step brings Euler towards RK4 (first-order convergence).
    e_half = rollout(S0, (0.05, 0.05), 50, Quadrotor2DParams(dt=0.01))
    assert np.linalg.norm(e_half - r) < 0.6 * np.linalg.norm(e - r)


def test_rk4_matches_a_fine_reference() -> None:
    from scipy.integrate import solve_ivp

    a = np.array([0.05, 0.05])
    s = np.array([0.0, -9.0, 1.0, -0.5, 0.2, -0.3])
    ref = solve_ivp(
        lambda _t, y: derivative(y, a, P), (0.0, 0.02), s, rtol=1e-12, atol=1e-12, method="DOP853"
    ).y[:, -1]
    np.testing.assert_allclose(step(s, a, P_RK4), ref, atol=1e-8)
    assert np.max(np.abs(step(s, a, P) - ref)) > 1e-5


# -- fact 8: the original author's test vector ----------------------------------------------------
S8 = np.array([0.4, -0.1, 1.1, -1.3, -0.14724409963507371, -0.013])
A8 = np.array([0.1, -0.05])
P8 = Quadrotor2DParams(dt=0.005)


def test_author_vector_rotor_speeds() -> None:
    expected = [1996.41995, 2070.29259, 2144.16522, 2070.29259]
    np.testing.assert_allclose(rotor_speeds(A8, P8), expected, atol=5e-6)


def test_author_vector_derivative() -> None:
    expected = [1.1, -1.3, 1.1858085, -0.2787976, -0.013, -10.5165235]
    np.testing.assert_allclose(derivative(S8, A8, P8), expected, atol=1e-6)


def test_author_vector_one_step() -> None:
    expected = [0.4055, -0.1065, 1.1059290, -1.3013940, -0.1473091, -0.0655826]
    np.testing.assert_allclose(step(S8, A8, P8), expected, atol=1e-7)


def test_author_vector_trajectory() -> None:
    # The original records 100 states including the initial one, i.e. 99 steps. Its pitch goes
    # through a quaternion and back, hence the small residual.
    s = rollout(S8, (0.1, -0.05), 99, P8)
    assert s[0] == pytest.approx(1.273021, abs=1e-5)
    assert s[1] == pytest.approx(-0.672793, abs=1e-5)
    assert s[4] == pytest.approx(-1.226340, abs=5e-5)


# -- the pure functions ---------------------------------------------------------------------------
def test_kernels_equal_wrappers_and_are_pure() -> None:
    s = S8.copy()
    a = A8.copy()
    p = P8.as_array()
    np.testing.assert_array_equal(derivative_kernel(s, a, p), derivative(S8, A8, P8))
    np.testing.assert_array_equal(step_kernel(s, a, p), step(S8, A8, p))
    np.testing.assert_array_equal(s, S8)
    np.testing.assert_array_equal(a, A8)
    np.testing.assert_array_equal(step(S8, A8, P8), step(S8, A8, P8))


def test_wrappers_accept_lists_and_float32() -> None:
    got = derivative(S8.astype(np.float32), list(A8), P8)
    np.testing.assert_allclose(got, derivative(S8, A8, P8), atol=1e-5)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_raise(bad: float) -> None:
    s = S0.copy()
    s[3] = bad
    with pytest.raises(ValueError, match="'s' parameter must contain only finite values"):
        derivative(s, ZERO, P)
    with pytest.raises(ValueError, match="'s' parameter"):
        step(s, ZERO, P)
    with pytest.raises(ValueError, match="'a' parameter must contain only finite values"):
        step(S0, (0.0, bad), P)
    with pytest.raises(ValueError, match="'a' parameter"):
        rotor_speeds((bad, 0.0), P)


def test_wrong_shapes_raise() -> None:
    with pytest.raises(ValueError, match=r"'s' parameter must be a float array of shape \(6,\)"):
        derivative(S0[:5], ZERO, P)
    with pytest.raises(ValueError, match=r"'a' parameter must be a float array of shape \(2,\)"):
        step(S0, (0.0, 0.0, 0.0), P)
    with pytest.raises(ValueError, match="'params' parameter"):
        step(S0, ZERO, np.zeros(3))


@pytest.mark.parametrize(("alpha_deg", "has_lift"), [(87.0, False), (84.0, True), (-87.0, False)])
def test_no_body_lift_beyond_the_edge_angle(alpha_deg: float, has_lift: bool) -> None:
    # Rotors stopped (kappa = omega_lo with a 4000 RPM limit) and flapping off: drag and lift only.
    p = Quadrotor2DParams(blade_flapping=False, rotor_speed_max=4000.0)
    v, alpha = 10.0, math.radians(alpha_deg)
    u, w = v * math.cos(alpha), v * math.sin(alpha)
    f = derivative([0, -10, u, w, 0, 0], (-1.0, 0.0), p)
    drag = (1.25 - 0.75 * math.cos(2 * alpha)) * p.air_density * v**2 * p.body_area
    residual = np.array([f[2] * p.mass + drag * u / v, (f[3] - p.gravity) * p.mass + drag * w / v])
    if has_lift:
        lift = 0.1 * _lift_coefficient(abs(alpha)) * p.air_density * v**2 * p.body_area
        assert np.hypot(*residual) == pytest.approx(lift, rel=1e-9)
        assert lift > 0.01
    else:
        np.testing.assert_allclose(residual, 0.0, atol=1e-12)


# -- the reflection (x, xdot, theta, thetadot, a2) -> minus themselves ---------------------------
M_STATE = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, -1.0])
M_ACTION = np.array([1.0, -1.0])


@pytest.mark.parametrize("params", [P, P_NO_FLAP, P_RK4], ids=["euler", "no-flapping", "rk4"])
def test_the_reflection_in_the_vertical_plane_is_a_symmetry(params: Quadrotor2DParams) -> None:
    """What agent.mirror_states = ["x", "xdot", "theta", "thetadot"] relies on: the mirrored
    flight is the flight's mirror image (up to the rounding of reordered sums)."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        s = S0 + rng.normal(0.0, [0.5, 0.5, 1.0, 1.0, 0.3, 1.0])
        a = (float(rng.uniform(-1, 1)), float(rng.uniform(-0.3, 0.3)))
        mirrored = M_STATE * s
        for _ in range(25):
            s = step(s, a, params)
            mirrored = step(mirrored, tuple(M_ACTION * a), params)
        assert np.max(np.abs(M_STATE * s - s)) > 0.05  # not its own mirror image
        np.testing.assert_allclose(mirrored, M_STATE * s, rtol=1e-12, atol=1e-12)
