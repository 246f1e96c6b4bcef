"""Reference returns of a task: doing nothing, a PD controller and open-loop optimal control.

The paper gives no reference for what return is attainable; this package computes three on the
same plant, reward, start state and horizon as the training episodes, and what the PD
controller earns under the training's exploration:

* :mod:`~flexhdp.reference.plants`: the plant s_{t+1} = f(s_t, a_t) with its rollout and
  Jacobians (linear, any transition function, the compiled 2D and 3D quadrotor and pendulum);
* :mod:`~flexhdp.reference.adjoint`: the best open-loop action sequence by L-BFGS-B with the
  adjoint gradient;
* :mod:`~flexhdp.reference.ilqr`: the same by box-limited iterative LQR, for a plant whose open
  loop is unstable along the optimum (the pendulum held upright);
* :mod:`~flexhdp.reference.value_iteration`: the pendulum's optimal value by dynamic
  programming on a (theta, thetadot) grid;
* :mod:`~flexhdp.reference.swing_up`: the pendulum's optimal swing-up, by both, cross-checked;
* :mod:`~flexhdp.reference.pd`: the PD laws and their gain grids;
* :mod:`~flexhdp.reference.bounds`: the task's references (:func:`task_bounds`,
  :func:`exploration_reference`), each stepped through the Gymnasium environment itself;
* :mod:`~flexhdp.reference.start_references`: the same references from each of many starts
  (:func:`start_references`), for the held-out evaluation.
"""

from __future__ import annotations

from flexhdp.reference.adjoint import OpenLoopSolution, adjoint_gradient, solve_open_loop
from flexhdp.reference.bounds import (
    TaskBounds,
    episode_return,
    exploration_reference,
    task_bounds,
)
from flexhdp.reference.ilqr import solve_ilqr
from flexhdp.reference.pd import pd_actions
from flexhdp.reference.plants import (
    FunctionPlant,
    LinearPlant,
    PendulumPlant,
    Plant,
    Quadrotor3DPlant,
    QuadrotorPlant,
)
from flexhdp.reference.start_references import StartReferences, pd_policy, start_references
from flexhdp.reference.swing_up import SwingUpOptimum, swing_up_optimum
from flexhdp.reference.value_iteration import (
    PendulumValueFunction,
    greedy_actions,
    pendulum_value_iteration,
)

__all__ = [
    "FunctionPlant",
    "LinearPlant",
    "OpenLoopSolution",
    "PendulumPlant",
    "PendulumValueFunction",
    "Plant",
    "Quadrotor3DPlant",
    "QuadrotorPlant",
    "StartReferences",
    "SwingUpOptimum",
    "TaskBounds",
    "adjoint_gradient",
    "episode_return",
    "exploration_reference",
    "greedy_actions",
    "pd_actions",
    "pd_policy",
    "pendulum_value_iteration",
    "solve_ilqr",
    "solve_open_loop",
    "start_references",
    "swing_up_optimum",
    "task_bounds",
]
