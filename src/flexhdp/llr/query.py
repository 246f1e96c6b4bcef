"""The result of an LLR query ([P] Sec. III.A, eq. 9-11).

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

A query returns more than the prediction: the actor and the critic of MLAC need the Jacobian of
the local model (the policy gradient of eq. 4 goes through the plant model's), and they update the
outputs, reset the ages and set the traces of the neighbours the fit used. An insertion right after
a query of the same input reuses its neighbours instead of searching again.

Every query's result is made by :func:`llr_query`, keyword-only, and read by its field names.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["LLRQuery", "llr_query"]

# tuple.__new__ skips the generated __new__ of the NamedTuple and its argument binding
_new_tuple = tuple.__new__


class LLRQuery(NamedTuple):
    """Result of :meth:`LLR.query <flexhdp.llr.LLR.query>`.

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


def llr_query(
    *,
    value: np.ndarray,
    jacobian: np.ndarray,
    indices: np.ndarray,
    distances: np.ndarray,
    fitted: bool,
) -> LLRQuery:
    """The :class:`LLRQuery` of a query (fields as there)."""
    return _new_tuple(LLRQuery, (value, jacobian, indices, distances, fitted))
