"""JAX on its CPU backend with one thread, as torch is pinned for the SB3 baselines.

A study runs one trial per core, so each worker's learner must keep to one thread: torch is
told so with ``torch.set_num_threads(1)``. JAX's CPU client sizes the thread pool that runs a
computation's operations from ``PJRT_NPROC`` (else the CPUs the process may use), and older
XLA CPU runtimes read ``XLA_FLAGS``; both are read once, when JAX starts its CPU client, so
:func:`pin_jax_to_one_cpu_thread` sets them before SBX (which imports JAX) is imported, in
every process that trains or checks an SBX baseline (each loky worker and Dask worker is a
process of its own). It also selects the CPU backend
(``JAX_PLATFORMS=cpu``): a trial's numbers must not depend on whether the machine has a GPU.
"""

from __future__ import annotations

import contextlib
import os
import sys

__all__ = ["ONE_THREAD_ENV", "ONE_THREAD_FLAGS", "jax_started", "pin_jax_to_one_cpu_thread"]

#: The environment that gives JAX's CPU client one computation thread and the CPU backend.
ONE_THREAD_ENV: dict[str, str] = {"PJRT_NPROC": "1", "JAX_PLATFORMS": "cpu"}

#: XLA's CPU flags for one thread (no multi-threaded Eigen kernels, one intra-op thread), which
#: the CPU runtimes before the thunk runtime read.
ONE_THREAD_FLAGS: tuple[str, ...] = (
    "--xla_cpu_multi_thread_eigen=false",
    "intra_op_parallelism_threads=1",
)


def jax_started() -> bool:
    """Whether JAX is imported in this process (its flags can then no longer change)."""
    return "jax" in sys.modules


def pin_jax_to_one_cpu_thread() -> None:
    """Set ``PJRT_NPROC``, ``XLA_FLAGS`` and ``JAX_PLATFORMS`` for one CPU thread, before JAX
    starts.

    Values the user has set stay (``PJRT_NPROC``, ``JAX_PLATFORMS``, and each flag of
    ``XLA_FLAGS``); the ones of :data:`ONE_THREAD_FLAGS` that are missing are added. Once JAX is
    imported the environment no longer matters; the backend is then set through ``jax.config``
    where its client has not started yet.
    """
    flags = os.environ.get("XLA_FLAGS", "").split()
    names = {f.split("=")[0] for f in flags}
    flags += [f for f in ONE_THREAD_FLAGS if f.split("=")[0] not in names]
    os.environ["XLA_FLAGS"] = " ".join(flags)
    for key, value in ONE_THREAD_ENV.items():
        os.environ.setdefault(key, value)
    if jax_started():
        import jax

        # a RuntimeError: the backend already started in this process, as it is
        with contextlib.suppress(RuntimeError):
            jax.config.update("jax_platforms", "cpu")
