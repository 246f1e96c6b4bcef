"""The flexible Local Linear Regression (LLR) function approximator.

Implements [P] Sec. III.A (eq. 9-11), III.D (memory management, eq. 15), III.E and IV.

[P] Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

An :class:`LLR` stores samples ``[x | y]`` and answers a query ``x_q`` with the affine least-squares
fit on the ``k`` nearest stored samples (eq. 9-11, Moore-Penrose pseudo-inverse), the Jacobian of
that fit, and the neighbours themselves, so the caller can update their outputs, reset their ages
and set their traces. Memory management follows Sec. III.D: a distance-tolerance insertion rule,
the age of a sample counted from its last use as a neighbour, and the age-weighted purge of eq. 15.
The memory is flexible (Sec. IV): it gains and loses inputs and outputs, and gains and loses
higher-order terms of its inputs, keeping its samples.

The search is exact brute force in key space (``key = x / scales``), which replaces the KD-tree of
Sec. III.E: the neighbours are the same, with no rebuild after each insertion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from flexhdp.llr import expansion, kernels
from flexhdp.llr._validation import (
    check_array,
    check_choice,
    check_generator,
    check_int,
    check_name,
    check_real,
    fail,
)
from flexhdp.llr.memory import SampleMemory

__all__ = ["LLR", "LLRQuery"]

_OWNER = "LLR"
# Spare slots above the capacity: the samples added during one episode before the purge.
_SLACK = 512
# Placeholders passed to the insertion kernel when no query is reused (never written).
_NO_INDICES = np.empty(0, dtype=np.int64)
_NO_DISTANCES = np.empty(0)
_F64 = np.dtype(np.float64)
_I64 = np.dtype(np.int64)
_FLOATS = (float, np.float64)


def _as_float64(value: Any) -> np.ndarray:
    """``np.ascontiguousarray(value, dtype=float64)``, returning the usual argument (a
    C-contiguous float64 array) at once: the per-step calls of an agent pass those."""
    if type(value) is np.ndarray and value.dtype is _F64 and value.flags.c_contiguous:
        return value
    return np.ascontiguousarray(value, dtype=np.float64)


class LLRQuery(NamedTuple):
    """Result of :meth:`LLR.query`.

    Attributes
    ----------
    value : ndarray, shape (n_outputs,)
        Prediction ``y_hat = beta [x_q; 1]`` saturated to the output bounds (eq. 11).
    jacobian : ndarray, shape (n_outputs, n_inputs)
        ``d y_hat / d x_q`` of the local affine model in physical units: the first n columns of
        ``beta`` (chain rule through derived inputs). Not affected by the saturation.
    indices : ndarray, shape (min(k, N),), int64
        The neighbours, nearest first; valid until the memory is next purged, cleared or changed
        structurally.
    distances : ndarray, shape (min(k, N),)
        Their Euclidean distances to the query in key space.
    fitted : bool
        False when fewer than k samples were stored (the ``fewer_than_k`` rule applied).
    """

    value: np.ndarray
    jacobian: np.ndarray
    indices: np.ndarray
    distances: np.ndarray
    fitted: bool


_new_tuple = tuple.__new__


class _Derived(NamedTuple):
    name: str
    of: tuple[str, ...]
    power: int
    scale: float


def _vector(value: Any, param: str, size: int, method: str) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of shape ``(size,)``, or the error of
    ``LLR.<method>`` naming ``param``."""
    arr = _as_float64(value)
    if arr.shape != (size,):
        fail(param, f"LLR.{method}", f"an array of shape ({size},)", f"shape {arr.shape}")
    return arr


def _names(value: Any, param: str, n: int, prefix: str) -> tuple[str, ...]:
    if value is None:
        return tuple(f"{prefix}{i}" for i in range(n))
    if isinstance(value, str) or not isinstance(value, Sequence):
        fail(param, _OWNER, f"a sequence of {n} distinct non-empty str", value, TypeError)
    names = tuple(value)
    if len(names) != n or not all(isinstance(s, str) and s for s in names) or len(set(names)) != n:
        fail(param, _OWNER, f"a sequence of {n} distinct non-empty str", value)
    return names


