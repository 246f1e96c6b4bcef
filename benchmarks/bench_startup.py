"""Start-up time of the package and the command line, side by side with a reference version.

Each row is a whole process (``python -c "import flexhdp"``, ``python -m flexhdp --help``, ...)
started with ``PYTHONPATH`` at one source tree, timed from start to exit; every command runs
``--repeat`` times for each tree, the trees alternating, so that both see the same load, and
the table shows the median of each with their ratio. The reference tree is a given ``src``
folder, or the ``src`` of a git revision of this repository (``--reference-rev``, default
``main``), extracted with ``git archive`` into a temporary folder. Python's own start-up
(``python -c pass``) is the first row, for scale.

Usage::

    python benchmarks/bench_startup.py                        # against the main branch
    python benchmarks/bench_startup.py --reference-rev HEAD~5 --repeat 9
    python benchmarks/bench_startup.py --reference-src /path/to/old/src
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: What is timed: a label and the arguments after ``python``.
COMMANDS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("python -c pass", ("-c", "pass")),
    ("import flexhdp", ("-c", "import flexhdp")),
    ("flexhdp --help", ("-m", "flexhdp", "--help")),
    ("flexhdp --version", ("-m", "flexhdp", "--version")),
    ("flexhdp fly --help", ("-m", "flexhdp", "fly", "--help")),
    ("flexhdp train --help", ("-m", "flexhdp", "train", "--help")),
)


def _reference_src(rev: str, scratch: Path) -> Path:
    """The ``src`` folder of git revision ``rev``, extracted under ``scratch``."""
    archive = scratch / "ref.tar"
    with archive.open("wb") as fh:
        subprocess.run(["git", "archive", rev, "src"], cwd=ROOT, stdout=fh, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(scratch, filter="data")
    return scratch / "src"


def _time(src: Path, args: tuple[str, ...]) -> float:
    """Seconds of one process ``python args`` with ``src`` first on its path."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    elapsed = time.perf_counter() - started
    if done.returncode not in (0,):
        raise RuntimeError(f"{args} under {src} failed: {done.stderr.decode()[-500:]}")
    return elapsed


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reference-rev", default="main", help="git revision of the reference")
    p.add_argument("--reference-src", type=Path, help="a reference src folder instead")
    p.add_argument("--repeat", type=int, default=7, help="runs per command and tree (default 7)")
    args = p.parse_args(argv)
    this = ROOT / "src"
    with tempfile.TemporaryDirectory() as scratch:
        ref = args.reference_src or _reference_src(args.reference_rev, Path(scratch))
        label = str(args.reference_src) if args.reference_src else args.reference_rev
        has_fly = (ref / "flexhdp" / "cli" / "fly.py").exists()
        for tree in (ref, this):  # compile the bytecode (and numba's cache) once, untimed
            for name, command in COMMANDS:
                if tree is this or has_fly or "fly" not in name:
                    _time(tree, command)
        rows = []
        for name, command in COMMANDS:
            if "fly" in name and not has_fly:  # a command the reference does not have
                rows.append(
                    (
                        name,
                        float("nan"),
                        statistics.median(_time(this, command) for _ in range(args.repeat)),
                    )
                )
                continue
            times: dict[Path, list[float]] = {ref: [], this: []}
            for _ in range(args.repeat):
                for tree in (ref, this):
                    times[tree].append(_time(tree, command))
            rows.append((name, statistics.median(times[ref]), statistics.median(times[this])))
    print(
        f"median of {args.repeat} whole processes each, the two trees alternating; "
        f"{os.cpu_count()} CPUs"
    )
    print(f"| command | {label} [s] | this tree [s] | ratio |")
    print("|---|---|---|---|")
    for name, a, b in rows:
        ratio = "-" if a != a else f"{b / a:.2f}"
        shown = "-" if a != a else f"{a:.3f}"
        print(f"| `{name}` | {shown} | {b:.3f} | {ratio} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
