"""The compiled kernels' cache (flexhdp._kernel_cache): a change to a module that a kernel
depends on recompiles the kernel, where numba's own stamps keep its old code.

Each run is a fresh interpreter on a small package in a temporary directory: a kernel in ``a``
calls a kernel of ``b`` and reads one of its constants. The control shows numba's limitation on
the same package without the locator, so the test can tell a stale cache from a fresh one.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from flexhdp import _kernel_cache

A = """
import numba
from pkg.b import SCALE, helper

@numba.njit(cache=True)
def f(x):
    return helper(x) * SCALE
"""

B = """
import numba
SCALE = {scale}

@numba.njit(cache=True)
def helper(x):
    return x + {step}
"""

RUN = """
import sys
from pathlib import Path
sys.path.insert(0, {root!r})
if {install}:
    from flexhdp._kernel_cache import install
    install(Path({root!r}) / "pkg")
from pkg.a import f
value = f(1.0)
print(value, f.stats.cache_hits.get(f.signatures[0], 0))
"""


def _package(root: Path) -> None:
    (root / "pkg").mkdir()
    (root / "pkg" / "__init__.py").write_text("")
    (root / "pkg" / "a.py").write_text(A)
    (root / "pkg" / "b.py").write_text(B.format(scale=2.0, step=1.0))


def _run(root: Path, install: bool) -> tuple[float, int]:
    code = RUN.format(root=str(root), install=install)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300
    )
    value, hits = out.stdout.split()
    return float(value), int(hits)


@pytest.mark.parametrize("install", [True, False])
def test_a_change_to_a_called_module_recompiles_its_callers(tmp_path: Path, install: bool) -> None:
    _package(tmp_path)
    assert _run(tmp_path, install) == (4.0, 0)  # (1 + 1) * 2, compiled
    assert _run(tmp_path, install) == (4.0, 1)  # the same code, from the cache
    # b's kernel and constant change; a's file does not
    (tmp_path / "pkg" / "b.py").write_text(B.format(scale=3.0, step=10.0))
    if install:
        assert _run(tmp_path, install) == (33.0, 0)  # (1 + 10) * 3, compiled again
    else:
        # numba's own stamp is a's file alone: the old code, silently
        assert _run(tmp_path, install) == (4.0, 1)


def test_the_kernel_sources_are_the_modules_compiled_code_can_read() -> None:
    root = Path(_kernel_cache.__file__).resolve().parent
    names = {p.relative_to(root).as_posix() for p in _kernel_cache.kernel_sources(root)}
    # kernels, and a module whose constants a kernel reads (the hover bounds in envs/compiled)
    for name in ("llr/kernels.py", "mlac/episode_kernel.py", "envs/compiled.py"):
        assert name in names
    assert "envs/quadrotor2d.py" in names
    # what no kernel imports, directly or not
    for name in ("cli/__init__.py", "report/reliable.py", "tuning/tuner.py"):
        assert (root / name).is_file() and name not in names


def test_every_flexhdp_kernel_is_stamped_with_the_kernel_sources() -> None:
    from flexhdp.llr.kernels import knn_fit
    from flexhdp.mlac.episode_kernel import episode_steps

    for kernel in (knn_fit, episode_steps):
        locator = kernel._cache._impl.locator
        assert isinstance(locator, _kernel_cache.KernelSourcesLocator)
        stamp = locator.get_source_stamp()
        assert stamp[1] == _kernel_cache._fingerprint(locator.root)