class LLR:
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
    fewer_than_k : {"zero", "fit"}, default "zero"
        With fewer than ``k`` stored samples a query returns value 0 and Jacobian 0 (``"zero"``,
        [P]) or fits the samples there are (``"fit"``). Either way ``fitted`` is
        False; with no samples the value is 0 (saturated to the bounds).
    input_names, output_names : sequence of str, optional
        Variable names (default ``x0, x1, ...`` and ``y0, y1, ...``), used by the structural
        changes.
    traces : bool, default False
        Keep an eligibility trace per sample ([P] eq. 13).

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
        fewer_than_k: str = "zero",
        input_names: Sequence[str] | None = None,
        output_names: Sequence[str] | None = None,
        traces: bool = False,
    ) -> None:
        n_in = check_int(n_inputs, "n_inputs", _OWNER, 1)
        n_out = check_int(n_outputs, "n_outputs", _OWNER, 1)
        k = check_int(k, "k", _OWNER, 1)
        capacity = check_int(capacity, "capacity", _OWNER, 1)
        if capacity < k:
            fail("capacity", _OWNER, f"an int >= k = {k}", capacity)
        w = check_array(scales, "scales", _OWNER, (n_in,))
        if not (w > 0).all():
            fail("scales", _OWNER, f"an array of shape ({n_in},) of positive numbers", w)
        tol = check_real(tolerance, "tolerance", _OWNER, minimum=0.0)
        lo, hi = self._check_bounds(output_bounds, n_out)
        ridge = check_real(ridge, "ridge", _OWNER, minimum=0.0)
        mode = check_choice(fewer_than_k, "fewer_than_k", _OWNER, ("zero", "fit"))
        names_in = _names(input_names, "input_names", n_in, "x")
        names_out = _names(output_names, "output_names", n_out, "y")
        if not isinstance(traces, bool | np.bool_):
            fail("traces", _OWNER, "a bool", traces, TypeError)

        self._k = k
        self._capacity = capacity
        self._tolerance = tol
        self._ridge = ridge
        self._fewer_than_k = mode
        self._fit_fewer = mode == "fit"
        self._lo = lo
        self._hi = hi
        self._input_names = names_in
        self._output_names = names_out
        self._derived: tuple[_Derived, ...] = ()
        self._mem = SampleMemory(n_in, n_out, w, bool(traces), capacity + _SLACK)
        self._step = np.empty(1)  # a scalar step of update_by_traces, as the kernel takes it
        self._refresh_derived()

    # ------------------------------------------------------------------ validation
    @staticmethod
    def _check_bounds(bounds: Any, n_out: int) -> tuple[np.ndarray, np.ndarray]:
        if bounds is None:
            return np.full(n_out, -np.inf), np.full(n_out, np.inf)
        b = check_array(bounds, "output_bounds", _OWNER, (n_out, 2), allow_inf=True)
        if not (b[:, 0] <= b[:, 1]).all():
            fail("output_bounds", _OWNER, f"an array of shape ({n_out}, 2) with low <= high", b)
        return b[:, 0].copy(), b[:, 1].copy()

    def _refresh_derived(self) -> None:
        n_d = len(self._derived)
        pos = {name: i for i, name in enumerate(self._input_names)}
        self._d_i = np.array([pos[d.of[0]] for d in self._derived], dtype=np.int64).reshape(n_d)
        self._d_j = np.array(
            [pos[d.of[1]] if len(d.of) == 2 else -1 for d in self._derived], dtype=np.int64
        ).reshape(n_d)
        self._d_pow = np.array([d.power for d in self._derived], dtype=np.int64).reshape(n_d)
        self._eps_eff = self._tolerance * math.sqrt(self.n_features)
        self._refresh_static()

    def _refresh_static(self) -> None:
        # the kernel arguments that change only with the structure or the settings, bundled
        # once so that a query or an insertion does not look each of them up
        self._static = (
            self._mem.scales,
            self._d_i,
            self._d_j,
            self._d_pow,
            self._k,
            self._fit_fewer,
            self._ridge,
            self._lo,
            self._hi,
        )
        self._static_insert = (
            self._mem.scales,
            self._d_i,
            self._d_j,
            self._d_pow,
            self._k,
            self._eps_eff,
            self._lo,
            self._hi,
        )

    def _indices(self, indices: Any, method: str) -> np.ndarray:
        # the usual argument, the indices of a query as returned, is taken as it is
        if (
            type(indices) is np.ndarray
            and indices.dtype is _I64
            and indices.ndim == 1
            and indices.flags.c_contiguous
        ):
            return indices
        idx = np.asarray(indices)
        if idx.ndim == 0:
            idx = idx.reshape(1)
        if idx.ndim != 1 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
            fail("indices", f"LLR.{method}", "a 1-D array of int", indices, TypeError)
        return np.ascontiguousarray(idx, dtype=np.int64)

    def _bad_index(self, idx: np.ndarray, method: str) -> None:
        fail("indices", f"LLR.{method}", f"indices in [0, {len(self)})", idx)

    # ------------------------------------------------------------------ properties
    def __len__(self) -> int:
        return self._mem.count

    def __repr__(self) -> str:
        return (
            f"LLR(inputs={self.feature_names}, outputs={self._output_names}, k={self._k}, "
            f"capacity={self._capacity}, N={len(self)})"
        )

    @property
    def n_inputs(self) -> int:
        """Number of base inputs (the length of a query)."""
        return len(self._input_names)

    @property
    def n_features(self) -> int:
        """Dimension of key space: base inputs plus derived inputs."""
        return len(self._input_names) + len(self._derived)

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return len(self._output_names)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the base inputs."""
        return self._input_names

    @property
    def derived_names(self) -> tuple[str, ...]:
        """Names of the derived inputs, in feature order after the base inputs."""
        return tuple(d.name for d in self._derived)

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Base then derived input names (the columns of :attr:`features`)."""
        return self._input_names + self.derived_names

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the outputs."""
        return self._output_names

    @property
    def k(self) -> int:
        """Number of neighbours of a fit; settable (an int in [1, capacity])."""
        return self._k

    @k.setter
    def k(self, value: int) -> None:
        v = check_int(value, "k", _OWNER, 1)
        if v > self._capacity:
            fail("k", _OWNER, f"an int in [1, capacity = {self._capacity}]", value)
        self._k = v
        self._refresh_static()

    @property
    def capacity(self) -> int:
        """N_max kept by :meth:`purge`; settable (an int >= k)."""
        return self._capacity

    @capacity.setter
    def capacity(self, value: int) -> None:
        v = check_int(value, "capacity", _OWNER, 1)
        if v < self._k:
            fail("capacity", _OWNER, f"an int >= k = {self._k}", value)
        self._capacity = v

    @property
    def tolerance(self) -> float:
        """Per-dimension insertion tolerance eps; settable (a finite real >= 0)."""
        return self._tolerance

    @tolerance.setter
    def tolerance(self, value: float) -> None:
        self._tolerance = check_real(value, "tolerance", _OWNER, minimum=0.0)
        self._eps_eff = self._tolerance * math.sqrt(self.n_features)
        self._refresh_static()

    @property
    def effective_tolerance(self) -> float:
        """``tolerance * sqrt(n_features)``, the threshold on the mean neighbour distance."""
        return self._eps_eff

    @property
    def ridge(self) -> float:
        """Ridge weight of the fit."""
        return self._ridge

    @property
    def fewer_than_k(self) -> str:
        """Behaviour with fewer than k samples: ``"zero"`` or ``"fit"``."""
        return self._fewer_than_k

    @property
    def has_traces(self) -> bool:
        """Whether samples carry eligibility traces."""
        return self._mem.has_traces

    @property
    def scales(self) -> np.ndarray:
        """Key divisors of the base inputs, shape (n_inputs,) (a copy)."""
        return self._mem.scales[: self.n_inputs].copy()

    @property
    def feature_scales(self) -> np.ndarray:
        """Key divisors of every feature, shape (n_features,) (a copy)."""
        return self._mem.scales.copy()

    @property
    def output_bounds(self) -> np.ndarray | None:
        """``[low, high]`` per output, shape (n_outputs, 2), or None when no output is bounded."""
        if np.isinf(self._lo).all() and np.isinf(self._hi).all():
            return None
        return np.stack([self._lo, self._hi], axis=1)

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
        return self._query(_vector(x, "x", len(self._input_names), "query"))

    def query_unchecked(self, x: np.ndarray) -> LLRQuery:
        """:meth:`query` without the conversion and shape check, for hot loops.

        ``x`` must already be a C-contiguous float64 array (other dtypes or layouts compile
        another specialisation of the kernel). A wrong length or a non-finite value is still
        rejected, by the kernel.
        """
        return self._query(x)

    def _query(self, xq: np.ndarray) -> LLRQuery:
        mem = self._mem
        kk = min(self._k, mem.count)
        value = np.empty(mem.y.shape[1])
        jac = np.empty((value.shape[0], xq.shape[0]))
        idx = np.empty(kk, np.int64)
        dist = np.empty(kk)
        status = kernels.knn_fit(
            mem.keys_t, mem.x, mem.y, mem.count, xq, *self._static, mem.d2, value, jac, idx, dist
        )
        if status < 0:
            if status == -1:
                fail("x", "LLR.query", "finite", xq)
            fail("x", "LLR.query", f"an array of shape ({self.n_inputs},)", f"shape {xq.shape}")
        # tuple.__new__ skips the generated keyword-argument __new__ of the NamedTuple (a few
        # tenths of a microsecond on every query)
        return _new_tuple(LLRQuery, (value, jac, idx, dist, status == 1))

    def neighbours(self, x: Any) -> tuple[np.ndarray, np.ndarray]:
        """The k nearest samples of ``x`` without a fit.

        Returns
        -------
        indices : ndarray, shape (min(k, N),), int64
        distances : ndarray, shape (min(k, N),)
            Key-space Euclidean distances, nearest first.
        """
        xq = _vector(x, "x", len(self._input_names), "neighbours")
        mem = self._mem
        feat = np.empty(self.n_features)
        key = np.empty(self.n_features)
        if not kernels.features(xq, mem.scales, self._d_i, self._d_j, self._d_pow, feat, key):
            fail("x", "LLR.neighbours", "finite", xq)
        kk = min(self._k, mem.count)
        idx = np.empty(kk, dtype=np.int64)
        dist = np.empty(kk)
        kernels.knn(mem.keys_t, mem.count, key, self._k, mem.d2, idx, dist)
        return idx, dist

    # ------------------------------------------------------------------ insertion
    def _insert(
        self, x: Any, y: Any, query: LLRQuery | None, tolerance_rule: bool, method: str
    ) -> bool:
        xq = _vector(x, "x", len(self._input_names), method)
        yq = _vector(y, "y", len(self._output_names), method)
        mem = self._mem
        if mem.count >= mem.ages.shape[0]:  # no free slot
            mem.reserve_one()
        if query is None:
            have = False
            q_idx = _NO_INDICES
            q_dist = _NO_DISTANCES
        else:
            if not isinstance(query, LLRQuery):
                fail("query", f"LLR.{method}", "an LLRQuery or None", query, TypeError)
            have = True
            q_idx = query.indices
            if not (type(q_idx) is np.ndarray and q_idx.dtype is _I64 and q_idx.flags.c_contiguous):
                q_idx = np.ascontiguousarray(q_idx, dtype=np.int64)
            q_dist = _as_float64(query.distances)
        status = kernels.try_insert(
            mem.keys_t,
            mem.x,
            mem.y,
            mem.ages,
            mem.count,
            xq,
            yq,
            tolerance_rule,
            have,
            q_idx,
            q_dist,
            mem.d2,
            *self._static_insert,
        )
        if status == kernels.ADDED:
            mem.insert_slot()
            return True
        if status == kernels.REJECTED:
            return False
        if status == kernels.BAD_X:
            fail("x", f"LLR.{method}", "finite", xq)
        if status == kernels.BAD_Y:
            fail("y", f"LLR.{method}", "finite", yq)
        fail(
            "query",
            f"LLR.{method}",
            f"the LLRQuery of this x on this memory ({min(self._k, len(self))} neighbours "
            "with matching distances)",
            query,
        )
        return False  # unreachable: fail raises

    def add(self, x: Any, y: Any, query: LLRQuery | None = None) -> bool:
        """Insert ``[x | y]`` by the actor/critic rule of [P] Sec. III.D.

        The sample is added iff its minimum neighbour distance is > 0 (no exact duplicate key)
        and its mean distance to the ``min(k, N)`` nearest samples is
        ``>= tolerance * sqrt(n_features)`` or ``N < k``. The new sample has age 0, trace 0 and
        outputs clipped to the bounds; it is stored at index ``len(self) - 1``.

        Parameters
        ----------
        x : array_like, shape (n_inputs,)
        y : array_like, shape (n_outputs,)
        query : LLRQuery, optional
            The result of ``query(x)`` on this memory in its current state; its neighbours are
            reused instead of a second search (checked for consistency).

        Returns
        -------
        bool
            Whether the sample was added.
        """
        return self._insert(x, y, query, True, "add")

    def insert(self, x: Any, y: Any, query: LLRQuery | None = None) -> bool:
        """Insert ``[x | y]`` unless its key is an exact duplicate ([P] Sec. III.D).

        The caller applies the prediction-error rule first. Parameters and result as :meth:`add`.
        """
        return self._insert(x, y, query, False, "insert")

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
        idx = self._indices(indices, "update")
        m = len(self._output_names)
        d = np.asarray(delta, dtype=np.float64)  # keeps a scalar 0-d, so that it is rejected
        if d.shape == (m,):
            d = d.reshape(1, m)
        elif d.shape != (idx.shape[0], m):
            fail("delta", "LLR.update", f"an array of shape ({m},) or ({idx.shape[0]}, {m})", d)
        d = np.ascontiguousarray(d)
        # the kernel checks that delta is finite, then the indices, before changing anything
        status = kernels.add_rows_clip(self._mem.y, self._mem.count, idx, d, self._lo, self._hi)
        if status == -1:
            fail("delta", "LLR.update", "finite", d)
        if status == 0:
            self._bad_index(idx, "update")

    def _need_traces(self, method: str) -> None:
        if not self._mem.has_traces:
            raise RuntimeError(f"LLR.{method} needs traces; construct the LLR with traces=True.")

    def set_traces(self, indices: Any, value: float = 1.0) -> None:
        """``traces[indices] = value`` (replacing traces, [P] III.B)."""
        mem = self._mem
        if not mem.has_traces:
            self._need_traces("set_traces")
        v = check_real(value, "value", "LLR.set_traces")
        idx = self._indices(indices, "set_traces")
        if not mem.set_traces(idx, v):
            self._bad_index(idx, "set_traces")

    def decay_traces(self, factor: float) -> None:
        """``traces *= factor`` (z <- gamma lambda z once per step)."""
        mem = self._mem
        if not mem.has_traces:
            self._need_traces("decay_traces")
        f = check_real(factor, "factor", "LLR.decay_traces", minimum=0.0)
        kernels.decay_live(mem.traces, mem.live, mem.n_live, f)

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
            s = np.asarray(step, dtype=np.float64)
            if s.shape == ():
                s = np.full(1, float(s))
            elif s.shape != (m,):
                fail("step", "LLR.update_by_traces", f"a finite scalar or shape ({m},)", step)
            s = np.ascontiguousarray(s)
        if not kernels.update_live(mem.y, mem.traces, mem.live, mem.n_live, s, self._lo, self._hi):
            fail("step", "LLR.update_by_traces", f"a finite scalar or shape ({m},)", step)

    # ------------------------------------------------------------------ ages and purge
    def reset_age(self, indices: Any) -> None:
        """Set the age of the samples ``indices`` to 0 (they were used as neighbours)."""
        idx = self._indices(indices, "reset_age")
        if not kernels.reset_ages(self._mem.ages, self._mem.count, idx):
            self._bad_index(idx, "reset_age")

    def age(self, dt: float) -> None:
        """Every sample ages by ``dt`` seconds."""
        d = check_real(dt, "dt", "LLR.age", minimum=0.0)
        mem = self._mem
        kernels.add_scalar(mem.ages, mem.count, d)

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
        max_age = check_real(max_age, "max_age", "LLR.purge", minimum=0.0, allow_inf=True)
        n = len(self)
        ages = self._mem.ages[:n]
        keep = np.flatnonzero(ages < max_age)
        excess = keep.shape[0] - self._capacity
        if excess > 0:
            w = ages[keep]
            positive = np.flatnonzero(w > 0)
            if positive.shape[0] > excess:
                p = w[positive] / w[positive].sum()
                drop = positive[rng.choice(positive.shape[0], size=excess, replace=False, p=p)]
            else:
                zero = np.flatnonzero(w <= 0)
                rest = excess - positive.shape[0]
                pick = rng.choice(zero.shape[0], size=rest, replace=False)
                drop = np.concatenate([positive, zero[pick]])
            mask = np.ones(keep.shape[0], dtype=bool)
            mask[drop] = False
            keep = keep[mask]
        removed = n - keep.shape[0]
        if removed:
            self._mem.keep(keep)
        return removed

    def clear(self) -> None:
        """Delete every sample; names, scales, bounds and settings stay."""
        self._mem.keep(np.zeros(0, dtype=np.int64))

    # ------------------------------------------------------------------ structural changes
    def _position(self, index: int | None, n: int, method: str) -> int:
        if index is None:
            return n
        i = check_int(index, "index", f"LLR.{method}", 0)
        if i > n:
            fail("index", f"LLR.{method}", f"an int in [0, {n}]", index)
        return i

    def _new_name(self, name: Any, method: str) -> str:
        name = check_name(name, "name", f"LLR.{method}")
        taken = self.feature_names if method != "add_output" else self._output_names
        if name in taken:
            fail("name", f"LLR.{method}", f"a name not already in {taken}", name)
        return name

    def _load(
        self,
        x: np.ndarray,
        y: np.ndarray,
        ages: np.ndarray,
        traces: np.ndarray,
        scales: np.ndarray,
    ) -> None:
        self._mem.load(x, y, ages, traces, scales, max(self._capacity, x.shape[0]) + _SLACK)

    def add_input(
        self,
        name: str,
        *,
        scale: float,
        method: str = "clone",
        mean: float = 0.0,
        std: float = 1.0,
        n_clones: int = 3,
        rng: np.random.Generator | None = None,
        index: int | None = None,
    ) -> None:
        """Gain an input ([P] Sec. IV item 1, state- or action-space expansion).

        Parameters
        ----------
        name : str
            New input name (not yet an input or derived input).
        scale : float
            Its key divisor (> 0).
        method : {"clone", "zero", "gauss"}, default "clone"
            ``"zero"``: the new coordinate of every sample is 0. ``"gauss"``: drawn per sample
            from N(mean, std^2). ``"clone"``: N samples become ``n_clones * N``; each copy keeps
            its parent's inputs, outputs, age and trace and draws its own coordinate from
            N(mean, std^2) ([P] Fig. 4; copies of one sample are adjacent).
        mean, std : float
            Gaussian parameters in the input's physical unit (std >= 0; > 0 for cloning with
            ``n_clones > 1``, so that copies do not collide).
        n_clones : int, default 3
            Copies per sample (``"clone"``).
        rng : numpy.random.Generator
            Required by ``"gauss"`` and ``"clone"``.
        index : int, optional
            Position among the base inputs (default: last). Derived inputs stay after the base
            inputs.

        Notes
        -----
        The insertion threshold becomes ``tolerance * sqrt(n_features + 1)``. Capacity and k do
        not change; call :meth:`purge` to return to the capacity.
        """
        meth = "add_input"
        owner = f"LLR.{meth}"
        name = self._new_name(name, meth)
        sc = check_real(scale, "scale", owner, minimum=0.0, strict=True)
        method = check_choice(method, "method", owner, ("clone", "zero", "gauss"))
        mu = check_real(mean, "mean", owner)
        sd = check_real(std, "std", owner, minimum=0.0)
        nc = check_int(n_clones, "n_clones", owner, 1)
        if method == "clone" and nc > 1 and sd == 0.0:
            fail("std", owner, "> 0 when cloning (copies would have identical keys)", std)
        if method != "zero":
            rng = check_generator(rng, "rng", owner)
        pos = self._position(index, self.n_inputs, meth)
        x, y, ages, tr = self._mem.snapshot()
        x2, y2, a2, t2 = expansion.gain_input(
            x, y, ages, tr, method=method, mean=mu, std=sd, n_clones=nc, rng=rng, index=pos
        )
        scales = np.insert(self._mem.scales, pos, sc)
        if method == "clone" and nc > 1:
            x2, y2, a2, t2 = expansion.merge_duplicate_keys(x2, x2 / scales, y2, a2, t2)
        self._input_names = (*self._input_names[:pos], name, *self._input_names[pos:])
        self._load(x2, y2, a2, t2, scales)
        self._refresh_derived()

    def remove_input(self, name: str) -> None:
        """Lose an input ([P] Sec. IV item 3): project the samples onto the other inputs.

        Samples whose keys become identical are merged into one at the position of the first:
        its input, the mean of their outputs, their minimum age and their maximum trace. So
        :meth:`add_input` followed by :meth:`remove_input` of the same name gives back the
        original memory exactly. A base input used by a derived input cannot be removed (remove
        the derived input first); at least one base input must remain.
        """
        owner = "LLR.remove_input"
        name = check_name(name, "name", owner)
        if name not in self._input_names:
            extra = " (use remove_derived_input)" if name in self.derived_names else ""
            fail("name", owner, f"one of the inputs {self._input_names}{extra}", name)
        users = [d.name for d in self._derived if name in d.of]
        if users:
            fail("name", owner, f"an input not used by the derived inputs {users}", name)
        if self.n_inputs == 1:
            fail("name", owner, "an input of an LLR with more than one input", name)
        pos = self._input_names.index(name)
        x, y, ages, tr = self._mem.snapshot()
        x2 = expansion.lose_column(x, pos)
        scales = np.delete(self._mem.scales, pos)
        x2, y2, a2, t2 = expansion.merge_duplicate_keys(x2, x2 / scales, y, ages, tr)
        self._input_names = self._input_names[:pos] + self._input_names[pos + 1 :]
        self._load(x2, y2, a2, t2, scales)
        self._refresh_derived()

    def add_output(
        self,
        name: str,
        *,
        method: str = "zero",
        mean: float = 0.0,
        std: float = 1.0,
        bounds: Any = None,
        rng: np.random.Generator | None = None,
        index: int | None = None,
    ) -> None:
        """Gain an output ([P] Sec. IV item 2, e.g. an action variable of the actor).

        Parameters
        ----------
        name : str
        method : {"zero", "gauss"}, default "zero"
            Every sample's new output is 0, or drawn from N(mean, std^2); clipped to ``bounds``.
        mean, std : float
        bounds : (low, high), optional
            Bounds of the new output (default unbounded).
        rng : numpy.random.Generator
            Required by ``"gauss"``.
        index : int, optional
            Position among the outputs (default: last).
        """
        meth = "add_output"
        owner = f"LLR.{meth}"
        name = self._new_name(name, meth)
        method = check_choice(method, "method", owner, ("zero", "gauss"))
        mu = check_real(mean, "mean", owner)
        sd = check_real(std, "std", owner, minimum=0.0)
        if bounds is None:
            low, high = -np.inf, np.inf
        else:
            b = check_array(bounds, "bounds", owner, (2,), allow_inf=True)
            if b[0] > b[1]:
                fail("bounds", owner, "(low, high) with low <= high", bounds)
            low, high = float(b[0]), float(b[1])
        if method == "gauss":
            rng = check_generator(rng, "rng", owner)
        pos = self._position(index, self.n_outputs, meth)
        x, y, ages, tr = self._mem.snapshot()
        y2 = expansion.gain_output(
            y, method=method, mean=mu, std=sd, low=low, high=high, rng=rng, index=pos
        )
        self._lo = np.insert(self._lo, pos, low)
        self._hi = np.insert(self._hi, pos, high)
        self._output_names = (*self._output_names[:pos], name, *self._output_names[pos:])
        self._load(x, y2, ages, tr, self._mem.scales)
        self._refresh_static()

    def remove_output(self, name: str) -> None:
        """Lose an output ([P] Sec. IV item 4); the other outputs and all samples stay."""
        owner = "LLR.remove_output"
        name = check_name(name, "name", owner)
        if name not in self._output_names:
            fail("name", owner, f"one of the outputs {self._output_names}", name)
        if self.n_outputs == 1:
            fail("name", owner, "an output of an LLR with more than one output", name)
        pos = self._output_names.index(name)
        x, y, ages, tr = self._mem.snapshot()
        self._lo = np.delete(self._lo, pos)
        self._hi = np.delete(self._hi, pos)
        self._output_names = self._output_names[:pos] + self._output_names[pos + 1 :]
        self._load(x, expansion.lose_column(y, pos), ages, tr, self._mem.scales)
        self._refresh_static()

    def add_derived_input(
        self, name: str, *, of: Sequence[str], scale: float, power: int = 2
    ) -> None:
        """Change the order ([P] Sec. IV item 5): add a higher-order term of the base inputs.

        ``of=(a, b)`` adds the product ``x_a * x_b`` (``(a, a)`` is the square); ``of=(a,)``
        adds ``x_a ** power``. The term of every stored sample is computed from its inputs, so
        no knowledge is invented. Queries keep taking the base inputs; the LLR computes the term
        and the Jacobian is the total derivative with respect to the base inputs.

        Parameters
        ----------
        name : str
        of : sequence of one or two base input names
        scale : float
            Key divisor of the new term (> 0), in the term's unit.
        power : int, default 2
            Exponent (>= 2) when ``of`` names one input.
        """
        owner = "LLR.add_derived_input"
        name = self._new_name(name, "add_derived_input")
        if isinstance(of, str) or not isinstance(of, Sequence) or len(of) not in (1, 2):
            fail("of", owner, "a tuple of one or two base input names", of, TypeError)
        of_t = tuple(of)
        for o in of_t:
            if o not in self._input_names:
                fail("of", owner, f"names among the base inputs {self._input_names}", of)
        sc = check_real(scale, "scale", owner, minimum=0.0, strict=True)
        pw = check_int(power, "power", owner, 2) if len(of_t) == 1 else 1
        d = _Derived(name, of_t, pw, sc)
        i = self._input_names.index(of_t[0])
        j = self._input_names.index(of_t[1]) if len(of_t) == 2 else -1
        x, y, ages, tr = self._mem.snapshot()
        col = expansion.derived_column(x[:, : self.n_inputs], i, j, pw)
        if not np.isfinite(col / sc).all():
            fail("of", owner, "inputs whose term is finite for every stored sample", of)
        x2 = np.concatenate([x, col[:, None]], axis=1)
        scales = np.append(self._mem.scales, sc)
        self._derived = (*self._derived, d)
        self._load(x2, y, ages, tr, scales)
        self._refresh_derived()

    def remove_derived_input(self, name: str) -> None:
        """Change the order back: drop a derived input. No samples merge (the term was a function
        of the remaining inputs)."""
        owner = "LLR.remove_derived_input"
        name = check_name(name, "name", owner)
        names = self.derived_names
        if name not in names:
            fail("name", owner, f"one of the derived inputs {names}", name)
        pos = names.index(name)
        x, y, ages, tr = self._mem.snapshot()
        col = self.n_inputs + pos
        scales = np.delete(self._mem.scales, col)
        self._derived = self._derived[:pos] + self._derived[pos + 1 :]
        self._load(expansion.lose_column(x, col), y, ages, tr, scales)
        self._refresh_derived()
