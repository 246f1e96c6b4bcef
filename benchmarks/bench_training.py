"""Training-step speed of LLR-MLAC with the paper's phase-2 memory sizes.

Memories are pre-filled to 9,500 (actor) / 9,500 (critic) / 6,500 (plant model) samples over the
phase-2 variables (s = [z, zdot, theta, thetadot], a = [a1, a2]; k = 25 / 30 / 27), with
plausible hover-region samples: the plant-model targets are true increments of the plant. Then
full episodes of the hover task run through the same calls as ``flexhdp.training.train``
(act, explore, env.step, learn), each step timed, with the end-of-episode purge timed apart.

Targets: >= 5,000 steps/s on one core (200 us per step) and a 99th-percentile step < 1 ms,
against the 20 ms control budget of 50 Hz.

    .venv/bin/python benchmarks/bench_training.py [--episodes 20] [--seed 0] [--repeats 3]

Whole episodes through :func:`flexhdp.mlac.episode.run_episode` are timed too, on two copies
of the same agent alternating episode by episode: the compiled episode
(:mod:`flexhdp.mlac.compiled_episode`) and the Python loop, which give the same numbers; their
mean step is the episode's time over its steps.

With ``--lookahead H`` it times the step with the policy gradient over H plant-model steps
(``agent.lookahead``) beside the one-step gradient of eq. 4, and with ``--imagination K`` the step
with K imagined transitions after it (``agent.imagination.per_step``, Dyna); the variants
alternate on the same memories and seeds, and their ratios to eq. 4 are printed.
"""

from __future__ import annotations

import argparse
import copy
import time

import gymnasium as gym
import numpy as np

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import apply_overrides, load_config
from flexhdp.llr import Rule
from flexhdp.mlac import episode as episode_module
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.settings import EpisodeSettings
from flexhdp.mlac.task import TaskSpec

SIZES = {"actor": 9500, "critic": 9500, "model": 6500}
BUDGET_S = 0.02
TARGET_STEP_S = 200e-6
TARGET_P99_S = 1e-3


def _hover_state(rng: np.random.Generator) -> np.ndarray:
    return np.array(
        [
            0.0,
            rng.uniform(-11.0, -8.0),
            rng.normal(0.0, 0.3),
            rng.normal(0.0, 1.0),
            rng.normal(0.0, 0.1),
            rng.normal(0.0, 0.7),
        ]
    )


def filled_agent(seed: int, overrides: tuple[str, ...] = ()) -> tuple[MLACAgent, gym.Env, TaskSpec]:
    """A phase-2 agent (FFA k values, capacities) with memories full at 9500 / 9500 / 6500,
    with ``overrides`` (dotted ``KEY=VALUE``) on top."""
    cfg = apply_overrides(
        load_config("paper-ffa"),
        [
            "agent.actor.k=25",
            "agent.critic.k=30",
            "agent.model.k=27",
            "agent.actor.capacity=9500",
            "agent.critic.capacity=9500",
            "agent.model.capacity=6500",
            "agent.max_age=inf",  # keep the memories full for the whole measurement
            "curriculum.phases=[]",
            'curriculum.states=["z", "zdot", "theta", "thetadot"]',
            'curriculum.actions=["a1", "a2"]',
            *overrides,
        ],
    )
    env = gym.make(cfg.env.id, disable_env_checker=True)
    task = TaskSpec.from_env(env)
    rng = np.random.default_rng(seed)
    agent = MLACAgent(task, cfg.agent, cfg.curriculum.states, cfg.curriculum.actions, rng)
    assert task.transition is not None
    s_idx, a_idx = agent.state_indices, agent.action_indices
    while len(agent.actor) < SIZES["actor"]:
        s = _hover_state(rng)[s_idx]
        agent.actor.add(s, [rng.uniform(-0.3, 0.3), rng.normal(0.0, 0.03)], rule=Rule.TOLERANCE)
    while len(agent.critic) < SIZES["critic"]:
        s = _hover_state(rng)[s_idx]
        agent.critic.add(
            s, [-5.0 * (s[0] + 10.0) ** 2 - rng.uniform(0.0, 50.0)], rule=Rule.TOLERANCE
        )
    while len(agent.model) < SIZES["model"]:
        s = _hover_state(rng)
        a = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-0.3, 0.3)])
        ds = task.transition(s, a) - s
        agent.model.add(np.array([s[3], s[5], a[0], a[1]]), ds[s_idx], rule=Rule.NEW_KEY)
    for mem in agent.memories().values():
        # spread ages so that the purge has something to weigh and nothing exceeds 45 s
        mem.age(1.0)
    del a_idx
    return agent, env, task


