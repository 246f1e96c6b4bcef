"""The LLR's samples seen from outside: read-only views, output updates, traces, ages, purge.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

Methods of :class:`~flexhdp.llr.LLR` (its class body names each one), written here because they
are one concept: what a learner does to the samples a query found (eq. 12-13, the ages and traces
of [P] Sec. III.B and III.D) and the end-of-episode purge (eq. 15). They check their arguments
and hand the arrays of the LLR's :class:`~flexhdp.llr.memory.SampleMemory` to the compiled
updates of :mod:`flexhdp.llr._updates`; the memory's content and its neighbour index stay the
memory's to keep.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flexhdp._validation import check_generator, check_real, fail
from flexhdp.llr._arguments import as_delta, as_indices, as_step
from flexhdp.llr._updates import (
    BAD_DELTA,
    BAD_INDEX,
    add_rows_clip,
    add_scalar,
    decay_live,
    reset_ages,
    update_live,
)
from flexhdp.llr.parts import LLRParts

__all__ = [
    "age",
    "ages",
    "clear",
    "clear_traces",
    "decay_traces",
    "feature_scales",
    "features",
    "has_traces",
    "index",
    "inputs",
    "keys",
    "outputs",
    "purge",
    "reset_age",
    "scales",
    "set_traces",
    "traces",
    "update",
    "update_by_traces",
]

_FLOATS = (float, np.float64)


def scales(self: LLRParts) -> np.ndarray:
    """Key divisors of the base inputs, shape (n_inputs,) (a copy)."""
    return self._mem.scales[: self.n_inputs].copy()


def feature_scales(self: LLRParts) -> np.ndarray:
    """Key divisors of every feature, shape (n_features,) (a copy)."""
    return self._mem.scales.copy()


def has_traces(self: LLRParts) -> bool:
    """Whether samples carry eligibility traces."""
    return self._mem.has_traces


def index(self: LLRParts) -> str:
    """The neighbour search: ``"auto"``, ``"kdtree"`` or ``"brute"`` (speed only)."""
    return self._index.mode


def _ro(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def inputs(self: LLRParts) -> np.ndarray:
    """Read-only view of the stored base inputs, shape (N, n_inputs), physical units."""
    return _ro(self._mem.x[: len(self), : self.n_inputs])


def features(self: LLRParts) -> np.ndarray:
    """Read-only view of the stored features, shape (N, n_features), physical units."""
    return _ro(self._mem.x[: len(self)])


def keys(self: LLRParts) -> np.ndarray:
    """Read-only view of the keys ``features / feature_scales``, shape (N, n_features)."""
    return _ro(self._mem.keys_t[:, : len(self)].T)


def outputs(self: LLRParts) -> np.ndarray:
    """Read-only view of the stored outputs, shape (N, n_outputs)."""
    return _ro(self._mem.y[: len(self)])


def ages(self: LLRParts) -> np.ndarray:
    """Read-only view of the ages, shape (N,), seconds since last use as a neighbour."""
    return _ro(self._mem.ages[: len(self)])


def traces(self: LLRParts) -> np.ndarray:
    """Read-only view of the eligibility traces, shape (N,) (zeros without traces)."""
    return _ro(self._mem.traces[: len(self)])


def update(self: LLRParts, indices: Any, delta: Any) -> None:
    """``outputs[indices] += delta``, then clip to the bounds ([P] eq. 12).

    Parameters
    ----------
    indices : array_like of int, shape (n,)
        Sample indices; a repeated index receives each of its increments.
    delta : array_like, shape (n_outputs,) or (n, n_outputs)
        Increment for every listed sample, or one row per index.
    """
    idx = as_indices(indices, "LLR.update")
    m = len(self._variables.outputs)
    d = as_delta(delta, idx.shape[0], m, "LLR.update")
    # the kernel checks that delta is finite, then the indices, before changing anything
    status = add_rows_clip(self._mem.y, self._mem.count, idx, d, self._bounds)
    if status == BAD_DELTA:
        fail("delta", "LLR.update", "finite", d)
    if status == BAD_INDEX:
        _bad_index(self, idx, "update")


def _bad_index(self: LLRParts, idx: np.ndarray, method: str) -> None:
    fail("indices", f"LLR.{method}", f"indices in [0, {len(self)})", idx)


def _need_traces(self: LLRParts, method: str) -> None:
    if not self._mem.has_traces:
        raise RuntimeError(f"LLR.{method} needs traces; construct the LLR with traces=True.")


def set_traces(self: LLRParts, indices: Any, value: float = 1.0) -> None:
    """``traces[indices] = value`` (replacing traces, [P] III.B)."""
    mem = self._mem
    if not mem.has_traces:
        _need_traces(self, "set_traces")
    v = check_real(value, "value", "LLR.set_traces")
    idx = as_indices(indices, "LLR.set_traces")
    if not mem.set_traces(idx, v):
        _bad_index(self, idx, "set_traces")


def decay_traces(self: LLRParts, factor: float) -> None:
    """``traces *= factor`` (z <- gamma lambda z once per step)."""
    mem = self._mem
    if not mem.has_traces:
        _need_traces(self, "decay_traces")
    f = check_real(factor, "factor", "LLR.decay_traces", low=0.0)
    decay_live(mem.traces, mem.live, mem.n_live, f)


def clear_traces(self: LLRParts) -> None:
    """Set every trace to 0 (start of an episode)."""
    _need_traces(self, "clear_traces")
    self._mem.clear_traces()


def update_by_traces(self: LLRParts, step: Any) -> None:
    """``outputs += step * traces``, then clip ([P] eq. 13 with ``step = alpha_cr delta_t``).

    Parameters
    ----------
    step : float or array_like, shape (n_outputs,)
    """
    mem = self._mem
    if not mem.has_traces:
        _need_traces(self, "update_by_traces")
    m = len(self._variables.outputs)
    if type(step) in _FLOATS:
        # a scalar step goes to the kernel as a 1-element array, one step for every output
        s = self._step
        s[0] = step
    else:
        s = as_step(step, m, "LLR.update_by_traces")
    if not update_live(mem.y, mem.traces, mem.live, mem.n_live, s, self._bounds):
        fail("step", "LLR.update_by_traces", f"a finite scalar or shape ({m},)", step)


def reset_age(self: LLRParts, indices: Any) -> None:
    """Set the age of the samples ``indices`` to 0 (they were used as neighbours)."""
    idx = as_indices(indices, "LLR.reset_age")
    if not reset_ages(self._mem.ages, self._mem.count, idx):
        _bad_index(self, idx, "reset_age")


def age(self: LLRParts, dt: float) -> None:
    """Every sample ages by ``dt`` seconds."""
    d = check_real(dt, "dt", "LLR.age", low=0.0)
    mem = self._mem
    add_scalar(mem.ages, mem.count, d)


def purge(self: LLRParts, rng: np.random.Generator, max_age: float = math.inf) -> int:
    """End-of-episode purge ([P] Sec. III.D, eq. 15).

    First every sample with ``age >= max_age`` is deleted. Then, while ``N > capacity``,
    ``N - capacity`` samples are deleted, drawn without replacement with
    ``P(p) = age(p) / sum(age)`` at each draw. Samples of age 0 are never drawn while an older
    one remains; if the draws exhaust the older samples, the rest are drawn uniformly among
    those of age 0 (so an all-zero memory is purged uniformly).

    Parameters
    ----------
    rng : numpy.random.Generator
    max_age : float, default inf
        Maximum age [s] ([P] Table 1: 45 s).

    Returns
    -------
    int
        Number of samples deleted. The surviving samples keep their order; indices from
        earlier queries are invalid afterwards.
    """
    rng = check_generator(rng, "rng", "LLR.purge")
    max_age = check_real(max_age, "max_age", "LLR.purge", low=0.0, allow_inf=True)
    return self._mem.purge(self._settings.capacity, max_age, rng)


def clear(self: LLRParts) -> None:
    """Delete every sample; names, scales, bounds and settings stay."""
    self._mem.keep(np.zeros(0, dtype=np.int64))
