"""Wall time of the paper's whole study: 2 agents x 64 trials x 150 episodes (target <= 5 min).

Runs ``flexhdp.experiment.run_study`` on the ``paper-sfa`` and ``paper-ffa`` presets into a
temporary directory (no figures, no report) and prints a table. With ``--trials`` or
``--episodes`` smaller than the paper's it also prints an extrapolation to the full size, clearly
labelled as such: linear in the number of trials (trials are independent), and linear in the
episodes, which underestimates because the memories grow during the first episodes.

The reference measured in the same run is the sum of the trials' own wall times (the compute
time); ``speed-up = compute time / wall time`` shows how well the workers were used.

Usage::

    python benchmarks/bench_study.py                      # the full study
    python benchmarks/bench_study.py --trials 8 --jobs 2  # smaller, with extrapolation
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import joblib

from flexhdp.config import apply_overrides, load_config
from flexhdp.experiment import run_study
from flexhdp.results import read_curves

PAPER_TRIALS, PAPER_EPISODES, TARGET_S = 64, 150, 300.0


def main() -> None:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=PAPER_TRIALS)
    parser.add_argument("--episodes", type=int, default=PAPER_EPISODES)
    parser.add_argument("--jobs", type=int, default=-1)
    parser.add_argument("--seed", type=int, default=2018)
    parser.add_argument("--out", type=Path, help="keep the results here (default: a temp dir)")
    parser.add_argument(
        "--evaluation-interval",
        type=int,
        help="greedy evaluation after every n-th episode (default: the presets'; 0: none, "
        "the study as it was timed before the greedy evaluation existed)",
    )
    args = parser.parse_args()

    overrides = [f"episodes={args.episodes}"]
    if args.evaluation_interval is not None:
        overrides.append(f"evaluation_interval={args.evaluation_interval}")
    configs = {
        name: apply_overrides(load_config(name), overrides) for name in ("paper-sfa", "paper-ffa")
    }
    interval = configs["paper-ffa"].evaluation_interval
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "study"
        t0 = time.perf_counter()
        summary = run_study(configs, out, trials=args.trials, root_seed=args.seed, n_jobs=args.jobs)
        wall = time.perf_counter() - t0
        curves = read_curves(out / "curves.csv")
        compute = {a: float(curves.matrix(a, "wall_time_s").sum()) for a in curves.agents}

    workers = joblib.effective_n_jobs(args.jobs)
    total_compute = sum(compute.values())
    rows = [
        ("agents x trials x episodes", f"2 x {args.trials} x {args.episodes}"),
        ("greedy evaluation", f"after every {interval} episode(s)" if interval else "none"),
        ("workers (loky)", f"{workers} of {os.cpu_count()} CPUs"),
        ("failed trials", f"{len(summary.failures)}"),
        ("wall time", f"{wall:.1f} s"),
        ("compute time (sum of trials)", f"{total_compute:.1f} s"),
        ("speed-up (compute / wall)", f"{total_compute / wall:.2f}"),
    ]
    for agent, seconds in compute.items():
        rows.append((f"  {agent}: mean per trial", f"{seconds / args.trials:.2f} s"))
    scale = (PAPER_TRIALS / args.trials) * (PAPER_EPISODES / args.episodes)
    if scale != 1.0:
        rows.append(
            (
                "EXTRAPOLATED full study wall time",
                f"{wall * scale:.0f} s (x{scale:.2f}, linear"
                + (
                    "; a lower estimate: episodes < 150)" if args.episodes < PAPER_EPISODES else ")"
                ),
            )
        )
        full = wall * scale
    else:
        full = wall
    rows.append(("target", f"<= {TARGET_S:.0f} s; ratio full/target = {full / TARGET_S:.2f}"))
    width = max(len(k) for k, _ in rows)
    print("\n| quantity | value |\n|---|---|")
    for key, value in rows:
        print(f"| {key.ljust(width)} | {value} |")


if __name__ == "__main__":
    main()
