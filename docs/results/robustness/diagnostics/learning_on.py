"""Frozen greedy flight against a flight without exploration but with learning on.

For the first N trials of a preset on root seed 7001 (the seeds of the robustness studies), train
as `flexhdp reproduce` does, then fly once more from s0 twice from the final policy: frozen (the
greedy return of `flexhdp.evaluation`) and with learning on but no exploration (on a copy of the
agent). It separates what exploration and what online learning contribute to a training return.

    python docs/results/robustness/diagnostics/learning_on.py paper-ffa 12

Output of that command: learning_on.txt beside this file.
"""

from __future__ import annotations

import copy
import dataclasses
import sys
import zlib

import numpy as np

from flexhdp.config import load_config
from flexhdp.mlac import EpisodeSettings
from flexhdp.training import train
from flexhdp.trial_state import next_episodes, start_trial  # run_trial's own seed scheme

cfg = load_config(sys.argv[1] if len(sys.argv) > 1 else "paper-ffa")
n_trials = int(sys.argv[2]) if len(sys.argv) > 2 else 12
rows = []
for t in range(n_trials):
    seed = np.random.SeedSequence(7001, spawn_key=(zlib.crc32(cfg.name.encode()), t))
    # the greedy evaluation after the last episode only
    state = start_trial(dataclasses.replace(cfg, evaluation_interval=cfg.episodes), seed)
    with next_episodes(state) as arguments:
        result = train(**arguments)
    agent, eval_env, eval_seed = state.agent, state.evaluation_env, state.evaluation_seed
    learner = copy.deepcopy(agent)
    # never perturbed
    learner.begin_episode(EpisodeSettings(10**9, learner.exploration_fraction))
    s, _ = eval_env.reset(seed=eval_seed)
    total = 0.0
    while True:
        ctx = learner.act(s)
        s_next, _, terminated, truncated, _ = eval_env.step(ctx.action)
        total += learner.learn(ctx, ctx.action, s_next)
        if terminated:  # the out-of-bounds step counts, as in training
            total += learner.terminal_step(s_next).reward
            break
        if truncated:
            break
        s = s_next
    rows.append((result.returns[-1], result.greedy_returns[-1], total))
    print(
        f"trial {t}: final training {rows[-1][0]:.0f}, frozen {rows[-1][1]:.0f}, "
        f"learning without exploration {total:.0f}",
        flush=True,
    )
r = np.array(rows)
train_med, frozen_med, learning_med = np.median(r, axis=0)
print(
    f"medians: training {train_med:.0f}, frozen {frozen_med:.0f}, "
    f"learning without exploration {learning_med:.0f}"
)
frozen_bad, learning_bad = int((r[:, 1] < -750).sum()), int((r[:, 2] < -750).sum())
print(
    f"worse than doing nothing (-750): frozen {frozen_bad}, "
    f"learning without exploration {learning_bad}, of {len(r)}"
)
