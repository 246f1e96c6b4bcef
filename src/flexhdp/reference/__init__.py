"""Reference returns of a task: doing nothing, a PD controller and open-loop optimal control.

The paper gives no reference for what return is attainable; this package computes three on the
same plant, reward, start state and horizon as the training episodes, and what the PD
controller earns under the training's exploration:

* :mod:`~flexhdp.reference.plants`: the plant s_{t+1} = f(s_t, a_t) with its rollout and
  Jacobians (linear, any transition function, the compiled quadrotor);
* :mod:`~flexhdp.reference.adjoint`: the best open-loop action sequence by L-BFGS-B with the
  adjoint gradient;
* :mod:`~flexhdp.reference.pd`: the PD laws and their gain grids;
* :mod:`~flexhdp.reference.bounds`: the task's references (:func:`task_bounds`,
  :func:`exploration_reference`), each stepped through the Gymnasium environment itself.
"""

from __future__ import annotations

from flexhdp.reference.adjoint import OpenLoopSolution, adjoint_gradient, solve_open_loop
from flexhdp.reference.bounds import (
    TaskBounds,
    episode_return,
    exploration_reference,
    task_bounds,
)
from flexhdp.reference.pd import pd_actions
from flexhdp.reference.plants import FunctionPlant, LinearPlant, Plant, QuadrotorPlant

__all__ = [
    "FunctionPlant",
    "LinearPlant",
    "OpenLoopSolution",
    "Plant",
    "QuadrotorPlant",
    "TaskBounds",
    "adjoint_gradient",
    "episode_return",
    "exploration_reference",
    "pd_actions",
    "solve_open_loop",
    "task_bounds",
]
