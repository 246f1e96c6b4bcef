"""The golden learning curve: a seeded short FFA run whose numbers are stored in tests/data.

The run is the paper-ffa preset shortened to 12 episodes with the phase change moved to
episode 7 (hold 7-9), so that the expansion of all three memories is exercised. Regenerate
the stored curve only when a change is MEANT to alter behaviour:

    .venv/bin/python tests/mlac/regen_golden.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.config import apply_overrides, load_config
from flexhdp.training import run_trial

GOLDEN_PATH = Path(__file__).resolve().parents[1] / "data" / "golden_ffa.json"
GOLDEN_PRESET = "paper-ffa"
GOLDEN_OVERRIDES = ["episodes=12", "curriculum.phases.0.start_episode=7"]
GOLDEN_SEED = 20180108


def golden_run() -> dict[str, Any]:
    """Run the golden trial and return its curve as JSON-serialisable data."""
    cfg = apply_overrides(load_config(GOLDEN_PRESET), GOLDEN_OVERRIDES)
    result = run_trial(cfg, np.random.SeedSequence(GOLDEN_SEED))
    return {
        "preset": GOLDEN_PRESET,
        "overrides": GOLDEN_OVERRIDES,
        "seed": GOLDEN_SEED,
        "returns": result.returns.tolist(),
        "steps": result.steps.tolist(),
        "memory_sizes": {k: v.tolist() for k, v in result.memory_sizes.items()},
        "phase": result.phase.tolist(),
    }


def main() -> int:
    data = golden_run()
    GOLDEN_PATH.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {GOLDEN_PATH}")
    print("returns:", np.round(data["returns"], 2).tolist())
    return 0


if __name__ == "__main__":
    sys.exit(main())
