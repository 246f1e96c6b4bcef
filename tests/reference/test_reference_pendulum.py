"""The motor pendulum's optimal return: dynamic programming and shooting agree, and the report."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from flexhdp.config import apply_overrides, load_config
from flexhdp.envs import make
from flexhdp.experiment import run_study
from flexhdp.reference import episode_return, task_bounds
from flexhdp.reference.swing_up import DP_TOLERANCE
from flexhdp.report import bounds as report_bounds
from flexhdp.report import write_report
from flexhdp.results import BOUNDS, REPORT, read_bounds

PENDULUM = "flexhdp/MotorPendulum-v0"


@pytest.fixture(scope="module")
def bounds():
    # one DP on the default grid and the iLQR starts, about 20 s, shared by the module
    return task_bounds(PENDULUM)


def test_dynamic_programming_and_shooting_agree(bounds):
    dp = bounds.dynamic_programming
    assert dp["grid"] == {"n_theta": 360, "n_rate": 401, "rate_limit": 20.0, "n_actions": 61}
    # V_0(s_0) carries the grid's interpolation error (0.05 % measured on this grid, 0.2 % on
    # one twice as coarse), the achieved return the optimiser's; DP_TOLERANCE bounds both.
    assert abs(dp["value"] - bounds.optimal) <= DP_TOLERANCE * abs(bounds.optimal)
    # the shooting started from the DP policy only improves it
    assert dp["policy_return"] <= bounds.optimal
    assert abs(dp["policy_return"] - bounds.optimal) <= DP_TOLERANCE * abs(bounds.optimal)
    # a grid-free bang-bang start reaches the same optimum, within iLQR's stopping tolerance
    # (1e-12 relative per iteration; 1e-6 leaves room for a slow last approach)
    starts = bounds.solution.starts
    assert starts["bang-bang 3/14"] == pytest.approx(bounds.optimal, rel=1e-6)
    assert bounds.optimal == pytest.approx(-748.0, abs=1.0)
    assert all(bounds.to_dict()["checks"].values())


def test_optimum_beats_doing_nothing(bounds):
    # hanging at rest is an equilibrium: 100 steps of -5 pi^2
    assert bounds.do_nothing == pytest.approx(-500.0 * math.pi**2, rel=1e-9)
    assert bounds.do_nothing < bounds.optimal < 0.0
    assert bounds.pd is None and bounds.pd_gains is None
    assert bounds.optimal_in_bounds and bounds.horizon == 100


def test_optimal_actions_stepped_through_the_env_give_the_reported_return(bounds):
    env = make(PENDULUM)
    ret, steps, states = episode_return(env, bounds.optimal_actions)
    # the same code path as task_bounds: the same return, not only a close one
    assert ret == bounds.optimal and steps == 100
    np.testing.assert_array_equal(states, bounds.optimal_states)
    assert np.all(np.abs(bounds.optimal_actions) <= 3.0)
    # the optimiser's own sum, on its compiled copy of the plant, differs by rounding only
    assert bounds.solution.objective == pytest.approx(bounds.optimal, rel=1e-10)


def test_the_rate_grid_covers_the_optimal_swing_up(bounds):
    dp = bounds.dynamic_programming
    limit = dp["grid"]["rate_limit"]
    # no state of the optimal trajectory, nor any successor of one under any voltage, needs
    # the value function beyond the edge of its rate grid
    fastest = np.abs(bounds.optimal_states[:, 1]).max()
    # (equal where the peak is reached at the voltage limit)
    assert fastest <= dp["largest_successor_rate"] < limit
    assert fastest > 5.0  # it does swing


def test_bounds_json_and_the_report_of_a_pendulum_study(bounds, tmp_path, monkeypatch):
    cfg = apply_overrides(load_config("pendulum"), ["episodes=2", "record_episodes=[2]"])
    run_study({"pendulum": cfg}, tmp_path, trials=1, root_seed=0, n_jobs=1, progress=False)
    # the references were computed by the fixture; the study's task is the same
    calls = []

    def cached(env_id, env_kwargs):
        calls.append((env_id, dict(env_kwargs)))
        return bounds

    monkeypatch.setattr(report_bounds, "task_bounds", cached)
    write_report(tmp_path)
    assert calls == [(PENDULUM, {})]
    stored = read_bounds(tmp_path / BOUNDS)
    key = json.dumps({"id": PENDULUM, "kwargs": {}}, sort_keys=True)
    task = stored["tasks"][key]
    assert task["pd"] is None and task["pd_gains"] is None
    assert task["optimal"] == bounds.optimal and task["do_nothing"] == bounds.do_nothing
    assert "optimal_at_least_pd" not in task["checks"]
    assert stored["exploration"] == {}  # the exploration reference is the PD controller's
    text = (tmp_path / REPORT).read_text()
    row = next(line for line in text.splitlines() if line.startswith(f"| {PENDULUM}"))
    assert "| -4934.8 |" in row and "no altitude" in row and "iLQR" in row
    assert "dynamic programming on a 360 x 401" in text
    # a pendulum study is not titled for the quadrotor, and its swing angle is not a pitch
    assert text.startswith("# Study report: pendulum on flexhdp/MotorPendulum-v0")
    assert "Flights that pitch past 80 degrees" not in text


def test_the_shooting_objective_is_that_of_the_returned_actions():
    """L-BFGS-B stops abnormally on the pendulum (see flexhdp.reference.ilqr); the objective it
    reports must still be the return of the actions it returns, not of a rejected trial point
    (from this start scipy's last value is off by 6e-10 relative, from the DP policy by 60 %)."""
    from flexhdp.reference.adjoint import solve_open_loop
    from flexhdp.reference.plants import PendulumPlant
    from flexhdp.reference.swing_up import bang_bang_actions

    env = make(PENDULUM)
    task = env.unwrapped
    reward = task.reward_function
    sol = solve_open_loop(
        PendulumPlant(task.params.as_array()),
        task.initial_state,
        reward.s_desired,
        reward.Ws,
        reward.Wa,
        horizon=100,
        action_low=[-3.0],
        action_high=[3.0],
        initial_guesses={"bang-bang": bang_bang_actions(task, 3, 14)},
        maxiter=200,
    )
    got, _, _ = episode_return(env, sol.actions)
    # the plant and the env step the same compiled kernel: equal up to the order of the sum
    assert sol.objective == pytest.approx(got, rel=1e-12)
    assert sol.starts["bang-bang"] == sol.objective
