"""The local model of one query: the neighbours' weights and the affine fit of eq. 9-11.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

Given the k neighbours a search found (:mod:`flexhdp.llr.kernels`), :func:`local_model` fits the
affine model on their physical inputs (eq. 10, :mod:`flexhdp.llr._linalg`) and evaluates it at
the query: the prediction, saturated to the output bounds, and its Jacobian with respect to the
base inputs, by the chain rule through the derived features. The switches of the fit
(:func:`flexhdp.llr.records.fit_settings`), each off by default (the paper's fit), are applied
here:

- weighting ``TRICUBE``: the neighbours are weighted by the tricube kernel of their key
  distance, ``(1 - (d / d_k)^3)^3`` with ``d_k`` the k-th neighbour's distance (LOESS, Cleveland
  1979), so that the far edge of the neighbourhood counts less (:func:`neighbour_weights`);
- extrapolation ``NEAREST``: a query outside the box the neighbours' features span gets the
  nearest neighbour's output and a zero Jacobian, Grondman's "robust" LLR: no linear
  extrapolation from a neighbour set on one side (:func:`outside_neighbours`; applied by the
  query kernel before any fit);
- a finite ``max_condition``: the slopes are fitted on the centred keys with a truncated SVD
  (:func:`flexhdp.llr._linalg.centred_fit`), so that a direction the neighbours do not span gets
  no slope.
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.llr._linalg import affine_fit, centred_fit
from flexhdp.llr.records import (
    LINEAR,
    MAP_DERIVED,
    MAP_SCALES,
    NEAREST,
    TRICUBE,
    UNIFORM,
    FeatureMap,
)

__all__ = [
    "LINEAR",
    "NEAREST",
    "TRICUBE",
    "UNIFORM",
    "local_model",
    "neighbour_weights",
    "outside_neighbours",
]


@numba.njit(cache=True)
def outside_neighbours(x_phys: np.ndarray, idx: np.ndarray, kk: int, xq: np.ndarray) -> bool:
    """Whether the query's features ``xq`` leave the box of the neighbours' features."""
    for j in range(xq.shape[0]):
        lo = x_phys[idx[0], j]
        hi = lo
        for r in range(1, kk):
            v = x_phys[idx[r], j]
            lo = min(lo, v)
            hi = max(hi, v)
        if xq[j] < lo or xq[j] > hi:
            return True
    return False


@numba.njit(cache=True)
def neighbour_weights(dist: np.ndarray, kk: int, weighting: int) -> np.ndarray:
    """Square roots of the neighbours' weights: ones, or the tricube kernel of ``dist / d_k``."""
    sqrt_w = np.ones(kk)
    h = dist[kk - 1]  # the k-th (farthest) neighbour's distance, the kernel's radius
    if weighting == TRICUBE and h > 0.0:
        for r in range(kk):
            u = dist[r] / h
            t = 1.0 - u * u * u
            sqrt_w[r] = np.sqrt(t * t * t) if t > 0.0 else 0.0
    return sqrt_w


@numba.njit(cache=True)
def local_model(
    x_phys: np.ndarray,
    y: np.ndarray,
    idx: np.ndarray,
    kk: int,
    fmap: FeatureMap,
    ridge: float,
    sqrt_w: np.ndarray,
    max_condition: float,
    bounds: np.ndarray,
    x_base: np.ndarray,
    xq: np.ndarray,
    value: np.ndarray,
    jac: np.ndarray,
) -> None:
    """The affine model of eq. 9-11 on the neighbours ``idx[:kk]``, evaluated at the query.

    ``xq`` holds the query's features; ``value`` receives the saturated prediction and ``jac``
    (zeroed by the caller) the Jacobian with respect to the base inputs ``x_base``. The
    neighbours weigh ``sqrt_w**2``; a finite ``max_condition`` fits by
    :func:`flexhdp.llr._linalg.centred_fit`.
    """
    scales = fmap[MAP_SCALES]
    derived = fmap[MAP_DERIVED]
    m = y.shape[1]
    n_base = x_base.shape[0]
    n_feat = xq.shape[0]
    n_der = n_feat - n_base
    x_nb = np.empty((kk, n_feat))
    y_nb = np.empty((kk, m))
    for r in range(kk):
        s = idx[r]
        for j in range(n_feat):
            x_nb[r, j] = x_phys[s, j]
        for j in range(m):
            y_nb[r, j] = y[s, j]
    if max_condition < np.inf:
        beta = centred_fit(x_nb, y_nb, ridge, sqrt_w, scales, max_condition)
    else:
        beta = affine_fit(x_nb, y_nb, ridge, sqrt_w)
    for o in range(m):
        acc = beta[o, n_feat]
        for j in range(n_feat):
            acc += beta[o, j] * xq[j]
        value[o] = min(max(acc, bounds[0, o]), bounds[1, o])
        for j in range(n_base):
            jac[o, j] = beta[o, j]
        for d in range(n_der):
            g = beta[o, n_base + d]
            i0 = derived[0, d]
            j0 = derived[1, d]
            if j0 >= 0:
                jac[o, i0] += g * x_base[j0]
                jac[o, j0] += g * x_base[i0]
            else:
                p = derived[2, d]
                jac[o, i0] += g * p * x_base[i0] ** (p - 1)
