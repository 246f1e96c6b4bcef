"""Cost per env step of a baseline preset after its JIT warm-up, on one core.

Run as a script (it is not a pytest benchmark: one measurement takes minutes)::

    python benchmarks/bench_baseline_step.py crossq tqc droq sac-tuned --steps 300

For each preset it builds the model as a trial does (``check_baseline`` then the runner's
wrappers and seeds), trains past ``learning_starts`` and the first gradient steps (which JIT-
compile SBX's update functions, or warm torch's), then times ``--steps`` more steps of
``model.learn``. It prints the wall time and the process's CPU time per step: on a machine
shared with other work the CPU time is the cost of a step on one core, the wall time what this
run got; their ratio near or below 1 shows that the learner kept to one thread. The machine's
load (``os.getloadavg``) is printed beside them.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from flexhdp.baselines import check_baseline, train_baseline
from flexhdp.config import apply_overrides, load_config


def measure(preset: str, steps: int) -> dict[str, float]:
    cfg = load_config(preset)
    check_baseline(cfg)
    # one short trial builds, seeds and warms the model up (learning_starts, the JIT)
    warm_steps = int(cfg.baseline.hyperparameters.get("learning_starts", 100)) + 50
    limit = 150
    episodes = -(-warm_steps // limit)
    cfg = apply_overrides(
        cfg, [f"episodes={episodes}", "record_episodes=[]", "evaluation_interval=0"]
    )
    run = train_baseline(cfg, np.random.SeedSequence(0))
    model = run.model
    load_before = os.getloadavg()[0]
    wall, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    model.get_env().close()
    return {
        "wall_ms": 1e3 * wall / steps,
        "cpu_ms": 1e3 * cpu / steps,
        "load": (load_before + os.getloadavg()[0]) / 2,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("presets", nargs="+")
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    print(f"{'preset':<14} {'wall ms/step':>12} {'cpu ms/step':>12} {'load (1 min)':>12}")
    for preset in args.presets:
        r = measure(preset, args.steps)
        print(f"{preset:<14} {r['wall_ms']:>12.1f} {r['cpu_ms']:>12.1f} {r['load']:>12.2f}")


if __name__ == "__main__":
    main()
