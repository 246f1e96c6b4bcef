"""A closed-form oracle of the reference optimisers: the linear-quadratic open-loop optimum."""

from __future__ import annotations

import numpy as np


def lq_solution(A, B, s0, s_des, W, R, horizon):
    """Closed-form maximiser of -1/2 sum_t (e_t' W e_t + a_t' R a_t): a linear system."""
    n_s, n_a = B.shape
    G = np.zeros((horizon * n_s, horizon * n_a))
    h = np.zeros(horizon * n_s)
    power = np.eye(n_s)
    for t in range(horizon):
        h[t * n_s : (t + 1) * n_s] = power @ s0
        power = A @ power
        for k in range(t):
            G[t * n_s : (t + 1) * n_s, k * n_a : (k + 1) * n_a] = (
                np.linalg.matrix_power(A, t - 1 - k) @ B
            )
    Wb = np.kron(np.eye(horizon), np.diag(W))
    Rb = np.kron(np.eye(horizon), np.diag(R))
    target = np.tile(s_des, horizon) - h
    a = np.linalg.solve(G.T @ Wb @ G + Rb, G.T @ Wb @ target)
    return a.reshape(horizon, n_a)
