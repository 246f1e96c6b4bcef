"""Numba kernels of the LLR hot path: one query, one insertion ([P] Sec. III.A, III.D, III.E).

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

One query is one call of :func:`knn_fit`: the feature vector and key of the query, the exact
k-nearest-neighbour search in key space (:func:`flexhdp.llr._index.search`: the memory's k-d tree
when it has one, else the brute-force scan of :mod:`flexhdp.llr._search`, with the same bits), then
the local affine model on the physical inputs of the neighbours (eq. 9-11, fitted by
:mod:`flexhdp.llr._linalg`): the saturated prediction and the Jacobian d y_hat / d x_q. The search
and the fit meet only in the neighbour indices, so another exact search gives the same model.
:func:`knn_fit` only reads the memory; :func:`knn_query` is the call from Python, the query and
the reset of its neighbours' ages in one kernel call.

The fit's robustness switches (weights, Grondman's nearest-neighbour mode outside the
neighbours' box, the conditioning guard; :func:`flexhdp.llr.records.fit_settings`) are applied
by :mod:`flexhdp.llr._local_model`, each off by default. One insertion is one call of
:func:`try_insert`, which applies the insertion rule of Sec. III.D and writes the sample.

The kernels take their arguments as the records of :mod:`flexhdp.llr.records` (the memory's
arrays, the feature map, the settings of a query and of an insertion), each built by one
keyword-only factory and read by the named slot constants of that module, and the neighbour
index's record of :func:`flexhdp.llr._index.neighbour_index` (a tree, or none).

The count of stored samples changes on every insertion, so it is passed on its own. Status codes
are the named module constants below (numba freezes them into the compiled code).
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.llr._index import search
from flexhdp.llr._local_model import local_model, neighbour_weights, outside_neighbours
from flexhdp.llr._search import find_duplicate
from flexhdp.llr._updates import reset_ages
from flexhdp.llr.records import (
    ARR_AGES,
    ARR_D2,
    ARR_KEYS_T,
    ARR_X,
    ARR_Y,
    FIT_BOUNDS,
    FIT_EXTRAPOLATION,
    FIT_FEWER,
    FIT_K,
    FIT_MAX_CONDITION,
    FIT_RIDGE,
    FIT_WEIGHTING,
    INS_BOUNDS,
    INS_EPS_EFF,
    INS_K,
    MAP_DERIVED,
    MAP_SCALES,
    NEAREST,
    FeatureMap,
    FitSettings,
    InsertSettings,
    NeighbourIndex,
    SampleArrays,
)

__all__ = [
    "ADDED",
    "BAD_QUERY",
    "BAD_SHAPE",
    "BAD_X",
    "BAD_Y",
    "FEWER_THAN_K",
    "FITTED",
    "REJECTED",
    "features",
    "knn_fit",
    "knn_query",
    "try_insert",
]

# Status codes of knn_fit (a query).
#: Fitted on k neighbours.
FITTED = 1
#: Fewer than k samples were stored; the ``fewer_than_k`` rule applied.
FEWER_THAN_K = 0
#: The query (or the sample to insert) holds a non-finite value.
BAD_X = -1
#: The query has the wrong length.
BAD_SHAPE = -2

# Status codes of try_insert (an insertion); BAD_X as above.
#: The sample was written at slot ``count``.
ADDED = 1
#: The insertion rule turned the sample down.
REJECTED = 0
#: The outputs of the sample hold a non-finite value.
BAD_Y = -2
#: The reused query does not belong to this input on this memory.
BAD_QUERY = -3


@numba.njit(cache=True)
def features(
    x_base: np.ndarray, fmap: FeatureMap, feat_out: np.ndarray, key_out: np.ndarray
) -> bool:
    """Full feature vector (base inputs, then derived terms) and its key; False if not finite.

    ``fmap`` is a :func:`~flexhdp.llr.records.feature_map` record.
    """
    scales = fmap[MAP_SCALES]
    derived = fmap[MAP_DERIVED]
    n_base = x_base.shape[0]
    n_feat = scales.shape[0]
    for j in range(n_base):
        if not np.isfinite(x_base[j]):
            return False
        feat_out[j] = x_base[j]
    for d in range(n_feat - n_base):
        i0 = derived[0, d]
        j0 = derived[1, d]
        if j0 >= 0:
            feat_out[n_base + d] = x_base[i0] * x_base[j0]
        else:
            feat_out[n_base + d] = x_base[i0] ** derived[2, d]
    for j in range(n_feat):
        key_out[j] = feat_out[j] / scales[j]
        if not np.isfinite(key_out[j]):
            return False
    return True


@numba.njit(cache=True)
def try_insert(
    samples: SampleArrays,
    index: NeighbourIndex,
    count: int,
    fmap: FeatureMap,
    settings: InsertSettings,
    x_base: np.ndarray,
    y_new: np.ndarray,
    tolerance_rule: bool,
    have_query: bool,
    q_idx: np.ndarray,
    q_dist: np.ndarray,
) -> int:
    """Apply an insertion rule and, if it accepts, write the sample at slot ``count``.

    ``tolerance_rule`` True is the actor/critic rule of [P] Sec. III.D: add iff
    ``min d > 0`` and (``mean d >= eps_eff`` or ``N < k``), with the distances of the ``k``
    neighbours. False adds anything that is not an exact duplicate key. With ``have_query``, the
    neighbours ``q_idx``/``q_dist`` of an earlier query of the same input are checked (indices in
    range, count ``min(k, N)``, each distance recomputed) and used instead of a new search.
    The caller guarantees a free slot at ``count``.

    Parameters
    ----------
    samples : SampleArrays
        The memory (:func:`~flexhdp.llr.records.sample_arrays`); the new sample is written into it.
    index : NeighbourIndex
        The memory's neighbour index (:func:`flexhdp.llr._index.neighbour_index`).
    count : int
        Number of stored samples N.
    fmap : FeatureMap
        :func:`~flexhdp.llr.records.feature_map` record.
    settings : InsertSettings
        :func:`~flexhdp.llr.records.insert_settings` record.
    x_base : ndarray, shape (n_inputs,)
        The sample's base inputs, physical units.
    y_new : ndarray, shape (n_outputs,)
        Its outputs (clipped to the bounds when stored).
    tolerance_rule, have_query : bool
        The rule and whether a query is reused, as above.
    q_idx, q_dist : ndarray, shape (min(k, N),)
        The reused query's neighbours and distances (ignored without ``have_query``).

    Returns
    -------
    int
        ``ADDED``, ``REJECTED``, ``BAD_X``, ``BAD_Y`` or ``BAD_QUERY``.
    """
    keys_t = samples[ARR_KEYS_T]
    x_phys = samples[ARR_X]
    y = samples[ARR_Y]
    ages = samples[ARR_AGES]
    d2 = samples[ARR_D2]
    k = settings[INS_K]
    eps_eff = settings[INS_EPS_EFF]
    bounds = settings[INS_BOUNDS]
    n_feat = keys_t.shape[0]
    feat = np.empty(n_feat)
    key = np.empty(n_feat)
    if not features(x_base, fmap, feat, key):
        return BAD_X
    if not _all_finite(y_new):
        return BAD_Y
    kk = min(k, count)
    if have_query:
        if not _query_matches(keys_t, count, key, q_idx, q_dist, kk):
            return BAD_QUERY
        dist = q_dist
    elif tolerance_rule:
        idx = np.empty(kk, np.int64)
        dist = np.empty(kk)
        search(index, keys_t, count, key, k, d2, idx, dist)
    elif kk > 0 and find_duplicate(keys_t, count, key) >= 0:
        return REJECTED
    else:
        dist = np.empty(0)
    if not _rule_passes(dist, kk, have_query or tolerance_rule, tolerance_rule, eps_eff, count, k):
        return REJECTED
    for j in range(n_feat):
        keys_t[j, count] = key[j]
        x_phys[count, j] = feat[j]
    for j in range(y.shape[1]):
        y[count, j] = min(max(y_new[j], bounds[0, j]), bounds[1, j])
    ages[count] = 0.0
    return ADDED


@numba.njit(cache=True)
def _all_finite(a: np.ndarray) -> bool:
    """Whether every entry of ``a`` is finite (a loop: no temporary array)."""
    for j in range(a.shape[0]):  # noqa: SIM110 - numba compiles no generator
        if not np.isfinite(a[j]):
            return False
    return True


@numba.njit(cache=True)
def _query_matches(
    keys_t: np.ndarray,
    count: int,
    key: np.ndarray,
    q_idx: np.ndarray,
    q_dist: np.ndarray,
    kk: int,
) -> bool:
    """Whether a reused query's neighbours belong to ``key`` on these samples: ``kk`` of them,
    indices in range, each distance recomputed."""
    if q_idx.shape[0] != kk or q_dist.shape[0] != kk:
        return False
    for r in range(kk):
        s = q_idx[r]
        if s < 0 or s >= count:
            return False
        acc = 0.0
        for j in range(key.shape[0]):
            t = keys_t[j, s] - key[j]
            acc += t * t
        dd = np.sqrt(acc)
        if abs(dd - q_dist[r]) > 1e-9 * (1.0 + dd):
            return False
    return True


@numba.njit(cache=True)
def _rule_passes(
    dist: np.ndarray,
    kk: int,
    have_neighbours: bool,
    tolerance_rule: bool,
    eps_eff: float,
    count: int,
    k: int,
) -> bool:
    """The insertion rule on the ``kk`` neighbour distances (when there are neighbours): no
    exact duplicate, and with ``tolerance_rule`` a mean distance ``>= eps_eff`` or ``N < k``."""
    if not have_neighbours or kk == 0:
        return True
    dmin = dist[0]
    dsum = 0.0
    for r in range(kk):
        dsum += dist[r]
        if dist[r] < dmin:
            dmin = dist[r]
    # an exact duplicate has distance 0, so it is always among the k nearest
    if dmin <= 0.0:
        return False
    return not tolerance_rule or dsum / kk >= eps_eff or count < k


@numba.njit(cache=True)
def knn_fit(
    samples: SampleArrays,
    index: NeighbourIndex,
    count: int,
    fmap: FeatureMap,
    settings: FitSettings,
    x_base: np.ndarray,
    value: np.ndarray,
    jac: np.ndarray,
    idx: np.ndarray,
    dist: np.ndarray,
) -> int:
    """One LLR query: features, kNN, affine fit, saturated prediction and Jacobian.

    The caller provides the result arrays (cheaper than returning new ones to Python). The
    memory is only read: a compiled caller resets the neighbours' ages itself where the agent
    does (:func:`flexhdp.llr._updates.reset_ages`). The query has no flag for it because numba
    compiles a function once for each literal value a compiled caller passes, and this kernel's
    compilation is the longest of the hot path's.

    Parameters
    ----------
    samples : SampleArrays
        The memory (:func:`~flexhdp.llr.records.sample_arrays`).
    index : NeighbourIndex
        The memory's neighbour index (:func:`flexhdp.llr._index.neighbour_index`).
    count : int
        Number of stored samples N.
    fmap : FeatureMap
        :func:`~flexhdp.llr.records.feature_map` record.
    settings : FitSettings
        :func:`~flexhdp.llr.records.fit_settings` record.
    x_base : ndarray, shape (n_inputs,)
        Query in physical units (base inputs only).
    value : ndarray, shape (n_outputs,)
        Receives the saturated prediction.
    jac : ndarray, shape (n_outputs, n_inputs)
        Receives d value / d x_base of the local affine model, physical units (chain rule
        through derived features).
    idx : ndarray, shape (min(k, N),), int64
        Receives the neighbour indices, nearest first.
    dist : ndarray, shape (min(k, N),)
        Receives their key-space Euclidean distances.

    Returns
    -------
    int
        ``FITTED``, ``FEWER_THAN_K`` (the ``fit_fewer`` rule applied), ``BAD_X`` or
        ``BAD_SHAPE`` (the outputs are undefined for the last two).
    """
    keys_t = samples[ARR_KEYS_T]
    x_phys = samples[ARR_X]
    y = samples[ARR_Y]
    d2 = samples[ARR_D2]
    k = settings[FIT_K]
    fit_fewer = settings[FIT_FEWER]
    ridge = settings[FIT_RIDGE]
    bounds = settings[FIT_BOUNDS]
    weighting = settings[FIT_WEIGHTING]
    extrapolation = settings[FIT_EXTRAPOLATION]
    max_condition = settings[FIT_MAX_CONDITION]
    scales = fmap[MAP_SCALES]
    derived = fmap[MAP_DERIVED]
    m = y.shape[1]
    n_base = x_base.shape[0]
    n_feat = scales.shape[0]
    if n_feat - n_base != derived.shape[1] or jac.shape[1] != n_base:
        return BAD_SHAPE
    xq = np.empty(n_feat)
    q_key = np.empty(n_feat)
    if not features(x_base, fmap, xq, q_key):
        return BAD_X
    kk = min(k, count)
    search(index, keys_t, count, q_key, k, d2, idx, dist)
    status = FITTED if count >= k else FEWER_THAN_K
    jac[:, :] = 0.0
    if kk == 0 or (status == FEWER_THAN_K and not fit_fewer):
        for j in range(m):
            value[j] = min(max(0.0, bounds[0, j]), bounds[1, j])
        return status
    if extrapolation == NEAREST and outside_neighbours(x_phys, idx, kk, xq):
        # Grondman's robust LLR: no extrapolation; the Jacobian stays 0
        for j in range(m):
            value[j] = min(max(y[idx[0], j], bounds[0, j]), bounds[1, j])
        return status
    sqrt_w = neighbour_weights(dist, kk, weighting)
    local_model(
        x_phys, y, idx, kk, fmap, ridge, sqrt_w, max_condition, bounds, x_base, xq, value, jac
    )
    return status


@numba.njit(cache=True)
def knn_query(
    samples: SampleArrays,
    index: NeighbourIndex,
    count: int,
    fmap: FeatureMap,
    settings: FitSettings,
    x_base: np.ndarray,
    value: np.ndarray,
    jac: np.ndarray,
    idx: np.ndarray,
    dist: np.ndarray,
    reset_age: bool,
) -> int:
    """:func:`knn_fit`, then with ``reset_age`` the neighbours' ages set to 0 (not where the
    status is negative): ``LLR.query``'s one kernel call (a second call from Python costs about
    1 us of dispatch). The arguments and the status are :func:`knn_fit`'s."""
    status = knn_fit(samples, index, count, fmap, settings, x_base, value, jac, idx, dist)
    if reset_age and status >= 0:
        reset_ages(samples[ARR_AGES], count, idx)
    return status
