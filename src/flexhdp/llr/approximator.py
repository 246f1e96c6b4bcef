"""The flexible Local Linear Regression (LLR) function approximator.

Implements [P] Sec. III.A (eq. 9-11), III.D (memory management, eq. 15), III.E and IV.

[P] Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

An :class:`LLR` stores samples ``[x | y]`` and answers a query ``x_q`` with the affine least-squares
fit on the ``k`` nearest stored samples (eq. 9-11, Moore-Penrose pseudo-inverse), the Jacobian of
that fit, and the neighbours themselves, so the caller can update their outputs, reset their ages
and set their traces. Memory management follows Sec. III.D: a distance-tolerance insertion rule,
the age of a sample counted from its last use as a neighbour, and the age-weighted purge of eq. 15.
The memory is flexible (Sec. IV): it gains and loses inputs and outputs, and gains and loses
higher-order terms of its inputs, keeping its samples (:mod:`flexhdp.llr.structure`).

The search is exact in key space (``key = x / scales``): a k-d tree with a scanned buffer of the
samples inserted since its build, or brute force on small memories (the ``index`` switch). It
replaces the KD-tree of Sec. III.E, which is rebuilt after each insertion; the neighbours are the
same, bit for bit, whichever search runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from flexhdp._validation import (
    check_array,
    check_bool,
    check_choice,
    check_generator,
    check_int,
    check_real,
    fail,
)
from flexhdp.llr._arguments import (
    as_bounds,
    as_delta,
    as_indices,
    as_names,
    as_step,
    as_vector,
)
from flexhdp.llr._index import search
from flexhdp.llr._insertion import Insertion
from flexhdp.llr._updates import (
    BAD_DELTA,
    BAD_INDEX,
    add_rows_clip,
    add_scalar,
    decay_live,
    reset_ages,
    update_live,
)
from flexhdp.llr.kernels import (
    BAD_X,
    FITTED,
    features,
    knn_fit,
)
from flexhdp.llr.memory import INDEX_MODES, SampleMemory
from flexhdp.llr.query import LLRQuery
from flexhdp.llr.structure import EXTRAPOLATIONS, SLACK, WEIGHTINGS

__all__ = ["LLR"]

_OWNER = "LLR"
_FLOATS = (float, np.float64)
# module globals, not np.empty / np.int64 looked up per call (0.1-0.2 us per array of a query)
_empty = np.empty
_I64 = np.dtype(np.int64)
# tuple.__new__ skips the generated keyword-argument __new__ of the NamedTuple (a few tenths of a
# microsecond on every query)
_new_tuple = tuple.__new__


class LLR(Insertion):
    """Flexible Local Linear Regression memory with kNN affine fits ([P] Sec. III.A).

    Parameters
    ----------
    n_inputs : int
        Number of inputs n (>= 1), in the order of ``input_names``.
    n_outputs : int
        Number of outputs m (>= 1).
    k : int
        Number of nearest neighbours of a fit (>= 1).
    capacity : int
        Maximum number of samples N_max kept by :meth:`purge` (>= k). Between purges the memory
        may hold more.
    scales : array_like, shape (n_inputs,)
        Positive key divisors w, ``key = x / w`` ([P] Table 1). A larger scale makes a variable
        count less in the distance.
    tolerance : float, default 0.0
        Per-dimension insertion tolerance eps of [P] Table 2; :meth:`add` compares the mean
        neighbour distance with ``tolerance * sqrt(n_features)``.
    output_bounds : array_like, shape (n_outputs, 2), optional
        ``[low, high]`` per output (``+-inf`` allowed). Predictions are saturated and stored
        outputs clipped to them.
    ridge : float, default 0.0
        Ridge weight r of ``beta = Y X^T (X X^T + r I)^-1``; 0 gives the pseudo-inverse of eq. 10.
    weighting : {"uniform", "tricube"}, default "uniform"
        Weights of the neighbours in the fit: equal (eq. 10), or the tricube kernel
        ``(1 - (d / d_k)^3)^3`` of the key distance relative to the k-th neighbour's.
    extrapolation : {"linear", "nearest"}, default "linear"
        Outside the box the neighbours' inputs span: the affine model (eq. 9), or the nearest
        neighbour's output with a zero Jacobian (Grondman's robust LLR).
    max_condition : float, default inf
        Conditioning guard: when finite (> 1), the slopes are fitted on the neighbours' keys
        centred at their mean, by an SVD truncated at ``max(sigma) / max_condition``, so that a
        direction of key space the neighbours do not span gets slope 0. inf is eq. 10's fit.
    fewer_than_k : {"zero", "fit"}, default "zero"
        With fewer than ``k`` stored samples a query returns value 0 and Jacobian 0 (``"zero"``,
        [P]) or fits the samples there are (``"fit"``). Either way ``fitted`` is
        False; with no samples the value is 0 (saturated to the bounds).
    input_names, output_names : sequence of str, optional
        Variable names (default ``x0, x1, ...`` and ``y0, y1, ...``), used by the structural
        changes.
    traces : bool, default False
        Keep an eligibility trace per sample ([P] eq. 13).
    index : {"auto", "kdtree", "brute"}, default "auto"
        The neighbour search: ``"kdtree"`` always searches an exact k-d tree (rebuilt after a
        purge, a clear or a structural change, and when the samples inserted since its build
        pass max(512, N / 16)); ``"brute"`` always scans every key; ``"auto"`` uses the tree
        from ``100 * 1.5**n_features`` samples on, where it is faster. All three give the same
        neighbours, distances and fits, bit for bit: the choice changes only the speed.

    Notes
    -----
    Queries take the base inputs only; derived inputs (:meth:`add_derived_input`) are computed from
    them. ``n_features`` counts both and is the dimension of key space.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        *,
        k: int,
        capacity: int,
        scales: Any,
        tolerance: float = 0.0,
        output_bounds: Any = None,
        ridge: float = 0.0,
        weighting: str = "uniform",
        extrapolation: str = "linear",
        max_condition: float = math.inf,
        fewer_than_k: str = "zero",
        input_names: Sequence[str] | None = None,
        output_names: Sequence[str] | None = None,
        traces: bool = False,
        index: str = "auto",
    ) -> None:
        n_in = check_int(n_inputs, "n_inputs", _OWNER, low=1)
        n_out = check_int(n_outputs, "n_outputs", _OWNER, low=1)
        k = check_int(k, "k", _OWNER, low=1)
        capacity = check_int(capacity, "capacity", _OWNER, low=1)
        if capacity < k:
            fail("capacity", _OWNER, f"an int >= k = {k}", capacity)
        w = check_array(scales, "scales", _OWNER, (n_in,))
        if not (w > 0).all():
            fail("scales", _OWNER, f"a real array of shape ({n_in},) with entries > 0", w)
        tol = check_real(tolerance, "tolerance", _OWNER, low=0.0)
        bounds = as_bounds(output_bounds, n_out, _OWNER)
        ridge = check_real(ridge, "ridge", _OWNER, low=0.0)
        weighting = check_choice(weighting, "weighting", _OWNER, WEIGHTINGS)
        extrapolation = check_choice(extrapolation, "extrapolation", _OWNER, EXTRAPOLATIONS)
        max_condition = check_real(
            max_condition, "max_condition", _OWNER, low=1.0, low_inclusive=False, allow_inf=True
        )
        mode = check_choice(fewer_than_k, "fewer_than_k", _OWNER, ("zero", "fit"))
        names_in = as_names(input_names, "input_names", n_in, "x", _OWNER)
        names_out = as_names(output_names, "output_names", n_out, "y", _OWNER)
        has_traces = check_bool(traces, "traces", _OWNER)
        index = check_choice(index, "index", _OWNER, INDEX_MODES)

        self._k = k
        self._capacity = capacity
        self._tolerance = tol
        self._ridge = ridge
        self._weighting = weighting
        self._extrapolation = extrapolation
        self._max_condition = max_condition
        self._fewer_than_k = mode
        self._fit_fewer = mode == "fit"
        self._bounds = bounds
        self._input_names = names_in
        self._output_names = names_out
        self._derived = ()
        self._mem = SampleMemory(n_in, n_out, w, has_traces, capacity + SLACK, index)
        self._step = np.empty(1)  # a scalar step of update_by_traces, as the kernel takes it
        self._refresh_derived()

    # ------------------------------------------------------------------ properties
    def __len__(self) -> int:
        return self._mem.count

    def __repr__(self) -> str:
        return (
            f"LLR(inputs={self.feature_names}, outputs={self._output_names}, k={self._k}, "
            f"capacity={self._capacity}, N={len(self)})"
        )

    @property
    def has_traces(self) -> bool:
        """Whether samples carry eligibility traces."""
        return self._mem.has_traces

    @property
    def index(self) -> str:
        """The neighbour search: ``"auto"``, ``"kdtree"`` or ``"brute"`` (speed only)."""
        return self._mem.index_mode

    @staticmethod
    def _ro(a: np.ndarray) -> np.ndarray:
        v = a.view()
        v.flags.writeable = False
        return v

    @property
    def inputs(self) -> np.ndarray:
        """Read-only view of the stored base inputs, shape (N, n_inputs), physical units."""
        return self._ro(self._mem.x[: len(self), : self.n_inputs])

    @property
    def features(self) -> np.ndarray:
        """Read-only view of the stored features, shape (N, n_features), physical units."""
        return self._ro(self._mem.x[: len(self)])

    @property
    def keys(self) -> np.ndarray:
        """Read-only view of the keys ``features / feature_scales``, shape (N, n_features)."""
        return self._ro(self._mem.keys_t[:, : len(self)].T)

    @property
    def outputs(self) -> np.ndarray:
        """Read-only view of the stored outputs, shape (N, n_outputs)."""
        return self._ro(self._mem.y[: len(self)])

    @property
    def ages(self) -> np.ndarray:
        """Read-only view of the ages, shape (N,), seconds since last use as a neighbour."""
        return self._ro(self._mem.ages[: len(self)])

    @property
    def traces(self) -> np.ndarray:
        """Read-only view of the eligibility traces, shape (N,) (zeros without traces)."""
        return self._ro(self._mem.traces[: len(self)])

    # ------------------------------------------------------------------ query
    def query(self, x: Any) -> LLRQuery:
        """Fit the k nearest samples of ``x`` and predict ([P] eq. 9-11).

        Parameters
        ----------
        x : array_like, shape (n_inputs,)
            Query in physical units (base inputs only).

        Returns
        -------
        LLRQuery
            ``value`` (n_outputs,), ``jacobian`` (n_outputs, n_inputs), ``indices`` and
            ``distances`` (min(k, N),), ``fitted``.
        """
        return self._query(as_vector(x, "x", len(self._input_names), "LLR.query"), False)

    def query_unchecked(self, x: np.ndarray, reset_age: bool = False) -> LLRQuery:
        """:meth:`query` without the conversion and shape check, for hot loops.

        ``x`` must already be a C-contiguous float64 array (other dtypes or layouts compile
        another specialisation of the kernel). A wrong length or a non-finite value is still
        rejected, by the kernel. ``reset_age`` True also does ``reset_age(indices)`` of the
        result, in the same kernel call.
        """
        return self._query(x, reset_age)

    def _query(self, xq: np.ndarray, reset_age: bool) -> LLRQuery:
        mem = self._mem
        count = mem.count
        k = self._k
        kk = k if k < count else count
        m = mem.y.shape[1]
        value = _empty(m)
        jac = _empty((m, xq.shape[0]))
        idx = _empty(kk, _I64)
        dist = _empty(kk)
        status = knn_fit(
            mem.arrays,
            mem.index,
            count,
            self._feature_map,
            self._fit_settings,
            xq,
            value,
            jac,
            idx,
            dist,
            reset_age,
        )
        if status < 0:
            if status == BAD_X:
                fail("x", "LLR.query", "finite", xq)
            fail("x", "LLR.query", f"an array of shape ({self.n_inputs},)", f"shape {xq.shape}")
        return _new_tuple(LLRQuery, (value, jac, idx, dist, status == FITTED))

    def neighbours(self, x: Any) -> tuple[np.ndarray, np.ndarray]:
        """The k nearest samples of ``x`` without a fit.

        Returns
        -------
        indices : ndarray, shape (min(k, N),), int64
        distances : ndarray, shape (min(k, N),)
            Key-space Euclidean distances, nearest first.
        """
        xq = as_vector(x, "x", len(self._input_names), "LLR.neighbours")
        mem = self._mem
        feat = np.empty(self.n_features)
        key = np.empty(self.n_features)
        if not features(xq, self._feature_map, feat, key):
            fail("x", "LLR.neighbours", "finite", xq)
        kk = min(self._k, mem.count)
        idx = np.empty(kk, dtype=np.int64)
        dist = np.empty(kk)
        search(mem.index, mem.keys_t, mem.count, key, self._k, mem.d2, idx, dist)
        return idx, dist

    # ------------------------------------------------------------------ output updates
    def update(self, indices: Any, delta: Any) -> None:
        """``outputs[indices] += delta``, then clip to the bounds ([P] eq. 12).

        Parameters
        ----------
        indices : array_like of int, shape (n,)
            Sample indices; a repeated index receives each of its increments.
        delta : array_like, shape (n_outputs,) or (n, n_outputs)
            Increment for every listed sample, or one row per index.
        """
        idx = as_indices(indices, "LLR.update")
        m = len(self._output_names)
        d = as_delta(delta, idx.shape[0], m, "LLR.update")
        # the kernel checks that delta is finite, then the indices, before changing anything
        status = add_rows_clip(self._mem.y, self._mem.count, idx, d, self._bounds)
        if status == BAD_DELTA:
            fail("delta", "LLR.update", "finite", d)
        if status == BAD_INDEX:
            self._bad_index(idx, "update")

    def _bad_index(self, idx: np.ndarray, method: str) -> None:
        fail("indices", f"LLR.{method}", f"indices in [0, {len(self)})", idx)

    def _need_traces(self, method: str) -> None:
        if not self._mem.has_traces:
            raise RuntimeError(f"LLR.{method} needs traces; construct the LLR with traces=True.")

    def set_traces(self, indices: Any, value: float = 1.0) -> None:
        """``traces[indices] = value`` (replacing traces, [P] III.B)."""
        mem = self._mem
        if not mem.has_traces:
            self._need_traces("set_traces")
        v = check_real(value, "value", "LLR.set_traces")
        idx = as_indices(indices, "LLR.set_traces")
        if not mem.set_traces(idx, v):
            self._bad_index(idx, "set_traces")

    def decay_traces(self, factor: float) -> None:
        """``traces *= factor`` (z <- gamma lambda z once per step)."""
        mem = self._mem
        if not mem.has_traces:
            self._need_traces("decay_traces")
        f = check_real(factor, "factor", "LLR.decay_traces", low=0.0)
        decay_live(mem.traces, mem.live, mem.n_live, f)

    def clear_traces(self) -> None:
        """Set every trace to 0 (start of an episode)."""
        self._need_traces("clear_traces")
        self._mem.clear_traces()

    def update_by_traces(self, step: Any) -> None:
        """``outputs += step * traces``, then clip ([P] eq. 13 with ``step = alpha_cr delta_t``).

        Parameters
        ----------
        step : float or array_like, shape (n_outputs,)
        """
        mem = self._mem
        if not mem.has_traces:
            self._need_traces("update_by_traces")
        m = len(self._output_names)
        if type(step) in _FLOATS:
            # a scalar step goes to the kernel as a 1-element array, one step for every output
            s = self._step
            s[0] = step
        else:
            s = as_step(step, m, "LLR.update_by_traces")
        if not update_live(mem.y, mem.traces, mem.live, mem.n_live, s, self._bounds):
            fail("step", "LLR.update_by_traces", f"a finite scalar or shape ({m},)", step)

    # ------------------------------------------------------------------ ages and purge
    def reset_age(self, indices: Any) -> None:
        """Set the age of the samples ``indices`` to 0 (they were used as neighbours)."""
        idx = as_indices(indices, "LLR.reset_age")
        if not reset_ages(self._mem.ages, self._mem.count, idx):
            self._bad_index(idx, "reset_age")

    def age(self, dt: float) -> None:
        """Every sample ages by ``dt`` seconds."""
        d = check_real(dt, "dt", "LLR.age", low=0.0)
        mem = self._mem
        add_scalar(mem.ages, mem.count, d)

    def purge(self, rng: np.random.Generator, max_age: float = math.inf) -> int:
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
        return self._mem.purge(self._capacity, max_age, rng)

    def clear(self) -> None:
        """Delete every sample; names, scales, bounds and settings stay."""
        self._mem.keep(np.zeros(0, dtype=np.int64))
