"""Greedy flights per second: the Python loop against the compiled flight, side by side.

Run: ``python benchmarks/bench_flights.py [--quick]``. A short ``flexhdp-ffa-random-start``
trial (phase 2 from its 11th episode) trains an MLAC agent; after its phase-1 and its last
episode the benchmark flies the agent's greedy policy from the 32 held-out starts of the preset
through :func:`flexhdp.held_out.fly_from_starts` both ways: by the Python loop (the policy
wrapped in a lambda, which the compiled path does not take) and by the compiled flight (the
agent's own ``greedy_action``), in the same run on the same core. It checks first that both
give the same returns, steps and flags (exit status 1 if not), then prints the flights per
second, and the cost of one held-out evaluation (32 flights) as a share of the trial's mean
training episode (the issue's goal: at most 25 %). Without ``--quick`` it then runs the whole
preset trial (150 episodes, 32 starts every 10th) once with each path (the Python one by
switching the compiled one off) and prints the share of the trial's wall time the held-out
flights took, as the reports state it. A last table gives the flights per second on the other
plants (the 3D quadrotor, the motor pendulum) after a short trial of their first phase.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import flexhdp.held_out.flights as flights_module
from flexhdp.config import config_from_dict, config_to_dict, load_config
from flexhdp.held_out import StartFlights, fly_from_starts, held_out_starts
from flexhdp.mlac import MLACAgent
from flexhdp.training import run_trial, train
from flexhdp.trial_state import next_episodes, start_trial

PRESET = "flexhdp-ffa-random-start"
#: The other plants' presets, flown after a short trial of their first phase.
OTHER_PRESETS = ("ffa-3d-random-start", "flexhdp-pendulum-any-angle")


def _config(episodes: int, preset: str = PRESET) -> Any:
    """The preset, shorter, with no evaluation of its own (its episodes are timed alone)."""
    d = config_to_dict(load_config(preset))
    d["episodes"], d["evaluation_interval"], d["record_episodes"] = episodes, 0, []
    d.pop("evaluation")
    if preset == PRESET:
        d["curriculum"]["phases"][0]["start_episode"] = episodes // 2 + 1
    return config_from_dict(d)


def _other_plants(episodes: int, reps: int) -> None:
    """Flights per second on the other plants, after a short trial of their first phase."""
    print()
    print("| preset | actor N | steps flown | Python flights/s | compiled flights/s | speed-up |")
    print("|---|---|---|---|---|---|")
    for preset in OTHER_PRESETS:
        config, table = _config(episodes, preset), load_config(preset).evaluation
        assert table is not None
        env = gym.make(config.env.id, disable_env_checker=True, **config.env.kwargs)
        state = start_trial(config, np.random.SeedSequence(2018))
        with next_episodes(state) as kwargs:
            train(**kwargs)
        r = _row(preset, state.agent, env, held_out_starts(config, table), reps)
        state.close()
        env.close()
        m = table.starts
        print(
            f"| {preset} | {r['actor']} | {r['steps']} | {m / r['python']:,.0f} "
            f"| {m / r['compiled']:,.0f} | {r['python'] / r['compiled']:.0f}x |"
        )
        if not r["same"]:
            raise SystemExit(f"{preset}: the compiled flights differ from the Python flights")


def _best(fly: Callable[[], StartFlights], repeats: int) -> tuple[float, StartFlights]:
    """The fastest of ``repeats`` calls of ``fly`` (seconds) and its flights."""
    best, flights = np.inf, fly()
    for _ in range(repeats):
        started = time.perf_counter()
        flights = fly()
        best = min(best, time.perf_counter() - started)
    return best, flights


def _row(phase: str, agent: MLACAgent, env: gym.Env[Any, Any], starts: Any, reps: int) -> dict:
    transition = agent.task.transition

    def python() -> StartFlights:
        policy = lambda s: agent.greedy_action(s)  # noqa: E731 - not the bound method: Python
        return fly_from_starts(env, policy, starts, reward=agent.reward, transition=transition)

    def compiled() -> StartFlights:
        return fly_from_starts(
            env, agent.greedy_action, starts, reward=agent.reward, transition=transition
        )

    t_py, slow = _best(python, reps)
    t_c, fast = _best(compiled, reps)
    same = (
        np.array_equal(slow.returns, fast.returns)
        and np.array_equal(slow.steps, fast.steps)
        and np.array_equal(slow.out_of_bounds, fast.out_of_bounds)
    )
    return {
        "phase": phase,
        "actor": len(agent.actor),
        "steps": int(fast.steps.sum()),
        "python": t_py,
        "compiled": t_c,
        "same": same,
    }


def _trial_share(compiled: bool) -> tuple[float, float]:
    """The whole preset trial's wall time and the share of it the held-out flights took."""
    original = flights_module.compiled_flights
    if not compiled:
        flights_module.compiled_flights = lambda *args: None  # type: ignore[assignment]
    try:
        result = run_trial(load_config(PRESET), np.random.SeedSequence(2018))
    finally:
        flights_module.compiled_flights = original
    wall = float(np.sum(result.wall_time))
    return wall, float(np.sum(result.evaluation_time)) / wall


def _print_trials() -> None:
    print()
    print(f"| whole {PRESET} trial | wall time | held-out flights' share |")
    print("|---|---|---|")
    for compiled in (False, True):
        wall, share = _trial_share(compiled)
        name = "compiled" if compiled else "Python"
        print(f"| {name} flights | {wall:.2f} s | {100 * share:.1f} % |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a shorter trial, fewer repeats")
    args = parser.parse_args()
    episodes, reps = (10, 2) if args.quick else (20, 5)
    config = _config(episodes)
    preset = load_config(PRESET)
    assert preset.evaluation is not None
    starts = held_out_starts(preset, preset.evaluation)
    env = gym.make(config.env.id, disable_env_checker=True, **config.env.kwargs)
    rows: list[dict] = []

    def measure(episode: int, agent: MLACAgent) -> None:
        if episode in (episodes // 2, episodes):
            rows.append(_row(f"{len(agent.states)} states", agent, env, starts, reps))

    state = start_trial(config, np.random.SeedSequence(2018))
    with next_episodes(state, after_episode=measure) as kwargs:
        result = train(**kwargs)
    state.close()
    env.close()
    episode_s = float(np.mean(result.wall_time[episodes // 2 :]))
    episode_steps = float(np.mean(result.steps[episodes // 2 :]))
    m = starts.shape[0]
    print(f"{PRESET}, {episodes} episodes; {m} held-out starts; best of {reps}")
    print(f"mean training episode of phase 2: {1e3 * episode_s:.1f} ms, {episode_steps:.0f} steps")
    print()
    print(
        "| phase | actor N | steps flown | Python flights/s | compiled flights/s | speed-up "
        f"| {m} flights, Python | {m} flights, compiled | share of an episode (compiled) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['phase']} | {r['actor']} | {r['steps']} | {m / r['python']:,.0f} "
            f"| {m / r['compiled']:,.0f} | {r['python'] / r['compiled']:.0f}x "
            f"| {1e3 * r['python']:.1f} ms | {1e3 * r['compiled']:.2f} ms "
            f"| {100 * r['compiled'] / episode_s:.1f} % |"
        )
    _other_plants(episodes // 2, reps)
    if not args.quick:
        _print_trials()
    if not all(r["same"] for r in rows):
        print("the compiled flights differ from the Python flights", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
