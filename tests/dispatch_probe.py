"""Fingerprints of a trial's arithmetic, for the dispatch test (tests/test_dispatch.py).

Run as a script under a forced CPU-dispatch setting (numpy's disabled CPU features, an OpenBLAS
core type, numba's target CPU); it prints one JSON object of SHA-256 digests:

- ``golden``: the golden trial (tests/mlac/regen_golden.py) with every episode recorded: its
  returns, steps, memory sizes and every visited state, executed and policy action, bit for bit;
- ``agent``: the agent's policy gradient (eq. 4), plant-model prediction and value at random
  points, over memories filled with random samples, for every size of variable set the hover
  task has (dense Jacobians, so that every product of the gradient counts);
- ``llr``: LLR queries (value, Jacobian, neighbours) in 1 to 8 input dimensions;
- ``plant``: the quadrotor's pure transition at random states and actions.

    .venv/bin/python tests/dispatch_probe.py [golden agent llr plant]
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent / "mlac"))

from regen_golden import GOLDEN_OVERRIDES, GOLDEN_PRESET, GOLDEN_SEED

from flexhdp.config import apply_overrides, load_config
from flexhdp.envs import make_from_config
from flexhdp.llr import LLR, Rule
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.task import TaskSpec
from flexhdp.training import run_trial

#: (states, actions) of the agent probe: the FFA's first phase, the paper's four states with
#: either action set, and all six states.
VARIABLE_SETS = (
    (("z", "zdot"), ("a1",)),
    (("z", "zdot", "theta", "thetadot"), ("a1",)),
    (("z", "zdot", "theta", "thetadot"), ("a1", "a2")),
    (("x", "z", "xdot", "zdot", "theta", "thetadot"), ("a1",)),
    (("x", "z", "xdot", "zdot", "theta", "thetadot"), ("a1", "a2")),
)


def _digest(arrays: Iterable[np.ndarray]) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def golden() -> str:
    """The golden trial, every episode's trajectory included."""
    cfg = apply_overrides(load_config(GOLDEN_PRESET), GOLDEN_OVERRIDES)
    res = run_trial(cfg, np.random.SeedSequence(GOLDEN_SEED), record_episodes=range(1, 13))
    arrays = [res.returns, res.steps, res.phase, *res.memory_sizes.values()]
    for episode in sorted(res.trajectories):
        arrays.extend(res.trajectories[episode][key] for key in sorted(res.trajectories[episode]))
    return _digest(arrays)


def _filled_agent(states: tuple[str, ...], actions: tuple[str, ...]) -> MLACAgent:
    cfg = apply_overrides(
        load_config("paper-sfa"),
        [
            "curriculum.phases=[]",
            f"curriculum.states={list(states)}".replace("'", '"'),
            f"curriculum.actions={list(actions)}".replace("'", '"'),
        ],
    )
    env = make_from_config(cfg.env)
    task = TaskSpec.from_env(env)
    env.close()
    rng = np.random.default_rng(7)
    agent = MLACAgent(task, cfg.agent, states, actions, rng=rng)
    for mem in (agent.actor, agent.critic, agent.model):
        bounds = mem.output_bounds
        lo, hi = (-1.0, 1.0) if bounds is None else (np.maximum(bounds[:, 0], -1e3), bounds[:, 1])
        for _ in range(3 * mem.k):
            x = rng.normal(0.0, 1.0, mem.n_inputs) * mem.scales
            mem.add(x, rng.uniform(lo, np.minimum(hi, 1e3), mem.n_outputs), rule=Rule.TOLERANCE)
    return agent


def agent() -> str:
    """Policy gradient, prediction and value of agents over every variable-set size."""
    arrays = []
    for states, actions in VARIABLE_SETS:
        ag = _filled_agent(states, actions)
        rng = np.random.default_rng(11)
        for _ in range(200):
            s = rng.normal(0.0, 0.5, 6)
            s[1] -= 1.0
            a = rng.uniform(
                ag.task.action_low[ag.action_indices], ag.task.action_high[ag.action_indices]
            )
            arrays += [ag.policy_gradient(s, a), ag.predict_next(s, a), np.array([ag.value(s)])]
    return _digest(arrays)


def llr() -> str:
    """LLR queries in 1 to 8 dimensions, ridge off and on."""
    arrays = []
    for d in range(1, 9):
        for ridge in (0.0, 0.1):
            rng = np.random.default_rng(d)
            mem = LLR(
                d, 2, k=3 * d + 2, capacity=4000, scales=np.linspace(0.5, 2.0, d), ridge=ridge
            )
            for _ in range(1500):
                mem.add(rng.normal(size=d), rng.normal(size=2), rule=Rule.TOLERANCE)
            for _ in range(100):
                q = mem.query(rng.normal(size=d))
                arrays += [q.value, q.jacobian, q.indices, q.distances]
    return _digest(arrays)


def plant() -> str:
    """The quadrotor's pure transition at random states and actions."""
    env = make_from_config(load_config("paper-sfa").env)
    rng = np.random.default_rng(3)
    out = []
    for _ in range(2000):
        s = rng.normal(0.0, [1.0, 1.0, 2.0, 2.0, 0.6, 2.0])
        a = rng.uniform(-1.0, 1.0, 2)
        out.append(env.unwrapped.transition(s, a))
    env.close()
    return _digest(out)


PROBES: dict[str, Callable[[], str]] = {
    "golden": golden,
    "agent": agent,
    "llr": llr,
    "plant": plant,
}


def main(argv: list[str]) -> int:
    names = argv or list(PROBES)
    print(json.dumps({name: PROBES[name]() for name in names}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