def time_episodes(
    agent: MLACAgent, env: gym.Env, episodes: int, seed: int
) -> tuple[list[float], list[float]]:
    """Warm up, then run ``episodes`` episodes as ``flexhdp.training.train`` does; returns the
    time of every step and of every end-of-episode purge [s]."""
    rng = np.random.default_rng(seed + 1)
    settings = EpisodeSettings.of(agent.config, exploration_interval=3)
    agent.begin_episode(settings)
    # warm-up: compile every kernel on the path once
    s_t, _ = env.reset(seed=seed)
    for t in range(5):
        step = agent.act(s_t)
        a_exec = agent.explore(step.action, t)
        s_tp1, *_ = env.step(a_exec)
        agent.learn(step, a_exec, s_tp1)
        s_t = s_tp1
    agent.purge(rng)
    times: list[float] = []
    purges: list[float] = []
    clock = time.perf_counter
    for _ in range(episodes):
        agent.begin_episode(settings)
        s_t, _ = env.reset()
        t = 0
        while True:
            t0 = clock()
            step = agent.act(s_t)
            a_exec = agent.explore(step.action, t)
            s_tp1, _, terminated, truncated, _ = env.step(a_exec)
            agent.learn(step, a_exec, s_tp1)
            times.append(clock() - t0)
            t += 1
            if terminated or truncated:
                break
            s_t = s_tp1
        t0 = clock()
        agent.purge(rng)
        purges.append(clock() - t0)
    return times, purges


def time_whole_episodes(
    agent: MLACAgent, env: gym.Env, episodes: int, seed: int
) -> dict[str, float]:
    """The mean step [s] of whole episodes through ``run_episode``, the compiled episode and the
    Python loop, alternating episode by episode on two copies of ``agent`` (a first round of
    each, which compiles, is not timed; the purges are not timed)."""
    agents = {"python": copy.deepcopy(agent), "compiled": copy.deepcopy(agent)}
    rngs = {path: np.random.default_rng(seed + 1) for path in agents}
    settings = EpisodeSettings.of(agent.config, exploration_interval=3)
    totals = {path: [0.0, 0] for path in agents}
    original = episode_module.compiled_episode
    clock = time.perf_counter
    try:
        for i in range(episodes + 1):
            for path, copied in agents.items():
                episode_module.compiled_episode = (
                    original if path == "compiled" else lambda *args: None
                )
                copied.begin_episode(settings)
                s_0, _ = env.reset(seed=seed + i)
                t0 = clock()
                ran = episode_module.run_episode(copied, env, s_0, False, False)
                elapsed = clock() - t0
                copied.purge(rngs[path])
                if i > 0:
                    totals[path][0] += elapsed
                    totals[path][1] += ran.steps
    finally:
        episode_module.compiled_episode = original
    return {path: total / steps for path, (total, steps) in totals.items()}


def run(episodes: int, seed: int, overrides: tuple[str, ...] = ()) -> dict[str, float]:
    agent, env, _ = filled_agent(seed, overrides)
    whole = time_whole_episodes(agent, env, episodes, seed)
    times, purges = time_episodes(agent, env, episodes, seed)
    clock = time.perf_counter
    arr = np.array(times)
    # Reference measured in the same run: the four LLR queries a step cannot avoid (actor at
    # s_t, critic at s_t and at s_hat', plant model at (rates, a_t)), on the same memories.
    s = np.array([-9.5, 0.1, 0.02, 0.1])
    x = np.array([0.1, 0.1, 0.05, 0.0])
    n_ref = 2000
    t0 = clock()
    for _ in range(n_ref):
        agent.actor.query_unchecked(s)
        agent.critic.query_unchecked(s)
        agent.model.query_unchecked(x)
        agent.critic.query_unchecked(s)
    queries_s = (clock() - t0) / n_ref
    return {
        "steps": float(arr.size),
        "steps_per_s": float(arr.size / arr.sum()),
        "mean_s": float(arr.mean()),
        "p50_s": float(np.percentile(arr, 50)),
        "p99_s": float(np.percentile(arr, 99)),
        "max_s": float(arr.max()),
        "purge_mean_s": float(np.mean(purges)),
        "queries_s": float(queries_s),
        "episode_python_s": whole["python"],
        "episode_compiled_s": whole["compiled"],
        "actor_n": float(len(agent.actor)),
        "critic_n": float(len(agent.critic)),
        "model_n": float(len(agent.model)),
    }


def compare_variants(
    variants: dict[str, tuple[str, ...]], episodes: int, seed: int, repeats: int
) -> None:
    """The step of each variant (name: its overrides; the first is the reference), alternating
    run by run on the same memories and seeds; the fastest run of each."""
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in variants}
    for i in range(repeats):
        for name, overrides in variants.items():
            runs[name].append(run(episodes, seed + 10 * i, overrides))
    best = {name: min(r, key=lambda x: x["mean_s"]) for name, r in runs.items()}
    reference = best[next(iter(variants))]
    us = 1e6
    print(f"MLAC training step, phase-2 memories, fastest of {repeats} alternating runs")
    print(f"{'step':<32}{'mean [us]':>12}{'p50 [us]':>12}{'p99 [us]':>12}{'ratio':>10}")
    for name, r in best.items():
        ratio = r["mean_s"] / reference["mean_s"]
        print(
            f"{name:<32}{r['mean_s'] * us:>12.1f}{r['p50_s'] * us:>12.1f}"
            f"{r['p99_s'] * us:>12.1f}{ratio:>9.2f}x"
        )


