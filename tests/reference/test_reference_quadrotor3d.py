"""The 3D quadrotor's reference returns: do nothing, PD, optimal control, and the x-z plane.

The optimum takes about 5-15 s (L-BFGS-B over 600 actions on the compiled plant), so it is
computed once per module; the restarts that re-run the optimiser are marked slow.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexhdp.envs import make
from flexhdp.reference import (
    TaskBounds,
    adjoint_gradient,
    episode_return,
    exploration_reference,
    solve_open_loop,
    task_bounds,
)
from flexhdp.reference.pd import noisy_pd_returns, pd_actions
from flexhdp.reference.plants import Quadrotor3DPlant

ID_3D = "flexhdp/Quadrotor3D-v0"
ID_2D = "flexhdp/Quadrotor2D-v0"
#: The 2D state (x, z, xdot, zdot, theta, thetadot) within the Euler 12-state.
XZ = [0, 2, 3, 5, 7, 10]
#: Everything outside the x-z plane: y, ydot, roll, yaw and their rates (and the pitch, rate).
OFF_PLANE = [1, 4, 6, 8, 9, 11]
#: How far apart the 3D and 2D optima may lie. Along the same actions the two plants agree to
#: 4e-14 in the state (test_the_x_z_plane_is_the_2d_plant), so any difference between the optima
#: is the optimiser's: measured 1.1e-4 (3D -88.11776, 2D folded -88.11787), while on one and the
#: same problem the optimiser's two starts end 1.3e-3 (3D) and 1.4e-3 (2D) apart. The margin is a
#: few times that start-to-start spread.
OPTIMUM_MARGIN = 5e-3


@pytest.fixture(scope="module")
def bounds() -> TaskBounds:
    return task_bounds(ID_3D)


@pytest.fixture(scope="module")
def bounds_2d() -> TaskBounds:
    # the 3D plant reads its pitch from the quaternion, which folds it as pitch="folded" does
    return task_bounds(ID_2D, {"pitch": "folded"})


@pytest.fixture(scope="module")
def plant() -> Quadrotor3DPlant:
    return Quadrotor3DPlant(make(ID_3D).unwrapped.params.as_array())


def _manual_return(actions: np.ndarray) -> tuple[float, int]:
    env = make(ID_3D)
    env.reset(seed=0)
    total, steps = 0.0, 0
    for a in actions:
        _, r, terminated, truncated, _ = env.step(a)
        total += float(r)
        steps += 1
        if terminated or truncated:
            break
    return total, steps


def test_do_nothing_is_the_zero_action_rollout(bounds: TaskBounds) -> None:
    manual, steps = _manual_return(np.zeros((150, 4)))
    assert bounds.do_nothing == manual and steps == 150
    # a = 0 hovers exactly 1 m below the goal: 150 x (-1/2 x 10 x 1^2)
    assert bounds.do_nothing == pytest.approx(-750.0, abs=1e-9)


def test_pd_stays_level_and_beats_do_nothing(bounds: TaskBounds) -> None:
    assert bounds.pd is not None and bounds.pd_gains is not None
    assert bounds.pd > bounds.do_nothing
    # The altitude law alone: from the level start at rest the equal rotor speeds give no moment
    # and no lateral force, so nothing leaves the vertical and no attitude term is needed.
    env = make(ID_3D)
    ret, actions = pd_actions(env, *bounds.pd_gains, -10.0, 150)
    assert ret == bounds.pd and np.all(actions[:, 1:] == 0.0)
    _, _, states = episode_return(env, actions)
    assert np.all(states[:, OFF_PLANE] == 0.0) and np.all(states[:, [0, 3, 7, 10]] == 0.0)


def test_optimum_beats_both_stays_in_bounds_and_replays(bounds: TaskBounds) -> None:
    assert bounds.pd is not None
    assert bounds.do_nothing < bounds.pd <= bounds.optimal < 0.0
    assert bounds.optimal_in_bounds and bounds.horizon == 150
    assert bounds.optimizer_method == "L-BFGS-B, adjoint gradient"
    low, high = np.array([-1.0, -0.3, -0.3, -0.3]), np.array([1.0, 0.3, 0.3, 0.3])
    assert np.all(bounds.optimal_actions >= low) and np.all(bounds.optimal_actions <= high)
    # the returned actions, stepped through a fresh env, earn the reported return
    manual, steps = _manual_return(bounds.optimal_actions)
    assert steps == 150
    assert manual == pytest.approx(bounds.optimal, rel=1e-12)
    assert bounds.optimal == pytest.approx(bounds.solution.objective, rel=1e-10)
    d = bounds.to_dict()
    assert d["checks"] == {"optimal_at_least_do_nothing": True, "optimal_at_least_pd": True}
    assert np.asarray(d["optimal_actions"]).shape == (150, 4)
    assert d["reward"]["state_names"][:3] == ["x", "y", "z"]


def test_optimum_is_a_local_maximum(bounds: TaskBounds, plant: Quadrotor3DPlant) -> None:
    r = make(ID_3D).unwrapped.reward_function
    s0 = bounds.optimal_states[0]
    rng = np.random.default_rng(1)
    low, high = [-1.0, -0.3, -0.3, -0.3], [1.0, 0.3, 0.3, 0.3]
    for _ in range(5):
        a = np.clip(bounds.optimal_actions + rng.normal(0, 1e-3, (150, 4)), low, high)
        value = adjoint_gradient(plant, s0, a, r.s_desired, r.Ws, r.Wa)[0]
        assert value <= bounds.optimal + 1e-6


def test_plant_is_the_env_transition(plant: Quadrotor3DPlant) -> None:
    task = make(ID_3D).unwrapped
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (150, 4)) * [0.3, 0.05, 0.05, 0.05]
    states = plant.rollout(task.initial_state, actions)
    s = task.initial_state
    for t in range(150):
        s = task.transition(s, actions[t])
        np.testing.assert_allclose(states[t + 1], s, rtol=0, atol=1e-12)


def test_linearization_matches_finite_differences(plant: Quadrotor3DPlant) -> None:
    # Away from hover (moving, tilted, turning), so every coupling term is exercised. Directional
    # central differences of the env's own transition at a step 100x the plant's: measured
    # agreement 5e-9 relative; 1e-6 leaves room for the O(h^2) error.
    task = make(ID_3D).unwrapped
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (20, 4)) * [0.5, 0.05, 0.05, 0.05]
    s0 = task.initial_state.copy()
    s0[3:12] = [1.0, -0.5, 0.3, 0.1, -0.2, 0.5, 0.3, -0.2, 0.4]
    states = plant.rollout(s0, actions)
    jac_s, jac_a = plant.linearize(states, actions)
    eps = 1e-4
    for t in range(20):
        ds, da = rng.standard_normal(12), rng.standard_normal(4)
        up = task.transition(states[t] + eps * ds, actions[t] + eps * da)
        down = task.transition(states[t] - eps * ds, actions[t] - eps * da)
        linear = jac_s[t] @ ds + jac_a[t] @ da
        scale = np.abs(linear).max()
        np.testing.assert_allclose((up - down) / (2 * eps), linear, rtol=0, atol=1e-6 * scale)


def test_adjoint_gradient_equals_finite_differences(plant: Quadrotor3DPlant) -> None:
    r = make(ID_3D).unwrapped.reward_function
    s0 = np.zeros(12)
    s0[2] = -9.0
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (150, 4)) * [0.3, 0.05, 0.05, 0.05]
    _, grad, _ = adjoint_gradient(plant, s0, actions, r.s_desired, r.Ws, r.Wa)
    for t, j in [(0, 0), (3, 1), (40, 2), (75, 3), (140, 2), (149, 0)]:
        h = 1e-6
        up, down = actions.copy(), actions.copy()
        up[t, j] += h
        down[t, j] -= h
        fd = (
            adjoint_gradient(plant, s0, up, r.s_desired, r.Ws, r.Wa)[0]
            - adjoint_gradient(plant, s0, down, r.s_desired, r.Ws, r.Wa)[0]
        ) / (2 * h)
        assert grad[t, j] == pytest.approx(fd, rel=1e-5, abs=1e-6)


def test_the_x_z_plane_is_the_2d_plant(bounds_2d: TaskBounds) -> None:
    # The 2D optimum's (a1, a2) with a3 = a4 = 0 flies the same trajectory in the 3D plant:
    # measured 1e-13 in the x-z state and 1e-14 in the return.
    actions = np.zeros((150, 4))
    actions[:, :2] = bounds_2d.optimal_actions
    ret, steps, states = episode_return(make(ID_3D), actions)
    assert steps == 150
    np.testing.assert_allclose(states[:, XZ], bounds_2d.optimal_states, rtol=0, atol=1e-10)
    # Not exactly planar: a2 changes the front and rear rotors' sum of squared speeds, so their
    # reaction torques leave a yaw torque of second order in a2 that the 2D plant lacks; along
    # this optimum (|a2| <= 1.4e-4) it turns psi by 1.7e-8 rad, the rest stays below 1e-11.
    assert np.abs(states[:, OFF_PLANE]).max() < 1e-6
    assert ret == pytest.approx(bounds_2d.optimal, abs=1e-9)


def test_optimum_matches_the_2d_optimum(bounds: TaskBounds, bounds_2d: TaskBounds) -> None:
    assert abs(bounds.optimal - bounds_2d.optimal) <= OPTIMUM_MARGIN
    # the lateral actions it uses are optimiser noise, not a way to earn more (measured < 6e-4)
    assert np.abs(bounds.optimal_actions[:, 1:]).max() < 1e-2


def test_roll_term_stabilises_a_perturbed_roll() -> None:
    # Only a3 perturbed, at every 2nd step: the pitch gains acting on roll earn much more than
    # none (measured median -116 vs -865 with every action perturbed, 16 episodes).
    env = make(ID_3D)
    sigma = np.array([0.0, 0.0, 0.1, 0.0])
    noise = np.random.default_rng(0).standard_normal((4, 150, 4))
    none = noisy_pd_returns(env, (2.0, 0.7, 0.0, 0.0), 2, sigma, noise)
    roll = noisy_pd_returns(env, (2.0, 0.7, 0.2, 0.03), 2, sigma, noise)
    assert np.median(roll) > np.median(none) + 100.0


def test_exploration_reference_without_perturbations_is_the_pd_return(bounds: TaskBounds) -> None:
    assert bounds.pd_gains is not None
    quiet = exploration_reference(
        ID_3D,
        None,
        pd_gains=bounds.pd_gains,
        interval=1000,
        exploration_fraction=1 / 3,
        active_actions=["a1", "a3"],
        episodes=2,
    )
    assert quiet["median"] == pytest.approx(bounds.pd, abs=1e-9)
    # a perturbed roll alone is reason enough to tune the attitude gains
    assert quiet["gains"][2] > 0.0 and quiet["sigma"] == pytest.approx([1 / 3, 0, 0.1, 0])


def test_compute_bounds_of_a_3d_study(
    bounds: TaskBounds, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from flexhdp.report import bounds as report_bounds
    from flexhdp.results import BOUNDS, CONFIG, read_bounds

    # the module's optimum stands in for a second 5-15 s computation of the same task
    monkeypatch.setattr(report_bounds, "task_bounds", lambda env_id, kwargs: bounds)
    (tmp_path / CONFIG).write_text(
        f'[agents.ppo]\nbaseline = {{ algorithm = "ppo" }}\nenv = {{ id = "{ID_3D}" }}\n',
        encoding="utf-8",
    )
    out = report_bounds.compute_bounds(tmp_path)
    key = report_bounds.task_key(ID_3D, {})
    assert out["tasks"][key]["optimal"] == bounds.optimal
    assert read_bounds(tmp_path / BOUNDS)["tasks"][key]["pd_gains"] == list(bounds.pd_gains or ())
    assert out["exploration"] == {}  # a baseline has no MLAC exploration to imitate


@pytest.mark.slow
def test_restarts_and_the_planar_optimum(
    bounds: TaskBounds, bounds_2d: TaskBounds, plant: Quadrotor3DPlant
) -> None:
    # About 20-40 s: three restarts and one planar optimisation.
    task = make(ID_3D).unwrapped
    r = task.reward_function
    low, high = task.action_space.low, task.action_space.high
    rng = np.random.default_rng(3)
    common = {"horizon": 150, "action_low": low, "action_high": high}
    for k in range(3):
        start = bounds.optimal_actions + rng.normal(0, 0.02, (150, 4)) * [1.0, 0.3, 0.3, 0.3]
        sol = solve_open_loop(
            plant, task.initial_state, r.s_desired, r.Ws, r.Wa,
            initial_guesses={f"restart {k}": start}, **common,
        )  # fmt: skip
        # measured: at most 2.3e-4 better, the optimiser's own resolution
        assert sol.objective <= bounds.optimal + 1e-2
    # With the lateral actions held at zero the 3D optimum is the 2D one (measured -88.11779).
    planar = solve_open_loop(
        plant, task.initial_state, r.s_desired, r.Ws, r.Wa, horizon=150,
        action_low=[-1.0, -0.3, 0.0, 0.0], action_high=[1.0, 0.3, 0.0, 0.0],
        initial_guesses={"do-nothing": np.zeros((150, 4))},
    )  # fmt: skip
    assert abs(planar.objective - bounds_2d.optimal) <= OPTIMUM_MARGIN
    assert bounds.optimal <= planar.objective + OPTIMUM_MARGIN
