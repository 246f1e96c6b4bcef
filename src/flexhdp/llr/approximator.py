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

An :class:`LLR` is made of parts, each with its own responsibility: its
:class:`~flexhdp.llr.variables.Variables` (the names and the outputs' bounds), its
:class:`~flexhdp.llr.settings.Settings` (k, capacity, tolerance, the fit's switches), its
:class:`~flexhdp.llr.memory.SampleMemory` (the samples) and its
:class:`~flexhdp.llr.search_index.SearchIndex` (the neighbour index the samples are searched by,
which the memory keeps current as it moves the keys). From the parts it builds the kernels'
records (:mod:`flexhdp.llr.records`) whenever one of them changes, so that a query or an
insertion passes them as they are.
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
    check_int,
    fail,
)
from flexhdp.llr import insertion, samples, structure, view
from flexhdp.llr._arguments import (
    as_bounds,
    as_names,
    as_vector,
)
from flexhdp.llr._index import search
from flexhdp.llr.kernels import (
    BAD_X,
    FITTED,
    features,
    knn_query,
)
from flexhdp.llr.memory import SampleMemory
from flexhdp.llr.parts import Change
from flexhdp.llr.query import LLRQuery, llr_query
from flexhdp.llr.records import feature_map, fit_settings, insert_settings
from flexhdp.llr.search_index import INDEX_MODES, SearchIndex
from flexhdp.llr.settings import Settings
from flexhdp.llr.variables import Variables

__all__ = ["LLR"]

_OWNER = "LLR"
#: Spare slots above the capacity: the samples added during one episode before the purge.
SLACK = 512
# module globals, not np.empty / np.int64 looked up per call (0.1-0.2 us per array of a query)
_empty = np.empty
_I64 = np.dtype(np.int64)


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
        Per-dimension insertion tolerance eps of [P] Table 2; :meth:`add` by
        :attr:`Rule.TOLERANCE <flexhdp.llr.Rule.TOLERANCE>` compares the mean neighbour
        distance with ``tolerance * sqrt(n_features)``.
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
        The neighbour search: ``"kdtree"`` always searches an exact k-d tree (built again
        after a clear or a structural change, compacted by a purge, and rebuilt when the
        samples inserted since its build pass max(1024, N / 8),
        :func:`flexhdp.llr.search_index.buffer_limit`); ``"brute"`` always scans every key;
        ``"auto"`` uses the tree from ``100 * 1.5**n_features`` samples on
        (:func:`flexhdp.llr.search_index.crossover`), where it is faster. All three give the same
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
        settings = Settings(
            k=k,
            capacity=capacity,
            tolerance=tolerance,
            ridge=ridge,
            weighting=weighting,
            extrapolation=extrapolation,
            max_condition=max_condition,
            fewer_than_k=fewer_than_k,
        )
        w = check_array(scales, "scales", _OWNER, (n_in,))
        if not (w > 0).all():
            fail("scales", _OWNER, f"a real array of shape ({n_in},) with entries > 0", w)
        variables = Variables(
            inputs=as_names(input_names, "input_names", n_in, "x", _OWNER),
            outputs=as_names(output_names, "output_names", n_out, "y", _OWNER),
            derived=(),
            bounds=as_bounds(output_bounds, n_out, _OWNER),
        )
        has_traces = check_bool(traces, "traces", _OWNER)
        index = check_choice(index, "index", _OWNER, INDEX_MODES)
        self._settings = settings
        self._variables = variables
        self._index = SearchIndex(index)
        self._mem = SampleMemory(n_in, n_out, w, has_traces, settings.capacity + SLACK, self._index)
        self._step = np.empty(1)  # a scalar step of update_by_traces, as the kernel takes it
        self._refresh_records()

    def _refresh_records(self) -> None:
        # The kernels' records, built from the parts whenever one of them changes, so that a
        # query or an insertion does not look each field up. Each is made by its factory.
        settings = self._settings
        variables = self._variables
        bounds = variables.bounds
        n_features = variables.n_features
        self._bounds = bounds
        self._feature_map = feature_map(scales=self._mem.scales, derived=variables.derived_table())
        self._fit_settings = fit_settings(
            k=settings.k,
            fit_fewer=settings.fewer_than_k == "fit",
            ridge=settings.ridge,
            bounds=bounds,
            weighting=settings.weighting_code,
            extrapolation=settings.extrapolation_code,
            max_condition=settings.max_condition,
        )
        self._insert_settings = insert_settings(
            k=settings.k, eps_eff=settings.effective_tolerance(n_features), bounds=bounds
        )

    # ------------------------------------------------------------------ properties
    def __len__(self) -> int:
        return self._mem.count

    def __repr__(self) -> str:
        return (
            f"LLR(inputs={self.feature_names}, outputs={self.output_names}, k={self.k}, "
            f"capacity={self.capacity}, N={len(self)})"
        )

    def query_records(self) -> tuple[Any, Any, int, Any, Any]:
        """The records one query's kernel reads: ``(samples, index, count, feature map, fit
        settings)``, the arguments of :func:`~flexhdp.llr.kernels.knn_fit` before the query.

        For compiled callers that query the memory read-only, as :meth:`query` does (a compiled
        greedy flight): the same kernel on the same records gives the same numbers. The records
        change with the memory; take them anew after any insertion or structural change.
        """
        mem = self._mem
        return mem.arrays, self._index.record, mem.count, self._feature_map, self._fit_settings

    # ------------------------------------------------------------------ settings (its Settings)
    @property
    def k(self) -> int:
        """Number of neighbours of a fit; settable (an int in [1, capacity])."""
        return self._settings.k

    @k.setter
    def k(self, value: int) -> None:
        self._settings.set_k(value)
        self._refresh_records()

    @property
    def capacity(self) -> int:
        """N_max kept by :meth:`purge`; settable (an int >= k)."""
        return self._settings.capacity

    @capacity.setter
    def capacity(self, value: int) -> None:
        self._settings.set_capacity(value)

    @property
    def tolerance(self) -> float:
        """Per-dimension insertion tolerance eps; settable (a finite real >= 0)."""
        return self._settings.tolerance

    @tolerance.setter
    def tolerance(self, value: float) -> None:
        self._settings.set_tolerance(value)
        self._refresh_records()

    @property
    def effective_tolerance(self) -> float:
        """``tolerance * sqrt(n_features)``, the threshold on the mean neighbour distance."""
        return self._settings.effective_tolerance(self._variables.n_features)

    @property
    def ridge(self) -> float:
        """Ridge weight of the fit."""
        return self._settings.ridge

    @property
    def weighting(self) -> str:
        """Weights of the neighbours in the fit: ``"uniform"`` or ``"tricube"``."""
        return self._settings.weighting

    @property
    def extrapolation(self) -> str:
        """Outside the neighbours' box: ``"linear"`` or ``"nearest"``."""
        return self._settings.extrapolation

    @property
    def max_condition(self) -> float:
        """The conditioning guard of the fit (inf: none)."""
        return self._settings.max_condition

    @property
    def fewer_than_k(self) -> str:
        """Behaviour with fewer than k samples: ``"zero"`` or ``"fit"``."""
        return self._settings.fewer_than_k

    # ------------------------------------------------------------------ variables (its Variables)
    @property
    def n_inputs(self) -> int:
        """Number of base inputs (the length of a query)."""
        return len(self._variables.inputs)

    @property
    def n_features(self) -> int:
        """Dimension of key space: base inputs plus derived inputs."""
        return self._variables.n_features

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return len(self._variables.outputs)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the base inputs."""
        return self._variables.inputs

    @property
    def derived_names(self) -> tuple[str, ...]:
        """Names of the derived inputs, in feature order after the base inputs."""
        return self._variables.derived_names

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Base then derived input names (the columns of :attr:`features`)."""
        return self._variables.feature_names

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the outputs."""
        return self._variables.outputs

    @property
    def output_bounds(self) -> np.ndarray | None:
        """``[low, high]`` per output, shape (n_outputs, 2), or None when no output is bounded."""
        bounds = self._variables.bounds
        if np.isinf(bounds).all():
            return None
        return bounds.T.copy()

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
        return self._query(as_vector(x, "x", len(self._variables.inputs), "LLR.query"), False)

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
        k = self._settings.k
        kk = k if k < count else count
        m = mem.y.shape[1]
        value = _empty(m)
        jac = _empty((m, xq.shape[0]))
        idx = _empty(kk, _I64)
        dist = _empty(kk)
        status = knn_query(
            mem.arrays,
            self._index.record,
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
        return llr_query(
            value=value, jacobian=jac, indices=idx, distances=dist, fitted=status == FITTED
        )

    def neighbours(self, x: Any) -> tuple[np.ndarray, np.ndarray]:
        """The k nearest samples of ``x`` without a fit.

        Returns
        -------
        indices : ndarray, shape (min(k, N),), int64
        distances : ndarray, shape (min(k, N),)
            Key-space Euclidean distances, nearest first.
        """
        xq = as_vector(x, "x", len(self._variables.inputs), "LLR.neighbours")
        mem = self._mem
        feat = np.empty(self.n_features)
        key = np.empty(self.n_features)
        if not features(xq, self._feature_map, feat, key):
            fail("x", "LLR.neighbours", "finite", xq)
        k = self._settings.k
        kk = min(k, mem.count)
        idx = np.empty(kk, dtype=np.int64)
        dist = np.empty(kk)
        search(self._index.record, mem.keys_t, mem.count, key, k, mem.d2, idx, dist)
        return idx, dist

    # ------------------------------------------------------------------ the other methods
    # Each concept's methods live in the module of that concept; the class names them here.
    add = insertion.add
    # the memory as a compiled caller's kernel takes it (flexhdp.llr.view)
    kernel_view = view.kernel_view
    settle = view.settle
    # the samples: read-only views, output updates, traces, ages, purge (flexhdp.llr.samples)
    scales = property(samples.scales)
    feature_scales = property(samples.feature_scales)
    has_traces = property(samples.has_traces)
    index = property(samples.index)
    inputs = property(samples.inputs)
    features = property(samples.features)
    keys = property(samples.keys)
    outputs = property(samples.outputs)
    ages = property(samples.ages)
    traces = property(samples.traces)
    update = samples.update
    set_traces = samples.set_traces
    decay_traces = samples.decay_traces
    clear_traces = samples.clear_traces
    update_by_traces = samples.update_by_traces
    reset_age = samples.reset_age
    age = samples.age
    purge = samples.purge
    clear = samples.clear
    # the structural changes of [P] Sec. IV (flexhdp.llr.structure)
    add_input = structure.add_input
    remove_input = structure.remove_input
    add_output = structure.add_output
    remove_output = structure.remove_output
    add_derived_input = structure.add_derived_input
    remove_derived_input = structure.remove_derived_input

    def _restructure(self, change: Change) -> None:
        # a structural change's new variables and samples; the records follow them
        slots = max(self._settings.capacity, change.x.shape[0]) + SLACK
        self._mem.load(change.x, change.y, change.ages, change.traces, change.scales, slots)
        self._variables = change.variables
        self._refresh_records()
