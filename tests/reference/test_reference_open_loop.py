"""Open-loop optimal control: known answers, gradients, and the quadrotor's reference returns."""

from __future__ import annotations

import numpy as np
import pytest
from _lq_oracle import lq_solution

from flexhdp.envs.quadrotor2d import paper_reward
from flexhdp.envs.quadrotor2d_params import Quadrotor2DParams
from flexhdp.reference import (
    LinearPlant,
    QuadrotorPlant,
    adjoint_gradient,
    exploration_reference,
    solve_open_loop,
    task_bounds,
)


def test_linear_quadratic_problem_matches_the_closed_form():
    dt = 0.1
    A = np.array([[1.0, dt], [0.0, 1.0]])  # double integrator
    B = np.array([[0.5 * dt**2], [dt]])
    s0, s_des = np.array([1.0, 0.0]), np.array([0.0, 0.0])
    W, R = np.array([10.0, 1.0]), np.array([0.5])
    horizon = 15
    expected = lq_solution(A, B, s0, s_des, W, R, horizon)
    sol = solve_open_loop(
        LinearPlant(A, B), s0, s_des, W, R, horizon=horizon, action_low=[-1e3], action_high=[1e3]
    )
    np.testing.assert_allclose(sol.actions, expected, atol=1e-5)
    assert sol.success


def test_tiny_horizon_with_active_bounds_matches_brute_force():
    # Scalar s' = 0.9 s + a over 3 steps, |a| <= 0.3: the bound is active at the optimum.
    plant = LinearPlant(np.array([[0.9]]), np.array([[1.0]]))
    s0, s_des, W, R = np.array([0.0]), np.array([1.0]), np.array([1.0]), np.array([0.1])
    grid = np.linspace(-0.3, 0.3, 61)
    a0, a1, a2 = (g.ravel() for g in np.meshgrid(grid, grid, grid, indexing="ij"))
    s1 = 0.9 * s0[0] + a0
    s2 = 0.9 * s1 + a1
    J = -0.5 * ((1.0 - s0[0]) ** 2 + (1.0 - s1) ** 2 + (1.0 - s2) ** 2)
    J -= 0.5 * 0.1 * (a0**2 + a1**2 + a2**2)
    best = float(J.max())
    sol = solve_open_loop(plant, s0, s_des, W, R, horizon=3, action_low=[-0.3], action_high=[0.3])
    assert sol.objective >= best - 1e-12  # at least as good as every grid point
    assert sol.objective <= best + 1e-3  # and the grid is fine enough to be close
    assert sol.actions[0, 0] == pytest.approx(0.3)  # pushing as hard as allowed first


def test_adjoint_gradient_of_the_quadrotor_equals_finite_differences():
    plant = QuadrotorPlant(Quadrotor2DParams().as_array())
    r = paper_reward()
    s0 = np.array([0.0, -9.0, 0.0, 0.0, 0.0, 0.0])
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (150, 2)) * [0.3, 0.05]
    _, grad, _ = adjoint_gradient(plant, s0, actions, r.s_desired, r.Ws, r.Wa)
    for t, j in [(0, 0), (3, 1), (75, 0), (140, 1), (149, 0)]:
        h = 1e-6
        up, down = actions.copy(), actions.copy()
        up[t, j] += h
        down[t, j] -= h
        fd = (
            adjoint_gradient(plant, s0, up, r.s_desired, r.Ws, r.Wa)[0]
            - adjoint_gradient(plant, s0, down, r.s_desired, r.Ws, r.Wa)[0]
        ) / (2 * h)
        assert grad[t, j] == pytest.approx(fd, rel=1e-5, abs=1e-6)


def test_quadrotor_references_are_ordered_and_consistent():
    b = task_bounds("flexhdp/Quadrotor2D-v0")
    # Hover at a = 0 is an exact equilibrium 1 m below the goal: 150 steps of -1/2 * 10 * 1^2.
    assert b.do_nothing == pytest.approx(-750.0, abs=1e-9)
    assert b.do_nothing < b.pd <= b.optimal < 0.0
    assert b.optimal_in_bounds and b.horizon == 150
    # The env's own return of the optimal actions equals the optimiser's objective.
    assert b.optimal == pytest.approx(b.solution.objective, rel=1e-10)
    # A local optimum: small feasible perturbations do not improve it.
    plant = QuadrotorPlant(Quadrotor2DParams().as_array())
    r = paper_reward()
    s0 = b.optimal_states[0]
    rng = np.random.default_rng(1)
    for _ in range(5):
        a = np.clip(
            b.optimal_actions + rng.normal(0, 1e-3, b.optimal_actions.shape), [-1, -0.3], [1, 0.3]
        )
        assert adjoint_gradient(plant, s0, a, r.s_desired, r.Ws, r.Wa)[0] <= b.optimal + 1e-6
    d = b.to_dict()
    assert d["do_nothing"] == b.do_nothing and len(d["optimal_actions"]) == 150
    assert all(d["checks"].values())


def test_solve_open_loop_rejects_bad_input():
    plant = LinearPlant(np.eye(1), np.eye(1))
    with pytest.raises(ValueError, match="'horizon'"):
        solve_open_loop(
            plant, [0.0], [1.0], [1.0], [1.0], horizon=0, action_low=[-1], action_high=[1]
        )
    with pytest.raises(ValueError, match="'action_low'"):
        solve_open_loop(
            plant, [0.0], [1.0], [1.0], [1.0], horizon=2, action_low=[1], action_high=[-1]
        )
    with pytest.raises(ValueError, match=r"'action_high' parameter.*shape \(1,\)"):
        solve_open_loop(
            plant, [0.0], [1.0], [1.0], [1.0], horizon=2, action_low=[-1], action_high=[1, 1]
        )
    with pytest.raises(ValueError, match=r"'initial_guesses\[one\]' parameter.*shape \(2, 1\)"):
        solve_open_loop(
            plant,
            [0.0],
            [1.0],
            [1.0],
            [1.0],
            horizon=2,
            action_low=[-1],
            action_high=[1],
            initial_guesses={"one": np.zeros((3, 1))},
        )


def test_exploration_reference_without_perturbations_is_the_pd_return():
    b = task_bounds("flexhdp/Quadrotor2D-v0")
    # j larger than the episode: nothing is ever perturbed, so every episode is the PD flight.
    quiet = exploration_reference(
        "flexhdp/Quadrotor2D-v0",
        None,
        pd_gains=b.pd_gains,
        interval=1000,
        exploration_fraction=1 / 3,
        active_actions=["a1"],
        episodes=4,
    )
    assert quiet["median"] == pytest.approx(b.pd, abs=1e-9)
    noisy = exploration_reference(
        "flexhdp/Quadrotor2D-v0",
        None,
        pd_gains=b.pd_gains,
        interval=2,
        exploration_fraction=1 / 3,
        active_actions=["a1", "a2"],
        episodes=8,
    )
    assert noisy["low"] <= noisy["median"] <= noisy["high"] < b.optimal
    assert noisy["sigma"] == pytest.approx([1 / 3, 0.1])
    with pytest.raises(ValueError, match="'active_actions'"):
        exploration_reference(
            "flexhdp/Quadrotor2D-v0",
            None,
            pd_gains=(1, 0),
            interval=2,
            exploration_fraction=0.3,
            active_actions=["a3"],
        )
    with pytest.raises(ValueError, match="'interval' parameter of exploration_reference"):
        exploration_reference(
            "flexhdp/Quadrotor2D-v0",
            None,
            pd_gains=(1, 0),
            interval=0,
            exploration_fraction=0.3,
            active_actions=["a1"],
        )