def _variants(horizon: int | None, per_step: int | None) -> dict[str, tuple[str, ...]]:
    """The steps ``--lookahead`` and ``--imagination`` compare: eq. 4 first, then each option
    alone, then both."""
    look = () if horizon is None else (f"agent.lookahead={horizon}",)
    imagine = () if per_step is None else (f"agent.imagination.per_step={per_step}",)
    variants: dict[str, tuple[str, ...]] = {"eq. 4 (one step)": ()}
    if look:
        variants[f"lookahead = {horizon}"] = look
    if imagine:
        variants[f"imagination per_step = {per_step}"] = imagine
    if look and imagine:
        variants["both"] = look + imagine
    return variants


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--repeats", type=int, default=3, help="independent runs; the fastest is reported"
    )
    parser.add_argument(
        "--lookahead",
        type=int,
        default=None,
        metavar="H",
        help="time the H-step policy gradient (agent.lookahead) beside eq. 4",
    )
    parser.add_argument(
        "--imagination",
        type=int,
        default=None,
        metavar="K",
        help="time the step with K imagined transitions (agent.imagination.per_step) beside it",
    )
    args = parser.parse_args()
    if args.lookahead is not None and args.lookahead < 2:
        parser.error(f"--lookahead: expected an int >= 2 (1 is eq. 4 itself), got {args.lookahead}")
    if args.imagination is not None and args.imagination < 1:
        parser.error(f"--imagination: expected an int >= 1, got {args.imagination}")
    if args.lookahead is not None or args.imagination is not None:
        compare_variants(
            _variants(args.lookahead, args.imagination), args.episodes, args.seed, args.repeats
        )
        return
    # Like timeit, report the fastest of a few runs: on a shared machine the slower ones measure
    # other processes' load (preemptions of ~4 ms), not the step.
    runs = [run(args.episodes, args.seed + 10 * i) for i in range(args.repeats)]
    r = min(runs, key=lambda x: x["mean_s"])
    us = 1e6
    print(
        f"MLAC training step, memories {SIZES['actor']}/{SIZES['critic']}/{SIZES['model']} "
        f"(after purges: {r['actor_n']:.0f}/{r['critic_n']:.0f}/{r['model_n']:.0f}), "
        f"{r['steps']:.0f} steps"
    )
    print(f"{'metric':<22}{'value':>14}{'target':>14}{'vs 20 ms budget':>18}")
    rows = [
        (
            "steps per second",
            f"{r['steps_per_s']:.0f}",
            ">= 5000",
            f"{BUDGET_S / r['mean_s']:.0f}x",
        ),
        ("mean step [us]", f"{r['mean_s'] * us:.1f}", "<= 200", f"{r['mean_s'] / BUDGET_S:.2%}"),
        ("p50 step [us]", f"{r['p50_s'] * us:.1f}", "", f"{r['p50_s'] / BUDGET_S:.2%}"),
        ("p99 step [us]", f"{r['p99_s'] * us:.1f}", "< 1000", f"{r['p99_s'] / BUDGET_S:.2%}"),
        ("max step [us]", f"{r['max_s'] * us:.1f}", "", f"{r['max_s'] / BUDGET_S:.2%}"),
        ("purge per episode [ms]", f"{r['purge_mean_s'] * 1e3:.2f}", "", ""),
        (
            "4 LLR queries [us]",
            f"{r['queries_s'] * us:.1f}",
            "",
            f"{r['queries_s'] / BUDGET_S:.2%}",
        ),
        ("step / 4 queries", f"{r['mean_s'] / r['queries_s']:.2f}x", "", ""),
        (
            "episode loop [us/step]",
            f"{r['episode_python_s'] * us:.1f}",
            "",
            f"{r['episode_python_s'] / BUDGET_S:.2%}",
        ),
        (
            "compiled episode",
            f"{r['episode_compiled_s'] * us:.1f}",
            "",
            f"{r['episode_compiled_s'] / BUDGET_S:.2%}",
        ),
        (
            "compiled / loop",
            f"{r['episode_compiled_s'] / r['episode_python_s']:.2f}x",
            "",
            "",
        ),
        ("compiled / 4 queries", f"{r['episode_compiled_s'] / r['queries_s']:.2f}x", "", ""),
    ]
    for name, value, target, ratio in rows:
        print(f"{name:<22}{value:>14}{target:>14}{ratio:>18}")
    ok = r["mean_s"] <= TARGET_STEP_S and r["p99_s"] < TARGET_P99_S
    print("targets met" if ok else "targets NOT met")


if __name__ == "__main__":
    main()
