"""The 3D plant confined to the x-z plane is the 2D plant with ``pitch="folded"``.

The original's 2D plant *is* its 3D plant: each step embeds the 2D state (y = 0, quaternion of
(0, theta, 0), no roll or yaw rate), maps (a1, a2) to the four rotors with equal side rotors
(u = (a1, 0, a2, 0), here a = (a1, a2, 0, 0)), takes one 3D step and reads theta back with
arcsin(2 q0 q2). The 2D env integrates theta itself. That is the one known integration
difference: an Euler step of the quaternion rotates by 2 atan(q dt / 2), not q dt, so each step
the 2D pitch runs ahead by

    delta_k = |q_k| dt - 2 atan(|q_k| dt / 2) <= (|q_k| dt)^3 / 12.

To first order the pitch error is Theta_t = sum_{k<t} (|q_k| dt)^3 / 12; it tilts the thrust
a_T = k_T sum omega_i^2 / m, so the velocity error is V_t = sum_k a_T,k Theta_k dt and the
position error X_t = sum_k V_k dt; the pitch rate picks it up through the pitch moment's
dependence on the attitude (flapping and thrust ratio via the body velocity), Q_t = sum Theta_k
dt. Measured over 256 random action sequences (uniform over the 2D Box, 18-150 steps each, up
to the first step where the pitch could fold), |difference| / bound peaked at 1.04 (x, xdot),
0.87 (z, zdot), 1.10 (theta) and 4.2 1/s^2 (q against Q_t); the medians are 1.00, 0.5-0.6, 1.00
and 0.6 1/s^2. So the bound is the difference, and the margins below are 1.25 for the
translational states and theta, and 6 1/s^2 for q.

A further difference between the original's 2D and 3D code: the 2D plant rebuilds the 3D state
with p = r = 0 every step, so it discards the yaw reaction torque of a pitch command
(omega_1^2 + omega_3^2 > omega_2^2 + omega_4^2 when a2 != 0). The 3D env keeps it, so its
yaw rate builds up and, through the gyroscopic coupling, a little roll (docs/fidelity.md). With
``rotor_torque_factor=0`` the 3D trajectory stays exactly in the plane and equals the
original's re-embedded 2D plant bit for bit; with the default it still meets the bounds on x,
z, xdot, zdot and q (its Euler theta is excluded: near the vertical, the small yaw and roll
enter the 3-2-1 readback of the pitch).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexhdp.envs import Quadrotor2DEnv, Quadrotor3DEnv
from flexhdp.envs.quadrotor2d_dynamics import rotor_speeds
from flexhdp.envs.quadrotor3d_dynamics import state_from_2d, state_to_2d, step
from flexhdp.envs.quadrotor3d_params import Quadrotor3DParams

#: 3D Euler-state indices of the 2D state (x, z, xdot, zdot, theta, thetadot), and the rest.
IN_PLANE = [0, 2, 3, 5, 7, 10]
OUT_OF_PLANE = [1, 4, 6, 8, 9, 11]
MARGIN = np.array([1.25, 1.25, 1.25, 1.25, 1.25, 6.0])
SEEDS = range(12)
DT = 0.02


def _compare(
    env3: Quadrotor3DEnv, seed: int, integrator: str = "euler"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Run both envs on one random action sequence until the 2D pitch could fold.

    Returns the largest |3D - 2D| per 2D state, the largest of difference / bound, the largest
    out-of-plane state, and the number of steps compared.
    """
    env2 = Quadrotor2DEnv(pitch="folded", integrator=integrator)
    box = env2.action_space
    actions = np.random.default_rng(seed).uniform(box.low, box.high, (150, 2))
    s2 = env2.reset()[0]
    s3 = env3.reset()[0]
    theta_b = v_b = x_b = q_b = 0.0
    worst = np.zeros(6)
    ratio = np.zeros(6)
    out = np.zeros(6)
    n = 0
    for a in actions:
        # Beyond this step the folded 2D pitch reflects, the 3D vehicle goes over the top.
        if abs(s2[4]) + abs(s2[5]) * DT >= math.pi / 2 or env2.is_out_of_bounds(s2):
            break
        a_thrust = env2.params.k_T * float(np.sum(rotor_speeds(a, env2.params) ** 2))
        x_b += v_b * DT
        v_b += a_thrust / env2.params.mass * theta_b * DT
        q_b += theta_b * DT
        theta_b += (abs(s2[5]) * DT) ** 3 / 12.0
        s2 = env2.transition(s2, a)
        s3 = env3.transition(s3, np.array([a[0], a[1], 0.0, 0.0]))
        diff = np.abs(s3[IN_PLANE] - s2)
        bound = np.array([x_b, x_b, v_b, v_b, theta_b, q_b]) + 1e-12
        worst = np.maximum(worst, diff)
        ratio = np.maximum(ratio, diff / bound)
        out = np.maximum(out, np.abs(s3[OUT_OF_PLANE]))
        n += 1
    return worst, ratio, out, n


