"""Per candidate: how often it was tried, its score against the round's control (the median of
(score - control) / |control|), and how often it was kept; from a study's decisions.csv.

    python tries.py STUDY_DIR
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from flexhdp.results import read_decisions

rows = read_decisions(Path(sys.argv[1]) / "decisions.csv")
gain: dict[tuple[str, str], list[float]] = defaultdict(list)
kept: dict[tuple[str, str], int] = defaultdict(int)
added: dict[tuple[str, str], int] = defaultdict(int)
for r in rows:
    key = (r["agent"], r["candidate"])
    if r["event"] == "tried" and r["candidate"] != "control":
        gain[key].append((r["score"] - r["baseline"]) / abs(r["baseline"]))
    elif r["event"] == "keep":
        kept[key] += 1
    elif r["event"] == "add":
        added[key] += 1
print("| agent | candidate | tried | median gain over the control | kept | added on correlation |")
print("|---|---|---|---|---|---|")
for key in sorted(set(gain) | set(added)):
    g = gain.get(key, [])
    median = f"{np.median(g):+.0%}" if g else ""
    print(f"| {key[0]} | `{key[1]}` | {len(g)} | {median} | {kept[key]} | {added[key]} |")
