"""The golden curve: a seeded short FFA run (expansion included) matches the stored one.

If a change is meant to alter behaviour, regenerate the curve with
``.venv/bin/python tests/mlac/regen_golden.py`` and say so in the changelog.
"""

from __future__ import annotations

import json

import numpy as np
from regen_golden import GOLDEN_OVERRIDES, GOLDEN_PATH, GOLDEN_SEED, golden_run


def test_golden_ffa_curve() -> None:
    stored = json.loads(GOLDEN_PATH.read_text(encoding="utf-8"))
    assert stored["overrides"] == GOLDEN_OVERRIDES and stored["seed"] == GOLDEN_SEED
    run = golden_run()
    assert run["phase"] == stored["phase"] == [1] * 6 + [2] * 6
    assert run["steps"] == stored["steps"]
    assert run["memory_sizes"] == stored["memory_sizes"]
    # Tight tolerance: same code on the same platform reproduces bit for bit; the slack only
    # absorbs a different summation order of a BLAS or CPU.
    np.testing.assert_allclose(run["returns"], stored["returns"], rtol=1e-7)
