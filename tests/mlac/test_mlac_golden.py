"""The golden curve: a seeded short FFA run (expansion included) matches the stored one.

If a change is meant to alter behaviour, regenerate the curve with
``.venv/bin/python tests/mlac/regen_golden.py`` and say so in the changelog.

Exact where it is exact by construction. Every operation of a trial runs in a fixed order: the
reductions of the step are compiled loops (flexhdp.mlac.equations, flexhdp.llr.kernels), the rest
is elementwise IEEE arithmetic, and nothing goes through a CPU-dispatched BLAS or SIMD kernel
(tests/test_dispatch.py forces every dispatch path it can and requires identical bits). What is
left to the platform is the C library's sin, cos and asin in the plant: glibc's x86-64 versions
give the same bits on every CPU with AVX2 and FMA, so on Linux x86-64 the stored curve must be
met exactly. Elsewhere (another libm, another architecture) the curve is compared over the
episodes before chaos amplifies a last-bit difference: measured between an AVX-512 and an AVX2
machine when the step still used BLAS, the returns agreed exactly in episodes 1-2 and to
relative 1e-12 in episode 3, 2e-10 in 6, 2e-9 in 9, 1.4e-8 in 11 and 7.6e-4 in 12, with the same
steps and memory sizes throughout. So the first 11 episodes are compared at rtol 1e-6 (70x the
largest difference measured there) and their steps and memory sizes exactly.
"""

from __future__ import annotations

import json
import platform

import numpy as np
from regen_golden import GOLDEN_OVERRIDES, GOLDEN_PATH, GOLDEN_SEED, golden_run

#: Platforms whose C library makes the whole trial exact by construction.
EXACT_PLATFORM = (
    platform.system() == "Linux"
    and platform.machine() == "x86_64"
    and platform.libc_ver()[0] == "glibc"
)
#: Episodes compared on other platforms, and their relative tolerance (see the module docstring).
HORIZON, RTOL = 11, 1e-6


def test_golden_ffa_curve() -> None:
    stored = json.loads(GOLDEN_PATH.read_text(encoding="utf-8"))
    assert stored["overrides"] == GOLDEN_OVERRIDES and stored["seed"] == GOLDEN_SEED
    run = golden_run()
    assert run["phase"] == stored["phase"] == [1] * 6 + [2] * 6
    if EXACT_PLATFORM:
        assert run["steps"] == stored["steps"]
        assert run["memory_sizes"] == stored["memory_sizes"]
        assert run["returns"] == stored["returns"]  # bit for bit
        return
    h = HORIZON
    assert run["steps"][:h] == stored["steps"][:h]
    for name, sizes in stored["memory_sizes"].items():
        assert run["memory_sizes"][name][:h] == sizes[:h], name
    np.testing.assert_allclose(run["returns"][:h], stored["returns"][:h], rtol=RTOL)
