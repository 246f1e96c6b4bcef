"""Box-limited iLQR: known answers, the pendulum plant's wrapped Jacobians, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _lq_oracle import lq_solution

from flexhdp.envs import MotorPendulumEnv, Quadrotor2DEnv
from flexhdp.reference import FunctionPlant, LinearPlant, PendulumPlant, solve_ilqr
from flexhdp.reference.swing_up import bang_bang_actions, energy_pump_actions, swing_up_optimum


def test_linear_quadratic_problem_matches_the_closed_form():
    dt = 0.1
    A = np.array([[1.0, dt], [0.0, 1.0]])  # double integrator
    B = np.array([[0.5 * dt**2], [dt]])
    s0, s_des = np.array([1.0, 0.0]), np.array([0.0, 0.0])
    W, R = np.array([10.0, 1.0]), np.array([0.5])
    expected = lq_solution(A, B, s0, s_des, W, R, 15)
    sol = solve_ilqr(
        LinearPlant(A, B),
        s0,
        s_des,
        W,
        R,
        horizon=15,
        action_low=[-1e3],
        action_high=[1e3],
        initial_guesses={"zero": np.zeros((15, 1))},
    )
    # one LQR step is exact on a linear plant; the regularisation leaves a tiny remainder
    np.testing.assert_allclose(sol.actions, expected, atol=1e-6)
    assert sol.success and sol.start == "zero"


def test_tiny_horizon_with_active_bounds_matches_brute_force():
    # Scalar s' = 0.9 s + a over 3 steps, |a| <= 0.3: the bound is active at the optimum.
    plant = LinearPlant(np.array([[0.9]]), np.array([[1.0]]))
    grid = np.linspace(-0.3, 0.3, 61)
    a0, a1, a2 = (g.ravel() for g in np.meshgrid(grid, grid, grid, indexing="ij"))
    s1 = a0
    s2 = 0.9 * s1 + a1
    J = -0.5 * (1.0 + (1.0 - s1) ** 2 + (1.0 - s2) ** 2) - 0.05 * (a0**2 + a1**2 + a2**2)
    best = float(J.max())
    sol = solve_ilqr(
        plant,
        [0.0],
        [1.0],
        [1.0],
        [0.1],
        horizon=3,
        action_low=[-0.3],
        action_high=[0.3],
        initial_guesses={"zero": np.zeros((3, 1))},
    )
    assert sol.objective >= best - 1e-12  # at least as good as every grid point
    assert sol.objective <= best + 1e-3  # and the grid (0.01 apart) is fine enough to be close
    assert sol.actions[0, 0] == pytest.approx(0.3)


def test_pendulum_jacobians_do_not_jump_at_the_wrap():
    task = MotorPendulumEnv()
    plant = PendulumPlant(task.params.as_array())
    generic = FunctionPlant(task.transition, 2, 1)
    # away from the cut both agree (central differences of the same map, step 1e-6)
    s = np.array([[0.7, -2.0], [0.0, 0.0]])
    a = np.array([[1.5]])
    for p in (plant, generic):
        assert p.rollout(s[0], a)[1] == pytest.approx(task.transition(s[0], a[0]))
    js, ja = plant.linearize(s[:1], a)
    gs, ga = generic.linearize(s[:1], a)
    np.testing.assert_allclose(js, gs, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(ja, ga, rtol=1e-6, atol=1e-8)
    # hanging at rest (-pi, 0) with u = 0 the successor lies on the cut: a generic central
    # difference sees a jump of 2 pi, the wrapped one the smooth derivative of the dynamics
    down = np.array([[-math.pi, 0.0]])
    zero = np.zeros((1, 1))
    _, ja_down = plant.linearize(down, zero)
    _, ja_near = plant.linearize(down + np.array([[1e-3, 0.0]]), zero)
    np.testing.assert_allclose(ja_down, ja_near, rtol=1e-3)
    assert abs(generic.linearize(down, zero)[1][0, 0, 0]) > 1e3


def test_solve_ilqr_rejects_bad_input():
    plant = LinearPlant(np.eye(1), np.eye(1))
    guess = {"zero": np.zeros((2, 1))}
    kw = {"horizon": 2, "action_low": [-1], "action_high": [1], "initial_guesses": guess}
    with pytest.raises(ValueError, match=r"'Wa' parameter of solve_ilqr .*entries > 0"):
        solve_ilqr(plant, [0.0], [1.0], [1.0], [0.0], **kw)
    with pytest.raises(ValueError, match="'periodic' parameter of solve_ilqr"):
        solve_ilqr(plant, [0.0], [1.0], [1.0], [1.0], periodic=[True, False], **kw)
    with pytest.raises(ValueError, match="'horizon' parameter of solve_ilqr"):
        solve_ilqr(plant, [0.0], [1.0], [1.0], [1.0], **{**kw, "horizon": 0})
    with pytest.raises(ValueError, match="'action_low' parameter of solve_ilqr"):
        solve_ilqr(plant, [0.0], [1.0], [1.0], [1.0], **{**kw, "action_low": [2]})
    with pytest.raises(ValueError, match="'initial_guesses' parameter of solve_ilqr"):
        solve_ilqr(plant, [0.0], [1.0], [1.0], [1.0], **{**kw, "initial_guesses": {}})
    with pytest.raises(ValueError, match=r"'initial_guesses\[zero\]' parameter.*shape \(2, 1\)"):
        solve_ilqr(
            plant, [0.0], [1.0], [1.0], [1.0], **{**kw, "initial_guesses": {"zero": np.zeros(3)}}
        )
    with pytest.raises(ValueError, match="'s0' parameter of solve_ilqr"):
        solve_ilqr(plant, [0.0, 1.0], [1.0], [1.0], [1.0], **kw)


def test_swing_up_guesses_and_bad_input():
    task = MotorPendulumEnv()
    bang = bang_bang_actions(task, 3, 14)
    assert bang.shape == (100, 1) and np.all(bang[:3] == -3.0) and np.all(bang[3:17] == 3.0)
    pump = energy_pump_actions(task, -1.0)
    assert pump[0, 0] == -3.0 and np.all(np.abs(pump) <= 3.0)
    with pytest.raises(ValueError, match="'first' parameter of bang_bang_actions"):
        bang_bang_actions(task, -1, 3)
    with pytest.raises(ValueError, match="'direction' parameter of energy_pump_actions"):
        energy_pump_actions(task, 0.0)
    with pytest.raises(TypeError, match="'task' parameter of swing_up_optimum"):
        swing_up_optimum(Quadrotor2DEnv())
