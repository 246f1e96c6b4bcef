"""Training-step speed of LLR-MLAC on the 3D hover task, with full memories, against 2D.

The 3D agent is ``ffa-3d``'s in its last phase: every variable the curriculum ends with, s = [z,
zdot, theta, thetadot, phi, phidot, psidot], a = [a1, a2, a3, a4], the last phase's k (38 / 45
/ 54) and the robust agent's switches; its memories are pre-filled to 9,500 (actor) / 9,500
(critic) / 6,500 (plant model) hover-region samples, the plant-model targets being true
increments of the 3D plant. Then full episodes of
``flexhdp/Quadrotor3D-v0`` run through the calls of ``flexhdp.training.train`` (act, explore,
env.step, learn), each step timed. The reference, measured in the same run and process, is
``bench_training.py``'s 2D phase-2 step.

Target: >= 2,000 steps/s on one core (500 us per step), against the 20 ms control budget of
50 Hz.

    .venv/bin/python benchmarks/bench_training3d.py [--episodes 10] [--seed 0] [--repeats 3]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import flexhdp.envs  # noqa: F401 - registers the env ids
from bench_training import SIZES, time_episodes
from bench_training import run as run_2d
from flexhdp.config import apply_overrides, load_config
from flexhdp.llr import Rule
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.task import TaskSpec
from flexhdp.mlac.variables import model_states

TARGET_STEPS_PER_S = 2000.0
BUDGET_S = 0.02
STATES = ["z", "zdot", "theta", "thetadot", "phi", "phidot", "psidot"]
ACTIONS = ["a1", "a2", "a3", "a4"]


def _hover_state(rng: np.random.Generator) -> np.ndarray:
    """x, y, z, xdot, ydot, zdot, phi, theta, psi, phidot, thetadot, psidot near hover."""
    s = np.zeros(12)
    s[2] = rng.uniform(-11.0, -8.0)
    s[3:6] = rng.normal(0.0, [0.3, 0.3, 0.3])
    s[6:8] = rng.normal(0.0, 0.1, 2)
    s[9:12] = rng.normal(0.0, [0.7, 0.7, 0.3])
    return s


def filled_agent(seed: int) -> tuple[MLACAgent, gym.Env]:
    """``ffa-3d``'s agent in its last phase, over :data:`STATES` and :data:`ACTIONS`, with full
    memories."""
    ffa = load_config("ffa-3d")
    assert ffa.curriculum is not None
    last = ffa.curriculum.phases[-1]
    cfg = apply_overrides(
        ffa,
        [
            *(f"agent.{m}.k={k}" for m, k in last.k.items()),
            *(f"agent.{m}.capacity={n}" for m, n in SIZES.items()),
            "agent.max_age=inf",  # keep the memories full for the whole measurement
            "agent.model_bounds={}",
            "curriculum.phases=[]",
            f"curriculum.states={STATES}".replace("'", '"'),
            f"curriculum.actions={ACTIONS}".replace("'", '"'),
        ],
    )
    env = gym.make(cfg.env.id, disable_env_checker=True)
    task = TaskSpec.from_env(env)
    assert task.transition is not None
    rng = np.random.default_rng(seed)
    agent = MLACAgent(task, cfg.agent, STATES, ACTIONS, rng)
    s_idx = agent.state_indices
    m_idx = [task.state_names.index(n) for n in model_states(STATES, task, "rates")]
    low, high = task.action_low, task.action_high
    while len(agent.actor) < SIZES["actor"]:
        agent.actor.add(_hover_state(rng)[s_idx], rng.uniform(low, high) * 0.3, rule=Rule.TOLERANCE)
    while len(agent.critic) < SIZES["critic"]:
        s = _hover_state(rng)
        agent.critic.add(
            s[s_idx], [-5.0 * (s[2] + 10.0) ** 2 - rng.uniform(0.0, 50.0)], rule=Rule.TOLERANCE
        )
    while len(agent.model) < SIZES["model"]:
        s = _hover_state(rng)
        a = rng.uniform(low, high)
        ds = task.transition(s, a) - s
        agent.model.add(np.concatenate([s[m_idx], a]), ds[s_idx], rule=Rule.NEW_KEY)
    for mem in agent.memories().values():
        mem.age(1.0)  # spread ages, so that the purge has something to weigh
    return agent, env


def run(episodes: int, seed: int) -> dict[str, float]:
    agent, env = filled_agent(seed)
    times, _ = time_episodes(agent, env, episodes, seed)
    arr = np.array(times)
    return {
        "steps": float(arr.size),
        "steps_per_s": float(arr.size / arr.sum()),
        "mean_s": float(arr.mean()),
        "p99_s": float(np.percentile(arr, 99)),
        "sizes": f"{len(agent.actor)}/{len(agent.critic)}/{len(agent.model)}",  # type: ignore[dict-item]
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--repeats", type=int, default=3, help="alternating runs of each; the fastest counts"
    )
    args = parser.parse_args()
    # alternate 3D and 2D runs, so that both see the same machine load; the fastest of each
    # counts (timeit's rule: the slower runs measure other processes)
    pairs = [
        (run(args.episodes, args.seed + 10 * i), run_2d(args.episodes, args.seed + 10 * i))
        for i in range(args.repeats)
    ]
    r3 = min((p[0] for p in pairs), key=lambda r: r["mean_s"])
    r2 = min((p[1] for p in pairs), key=lambda r: r["mean_s"])
    print(
        f"MLAC training step with full memories (3D after purges: {r3['sizes']}), "
        f"{r3['steps']:.0f} 3D steps, fastest of {args.repeats} runs each"
    )
    print(f"{'task':<34}{'steps/s':>10}{'mean [us]':>12}{'p99 [us]':>12}{'target':>10}")
    us = 1e6
    rows = [
        ("3D: 7 states, 4 actions", r3, f">= {TARGET_STEPS_PER_S:.0f}"),
        ("2D phase 2: 4 states, 2 actions", r2, ""),
    ]
    for name, r, target in rows:
        print(
            f"{name:<34}{r['steps_per_s']:>10.0f}{r['mean_s'] * us:>12.1f}"
            f"{r['p99_s'] * us:>12.1f}{target:>10}"
        )
    print(f"3D step / 2D step: {r3['mean_s'] / r2['mean_s']:.2f}x; ", end="")
    print(f"3D step / 20 ms budget: {r3['mean_s'] / BUDGET_S:.2%}")


if __name__ == "__main__":
    main()