@pytest.mark.parametrize("seed", SEEDS)
def test_in_plane_3d_is_the_folded_2d_up_to_the_quaternion_step(seed: int) -> None:
    worst, ratio, out, n = _compare(Quadrotor3DEnv(rotor_torque_factor=0.0), seed)
    assert n >= 10
    np.testing.assert_array_equal(out, 0.0)  # exactly in the plane
    assert np.all(ratio <= MARGIN), (ratio, worst)


@pytest.mark.parametrize("seed", SEEDS)
def test_default_3d_meets_the_bounds_in_the_plane(seed: int) -> None:
    worst, ratio, out, _ = _compare(Quadrotor3DEnv(), seed)
    keep = [0, 1, 2, 3, 5]  # all but theta (see the module docstring)
    assert np.all(ratio[keep] <= MARGIN[keep]), (ratio, worst)
    # The reaction torque moves it out of the plane, a little: measured over 256 sequences
    # at most 0.12 m in y and 0.022 / 0.018 rad/s in roll and yaw rate.
    assert out[0] < 0.25 and out[4] < 0.05 and out[5] < 0.05
    assert out[5] > 0.0  # every pitch command yaws the vehicle


def test_the_original_2d_construction_is_the_in_plane_3d_plant() -> None:
    """Re-embedding every step, as the original's 2D plant does, changes nothing in the plane."""
    params = Quadrotor3DParams(rotor_torque_factor=0.0)
    env3 = Quadrotor3DEnv(params, attitude="quaternion")
    rng = np.random.default_rng(4)
    s2 = np.array([0.0, -9.0, 0.0, 0.0, 0.0, 0.0])
    s3 = env3.reset()[0]
    for _ in range(60):
        a = np.array([rng.uniform(-1, 1), rng.uniform(-0.05, 0.05), 0.0, 0.0])
        s2 = state_to_2d(step(state_from_2d(s2), a, params))
        s3 = env3.transition(s3, a)
        np.testing.assert_allclose(state_to_2d(s3), s2, rtol=0, atol=1e-13)


def test_one_step_differs_only_by_the_quaternion_rotation() -> None:
    env2 = Quadrotor2DEnv(pitch="folded")
    env3 = Quadrotor3DEnv()
    rng = np.random.default_rng(9)
    for _ in range(300):
        s2 = np.array([*rng.normal(0, 3, 1), rng.uniform(-20, -1), *rng.normal(0, 3, 2),
                       rng.uniform(-1.5, 1.5), rng.normal(0, 8)])  # fmt: skip
        a = rng.uniform([-1, -0.3], [1, 0.3])
        s3 = np.zeros(12)
        s3[IN_PLANE] = s2
        got = env3.transition(s3, np.array([a[0], a[1], 0.0, 0.0]))[IN_PLANE]
        ref = env2.transition(s2, a)
        np.testing.assert_allclose(got[[0, 1, 2, 3, 5]], ref[[0, 1, 2, 3, 5]], rtol=0, atol=1e-13)
        rotated = s2[4] + 2.0 * math.atan(s2[5] * DT / 2.0)
        if abs(rotated) < math.pi / 2 - 1e-3:  # away from the fold's infinite slope
            assert got[4] == pytest.approx(rotated, abs=1e-13)
            assert abs(got[4] - ref[4]) <= (abs(s2[5]) * DT) ** 3 / 12.0 + 1e-13


def test_rk4_in_the_plane_agrees_closely() -> None:
    # RK4 on the quaternion and RK4 on theta agree to the fourth order in q dt; measured over
    # 256 sequences the largest difference is 2.0e-4 (zdot, m/s), and 6e-6 rad in theta.
    for seed in range(4):
        env3 = Quadrotor3DEnv(rotor_torque_factor=0.0, integrator="rk4")
        worst, _, out, n = _compare(env3, seed, integrator="rk4")
        assert n >= 10
        np.testing.assert_array_equal(out, 0.0)
        assert np.all(worst < 1e-3), worst
