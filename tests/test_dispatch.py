"""A trial is bit-identical under every CPU-dispatch setting this machine can run.

numpy picks SIMD kernels by CPU at run time (``NPY_DISABLE_CPU_FEATURES`` turns its dispatch
targets off), OpenBLAS picks its kernels by CPU (``OPENBLAS_CORETYPE`` forces an older core), and
numba compiles for the host CPU (``NUMBA_CPU_NAME=generic`` compiles for a baseline x86-64). An
AVX-512 machine and an AVX2 machine differ in exactly these choices, so a result that does not
change under any of them here is one that does not change between such machines. Each setting
runs tests/dispatch_probe.py in a subprocess, whose digests cover the golden trial bit for bit
and the agent's gradient, the LLR and the plant at random points. A numpy ``@`` in the training
step (BLAS ``dgemv``) fails this test under ``OPENBLAS_CORETYPE=Prescott``.

Not covered, by design: the C library's transcendental functions (the plant's sin and cos).
glibc picks its FMA variants on every CPU with AVX2 and FMA, so AVX2 and AVX-512 machines agree;
``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA`` does change the plant digest (docs/reproduce.md).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import threadpoolctl

PROBE = Path(__file__).resolve().parent / "dispatch_probe.py"

#: OpenBLAS core types and the /proc/cpuinfo flags each needs, oldest first.
OPENBLAS_CORES = (
    ("Prescott", {"pni"}),
    ("Nehalem", {"sse4_2"}),
    ("Sandybridge", {"avx"}),
    ("Haswell", {"avx2", "fma"}),
    ("SkylakeX", {"avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"}),
)


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8")
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def _numpy_targets() -> list[str]:
    """numpy's dispatch targets that this CPU has (the names NPY_DISABLE_CPU_FEATURES takes)."""
    umath = np._core._multiarray_umath
    return [t for t in umath.__cpu_dispatch__ if umath.__cpu_features__.get(t)]


def dispatch_settings() -> dict[str, dict[str, str]]:
    """Forced settings runnable here, by name; "default" is the machine's own choice."""
    settings: dict[str, dict[str, str]] = {"default": {}}
    settings["numba generic"] = {"NUMBA_CPU_NAME": "generic"}
    targets = _numpy_targets()
    # dropping the newest target first, then all of them down to numpy's baseline
    for i in range(len(targets) - 1, -1, -1):
        off = " ".join(targets[i:])
        settings[f"numpy without {off}"] = {"NPY_DISABLE_CPU_FEATURES": off}
    if any(i.get("internal_api") == "openblas" for i in threadpoolctl.threadpool_info()):
        flags = _cpu_flags()
        for core, needs in OPENBLAS_CORES:
            if needs <= flags:
                settings[f"OpenBLAS {core}"] = {"OPENBLAS_CORETYPE": core}
    return settings


def _run_probe(env: dict[str, str]) -> dict[str, str]:
    full = {k: v for k, v in os.environ.items() if k not in _DISPATCH_VARS}
    full.update(env)
    out = subprocess.run(
        [sys.executable, str(PROBE)], env=full, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


_DISPATCH_VARS = ("NUMBA_CPU_NAME", "NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE")


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 dispatch")
def test_trial_is_bit_identical_under_every_dispatch_setting() -> None:
    settings = dispatch_settings()
    # at least the default, numba's generic target, one numpy target and two OpenBLAS cores
    assert len(settings) >= 4, settings
    with ThreadPoolExecutor(max_workers=2) as pool:
        digests = dict(zip(settings, pool.map(_run_probe, settings.values()), strict=True))
    reference = digests["default"]
    assert set(reference) == {"golden", "agent", "llr", "plant"}
    differ = {
        name: sorted(p for p in reference if d[p] != reference[p])
        for name, d in digests.items()
        if d != reference
    }
    assert not differ, f"digests that change with the dispatch setting: {differ}"
