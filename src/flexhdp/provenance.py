"""Where the results of a run come from: the software that made them and the machine.

:func:`environment_info` records the software: the Python version, the versions of the
packages a study uses, the git commit of the source tree (and whether it was modified) and the
host. The rest of this module records what the floating-point results depend on besides the
code and the seeds.

Two runs of the same study with the same seeds give bit-identical returns on the same machine.
On another machine they may not: the learning loop is chaotic, so a difference in the last bit
of one dot product grows until whole trials take other paths. Such last-bit differences come
from the instructions the numerical libraries pick at run time, which depend on the CPU and on
a few environment variables. :func:`collect` records these facts for ``manifest.json``:

``cpu``
    The CPU model string and the SIMD extensions it has, out of a fixed list
    (:data:`SIMD_FLAGS`: SSE4.2, AVX, AVX2, FMA, the AVX-512 subsets, NEON/ASIMD, SVE, ...).
    FMA contracts ``a * b + c`` with one rounding instead of two, and wider vectors change the
    order of the partial sums of a reduction: each gives different last bits.
``blas``
    Every BLAS/LAPACK/OpenMP library loaded in the process, as :mod:`threadpoolctl` reports it:
    its implementation (``internal_api``), version, the kernel it chose for this CPU
    (``architecture``, e.g. OpenBLAS's ``Haswell`` or ``SkylakeX``), file and threads. OpenBLAS
    picks its kernel at load time, and two kernels sum in different orders.
``numpy``
    numpy's baseline CPU features (compiled in), its dispatchable targets, and the features it
    enabled on this CPU: numpy's universal functions (``sum``, ``exp``, ...) choose their loop at
    run time from these.
``numba``
    The CPU name and features numba's LLVM compiles for: the compiled plant model and function
    approximators use the host's instructions (``NUMBA_CPU_NAME``, ``NUMBA_CPU_FEATURES`` and
    ``NUMBA_ENABLE_AVX`` override them).
``libc``
    The C library and its version: ``exp``, ``sin`` and ``pow`` of the math library differ in
    the last bit between versions, and glibc picks its own variants per CPU.
``python``
    Implementation and version of the interpreter (its ``math`` module and float parsing).
``env``
    The environment variables that change any of the above, where set (:data:`ENV_VARS`).

Only the calling process is described: the trials of a study on a Dask cluster run on the
workers, whose machines are not recorded here. Every part is collected defensively: a file
that is missing or a query that fails gives ``None`` (or an empty list), never an error.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import llvmlite.binding as llvm
import numba
import numpy
import threadpoolctl

__all__ = ["CPUINFO", "ENV_VARS", "SIMD_FLAGS", "collect", "cpu_info", "environment_info"]

#: Where Linux describes the CPU.
CPUINFO = Path("/proc/cpuinfo")

#: SIMD extensions recorded when the CPU has them, in this order (names as in
#: ``/proc/cpuinfo``). x86: SSE to AVX-512 and AMX; Arm: NEON/ASIMD, half precision, dot
#: product, SVE.
SIMD_FLAGS = (
    "sse2",
    "sse3",
    "ssse3",
    "sse4_1",
    "sse4_2",
    "popcnt",
    "avx",
    "f16c",
    "fma",
    "fma4",
    "avx2",
    "bmi1",
    "bmi2",
    "avx512f",
    "avx512dq",
    "avx512cd",
    "avx512bw",
    "avx512vl",
    "avx512ifma",
    "avx512vbmi",
    "avx512vbmi2",
    "avx512_vnni",
    "avx512_bf16",
    "avx512_fp16",
    "avx_vnni",
    "amx_tile",
    "neon",
    "asimd",
    "asimdhp",
    "asimddp",
    "fphp",
    "sve",
    "sve2",
)

#: Environment variables that change which kernels numpy, OpenBLAS, numba or glibc use, or how
#: many threads share a reduction.
ENV_VARS = (
    "OPENBLAS_CORETYPE",
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "MKL_CBWR",
    "NPY_DISABLE_CPU_FEATURES",
    "NPY_ENABLE_CPU_FEATURES",
    "NUMBA_CPU_NAME",
    "NUMBA_CPU_FEATURES",
    "NUMBA_ENABLE_AVX",
    "NUMBA_OPT",
    "GLIBC_TUNABLES",
)

# numpy's names of the same extensions, for machines without /proc/cpuinfo.
_NUMPY_FLAG_NAMES = {
    "SSE2": "sse2",
    "SSE3": "sse3",
    "SSSE3": "ssse3",
    "SSE41": "sse4_1",
    "SSE42": "sse4_2",
    "POPCNT": "popcnt",
    "AVX": "avx",
    "F16C": "f16c",
    "FMA3": "fma",
    "FMA4": "fma4",
    "AVX2": "avx2",
    "BMI": "bmi1",
    "BMI2": "bmi2",
    "AVX512F": "avx512f",
    "AVX512DQ": "avx512dq",
    "AVX512CD": "avx512cd",
    "AVX512BW": "avx512bw",
    "AVX512VL": "avx512vl",
    "AVX512IFMA": "avx512ifma",
    "AVX512VBMI": "avx512vbmi",
    "AVX512VBMI2": "avx512vbmi2",
    "AVX512VNNI": "avx512_vnni",
    "AVX512BF16": "avx512_bf16",
    "AVX512FP16": "avx512_fp16",
    "NEON": "neon",
    "ASIMD": "asimd",
    "ASIMDHP": "asimdhp",
    "ASIMDDP": "asimddp",
    "FPHP": "fphp",
    "SVE": "sve",
}

# Keys of /proc/cpuinfo that name the model (x86, then Arm, POWER, RISC-V, s390x).
_MODEL_KEYS = ("model name", "Processor", "cpu model", "cpu", "uarch", "machine")
_FLAG_KEYS = ("flags", "Features", "features", "isa")


def collect() -> dict[str, Any]:
    """The machine, libraries and settings that decide the last bits of a run's results.

    Returns
    -------
    dict
        ``{"cpu": {"model", "simd_flags", "source"}, "blas": [{"user_api", "internal_api",
        "version", "architecture", "threading_layer", "filepath", "num_threads"}, ...],
        "numpy": {"version", "baseline", "dispatch", "enabled"} or None, "numba": {"version",
        "cpu_name", "cpu_features"} or None, "libc": {"name", "version"}, "python":
        {"implementation", "version"}, "env": {name: value}}``; JSON serialisable. See the
        module docstring for why each matters.
    """
    numpy_info = _numpy_features()
    return {
        "cpu": cpu_info(numpy_enabled=None if numpy_info is None else numpy_info["enabled"]),
        "blas": _blas(),
        "numpy": numpy_info,
        "numba": _numba(),
        "libc": _libc(),
        "python": {
            "implementation": platform.python_implementation(),
            "version": platform.python_version(),
        },
        "env": {name: os.environ[name] for name in ENV_VARS if name in os.environ},
    }


def cpu_info(
    path: str | os.PathLike[str] | None = None, *, numpy_enabled: list[str] | None = None
) -> dict[str, Any]:
    """The CPU model string and its SIMD extensions out of :data:`SIMD_FLAGS`.

    Parameters
    ----------
    path : path-like, optional
        A ``/proc/cpuinfo`` file; default :data:`CPUINFO`.
    numpy_enabled : list of str, optional
        numpy's enabled CPU features (numpy's names, e.g. ``"AVX2"``), used for the flags when
        the file cannot be read.

    Returns
    -------
    dict
        ``{"model": str or None, "simd_flags": list of str or None, "source": str}``.
        ``source`` is ``"/proc/cpuinfo"`` when the file was read; otherwise the model comes
        from the platform (``sysctl`` on macOS, :func:`platform.processor` elsewhere) and the
        flags from numpy (``source`` ``"platform"``), or are None when numpy has none either.
    """
    file = Path(CPUINFO if path is None else path)
    try:
        text = file.read_text(encoding="utf-8", errors="replace")
    except OSError:
        text = ""
    model, flags = _parse_cpuinfo(text)
    if model is not None or flags is not None:
        return {
            "model": model,
            "simd_flags": None if flags is None else [f for f in SIMD_FLAGS if f in flags],
            "source": str(file),
        }
    simd = None
    if numpy_enabled:
        have = {_NUMPY_FLAG_NAMES[n] for n in numpy_enabled if n in _NUMPY_FLAG_NAMES}
        simd = [f for f in SIMD_FLAGS if f in have]
    return {"model": _platform_model(), "simd_flags": simd, "source": "platform"}


def _parse_cpuinfo(text: str) -> tuple[str | None, set[str] | None]:
    """Model string and flag set of the first processor that lists them."""
    fields: dict[str, str] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            fields.setdefault(key.strip(), value.strip())
    model = next((fields[k] for k in _MODEL_KEYS if fields.get(k)), None)
    raw = next((fields[k] for k in _FLAG_KEYS if k in fields), None)
    flags = None if raw is None else set(raw.lower().split())
    if flags is not None and "pni" in flags:  # Linux calls SSE3 "pni" (Prescott New Instr.)
        flags.add("sse3")
    return model, flags


def _platform_model() -> str | None:
    if sys.platform == "darwin":
        try:
            out = subprocess.run(
                ["sysctl", "-n", "machdep.cpu.brand_string"],
                capture_output=True,
                text=True,
                timeout=5,
            )
            if out.returncode == 0 and out.stdout.strip():
                return out.stdout.strip()
        except (OSError, subprocess.SubprocessError):
            pass
    return platform.processor() or platform.machine() or None


def _blas() -> list[dict[str, Any]]:
    """threadpoolctl's view of the loaded BLAS/OpenMP libraries.

    numpy and scipy.linalg are imported first, so that the list does not depend on what the
    process happened to have loaded already.
    """
    # Imported for its side effect, here rather than at the top: scipy is slow to import, and
    # only a study's manifest needs its BLAS loaded.
    import scipy.linalg  # noqa: F401

    keys = (
        "user_api",
        "internal_api",
        "version",
        "architecture",
        "threading_layer",
        "prefix",
        "filepath",
        "num_threads",
    )
    try:
        info = threadpoolctl.threadpool_info()
    except Exception:  # a broken library must not stop a study
        return []
    return [{k: lib.get(k) for k in keys if k in lib} for lib in info]


def _numpy_features() -> dict[str, Any]:
    umath: Any = None
    for name in ("numpy._core._multiarray_umath", "numpy.core._multiarray_umath"):
        try:
            umath = __import__(name, fromlist=["__cpu_features__"])
            break
        except ImportError:
            continue
    features = getattr(umath, "__cpu_features__", None)
    return {
        "version": numpy.__version__,
        "baseline": list(getattr(umath, "__cpu_baseline__", []) or []),
        "dispatch": list(getattr(umath, "__cpu_dispatch__", []) or []),
        "enabled": sorted(k for k, v in features.items() if v) if features else [],
    }


def _numba() -> dict[str, Any]:
    config: Any = numba.config
    try:
        cpu_name = getattr(config, "CPU_NAME", None) or llvm.get_host_cpu_name()
    except Exception:
        cpu_name = None
    features: list[str] | str | None
    if getattr(config, "CPU_FEATURES", None):
        features = str(config.CPU_FEATURES)  # NUMBA_CPU_FEATURES, as numba compiles with it
    else:
        try:  # numba's own view: the host's features less AVX where NUMBA_ENABLE_AVX=0
            # numba.core is internal and may move between versions: imported where it is guarded.
            from numba.core.codegen import get_host_cpu_features

            flat = str(get_host_cpu_features())
            features = sorted(f[1:] for f in flat.split(",") if f.startswith("+"))
        except Exception:
            try:
                features = sorted(k for k, v in llvm.get_host_cpu_features().items() if v)
            except Exception:  # llvmlite raises RuntimeError where LLVM cannot tell
                features = None
    return {"version": numba.__version__, "cpu_name": cpu_name, "cpu_features": features}


def _libc() -> dict[str, str | None]:
    try:
        name, version = platform.libc_ver()
    except (OSError, ValueError):
        name, version = "", ""
    return {"name": name or None, "version": version or None}


#: The packages whose versions :func:`environment_info` records (None where not installed).
_PACKAGES = (
    "flexhdp",
    "numpy",
    "scipy",
    "numba",
    "llvmlite",
    "threadpoolctl",
    "gymnasium",
    "joblib",
    "matplotlib",
    "tqdm",
    "tomli_w",
    "distributed",
)


def environment_info() -> dict[str, Any]:
    """Versions, git commit and host, for ``manifest.json``.

    Returns
    -------
    dict
        ``{"python": ..., "packages": {name: version or None}, "git": {"commit", "dirty"} or
        None, "host": {"name", "platform", "machine", "cpu_count"}}``.
    """
    packages: dict[str, str | None] = {}
    for name in _PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {
        "python": sys.version.split()[0],
        "packages": packages,
        "git": _git_info(),
        "host": {
            "name": platform.node(),
            "platform": platform.platform(),
            "machine": platform.machine(),
            "cpu_count": os.cpu_count(),
        },
    }


def _git_info() -> dict[str, Any] | None:
    """Commit of the source tree the package was imported from, if it is a git checkout, and
    whether the package's files differ from it (``dirty``)."""
    src = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=src, capture_output=True, text=True, timeout=10
        )
        if commit.returncode != 0:
            return None
        # Only the package's own source counts: results written into the checkout do not.
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=normal", "--", "."],
            cwd=src,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit.stdout.strip(), "dirty": bool(status.stdout.strip())}
