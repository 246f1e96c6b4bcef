"""Dense linear algebra of the LLR fit: the affine least squares of eq. 10 ([P] Sec. III.A).

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

A query fits the ``k`` neighbours it found with

    beta = Y X^T pinv(X X^T),    y_hat = beta [x_q; 1],

on their physical inputs ``X`` ((n+1) x k, a row of ones last) and outputs ``Y`` (m x k).

How the fit is computed. ``Y X^T pinv(X X^T)`` equals ``Y pinv(X)`` (a Moore-Penrose identity), the
minimum-norm least-squares solution of ``A beta^T = Y^T`` with ``A = X^T`` (k x (n+1)). numpy's
``pinv(X X^T)`` keeps the singular values ``s`` of ``G = X X^T`` with ``s > 1e-15 max(s)``. The
singular values of ``G`` are the squares of those of ``A``, so the same rule on ``A`` keeps
``sigma^2 > 1e-15 max(sigma)^2``. Working on ``A`` rather than on the squared ``G`` makes that
decision robust: an exactly rank-deficient neighbour set (identical actions, a constant column)
gives ``sigma`` of order ``1e-16 max(sigma)``, far below the cut, where the squared ``G`` would
sit right at it. ``A`` is reduced by a Householder QR to a tiny (n+1) x (n+1) triangle ``R``, whose
SVD comes from a one-sided (Hestenes) Jacobi iteration; both are exact to rounding. With a ridge
``r > 0`` the solution is ``Y X^T (X X^T + r I)^-1`` (every coefficient, bias included, penalised),
i.e. the filter ``sigma / (sigma^2 + r)`` on every singular value.

Two variants serve the fit's robustness switches (:mod:`flexhdp.llr.kernels`). A weighted fit
scales the rows of ``A`` and ``Y^T`` by the square roots of the neighbours' weights; with unit
weights that multiplies by 1.0, which is exact, so the unweighted fit keeps its bits. The
conditioned fit (:func:`centred_fit`) fits the slopes on the neighbours' keys centred at their
weighted mean, so that the singular values measure how well the neighbours span each direction of
key space, in the units the distances use, and drops every direction whose singular value is
below ``max(sigma) / max_condition``: along a direction the neighbours do not span, the slope is
0 rather than a ratio of rounding errors.

Every loop runs in index order and is compiled without ``fastmath``, so the result is the same bit
for bit on every CPU (no BLAS, whose kernels are chosen by CPU).
"""

from __future__ import annotations

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)

__all__ = ["PINV_RCOND", "affine_fit", "centred_fit"]

#: numpy's default ``rcond`` of ``np.linalg.pinv``, applied to the singular values of X X^T.
PINV_RCOND = 1e-15

# Two columns count as orthogonal in the Jacobi sweeps when |cos(angle)| <= rows * eps: the
# rounding level of their dot product, so the sweeps stop as soon as rotations stop helping.
_EPS = 2.220446049250313e-16
_JACOBI_MAX_SWEEPS = 60


@numba.njit(cache=True, inline="always")
def _reflect(a: np.ndarray, j: int, rows: int, vnorm2: float, m: np.ndarray, col: int) -> None:
    """``m[j:rows, col] <- H m[j:rows, col]``, H the reflection of ``v = a[j:rows, j]``."""
    s = 0.0
    for i in range(j, rows):
        s += a[i, j] * m[i, col]
    f = 2.0 * s / vnorm2
    for i in range(j, rows):
        m[i, col] -= f * a[i, j]


@numba.njit(cache=True, inline="always")
def _householder_step(a: np.ndarray, c: np.ndarray, j: int, rows: int, cols: int) -> None:
    """One Householder reflection: zero ``a[j+1:rows, j]``, applied to the columns right of
    ``j`` and to ``c``."""
    norm2 = 0.0
    for i in range(j, rows):
        norm2 += a[i, j] * a[i, j]
    norm = np.sqrt(norm2)
    if norm == 0.0:
        return
    alpha = -norm if a[j, j] >= 0.0 else norm
    # v = a[j:, j] - alpha e_1, stored in place of the column below the diagonal
    v0 = a[j, j] - alpha
    vnorm2 = norm2 - a[j, j] * a[j, j] + v0 * v0
    if vnorm2 == 0.0:
        a[j, j] = alpha
        return
    a[j, j] = v0
    for jj in range(j + 1, cols):
        _reflect(a, j, rows, vnorm2, a, jj)
    for jj in range(c.shape[1]):
        _reflect(a, j, rows, vnorm2, c, jj)
    a[j, j] = alpha
    for i in range(j + 1, rows):
        a[i, j] = 0.0


@numba.njit(cache=True)
def _householder_qr(a: np.ndarray, c: np.ndarray, rows: int, cols: int) -> None:
    """In place: ``a[:rows, :cols] <- R`` (upper part) and ``c[:rows] <- Q^T c`` (rows >= cols)."""
    for j in range(cols):
        _householder_step(a, c, j, rows, cols)


# Complexity 21, over the project's 10 on purpose: split into a rotation, the orthogonality
# test, the sweep and the cut, the fit measured 1.4-5 % slower, on every step's three fits.
@numba.njit(cache=True)
def _jacobi_min_norm(  # noqa: C901
    a: np.ndarray,
    c: np.ndarray,
    rows: int,
    cols: int,
    ridge: float,
    out: np.ndarray,
    rcond2: float = PINV_RCOND,
    cut_with_ridge: bool = False,
) -> None:
    """Minimum-norm solution ``out`` (cols x n_rhs) of ``a x = c`` by one-sided Jacobi SVD.

    ``a[:rows, :cols]`` is overwritten with ``U Sigma``. Singular values with
    ``sigma^2 <= rcond2 * max(sigma)^2`` are dropped (no ridge) or every one is filtered by
    ``sigma / (sigma^2 + ridge)`` (ridge > 0; with ``cut_with_ridge`` those below the cut are
    dropped first).
    """
    n_rhs = c.shape[1]
    tol = max(rows, 1) * _EPS
    v = np.zeros((cols, cols))
    for i in range(cols):
        v[i, i] = 1.0
    for _sweep in range(_JACOBI_MAX_SWEEPS):
        rotated = False
        for p in range(cols - 1):
            for q in range(p + 1, cols):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(rows):
                    ap = a[i, p]
                    aq = a[i, q]
                    alpha += ap * ap
                    beta += aq * aq
                    gamma += ap * aq
                if gamma == 0.0 or abs(gamma) <= tol * np.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = 1.0 / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                if zeta < 0.0:
                    t = -t
                cs = 1.0 / np.sqrt(1.0 + t * t)
                sn = cs * t
                for i in range(rows):
                    ap = a[i, p]
                    aq = a[i, q]
                    a[i, p] = cs * ap - sn * aq
                    a[i, q] = sn * ap + cs * aq
                for i in range(cols):
                    vp = v[i, p]
                    vq = v[i, q]
                    v[i, p] = cs * vp - sn * vq
                    v[i, q] = sn * vp + cs * vq
        if not rotated:
            break
    sig2 = np.zeros(cols)
    smax2 = 0.0
    for p in range(cols):
        s = 0.0
        for i in range(rows):
            s += a[i, p] * a[i, p]
        sig2[p] = s
        if s > smax2:
            smax2 = s
    out[:, :] = 0.0
    cut = rcond2 * smax2
    for p in range(cols):
        if ridge > 0.0:
            if cut_with_ridge and sig2[p] <= cut:
                continue
            denom = sig2[p] + ridge
        elif sig2[p] > cut and sig2[p] > 0.0:
            denom = sig2[p]
        else:
            continue
        # (a_p . c_j) / denom == (sigma_p / denom) * (u_p . c_j), with a_p = sigma_p u_p
        for jj in range(n_rhs):
            s = 0.0
            for i in range(rows):
                s += a[i, p] * c[i, jj]
            coef = s / denom
            for i in range(cols):
                out[i, jj] += v[i, p] * coef


@numba.njit(cache=True)
def affine_fit(x_nb: np.ndarray, y_nb: np.ndarray, ridge: float, sqrt_w: np.ndarray) -> np.ndarray:
    """Affine least-squares coefficients ``beta`` of eq. 10, ``Y X^T pinv(X X^T)``.

    Parameters
    ----------
    x_nb : ndarray, shape (k, n)
        Neighbour inputs in physical units.
    y_nb : ndarray, shape (k, m)
        Neighbour outputs.
    ridge : float
        Ridge (Tikhonov) weight; 0 gives the pseudo-inverse solution.
    sqrt_w : ndarray, shape (k,)
        Square roots of the neighbours' weights (ones: the unweighted fit of eq. 10).

    Returns
    -------
    ndarray, shape (m, n + 1)
        ``beta``; column ``n`` is the bias.
    """
    kk, n = x_nb.shape
    m = y_nb.shape[1]
    p = n + 1
    a = np.empty((max(kk, p), p))
    c = np.zeros((max(kk, p), m))
    for i in range(kk):
        w = sqrt_w[i]
        for j in range(n):
            a[i, j] = w * x_nb[i, j]
        a[i, n] = w
        for j in range(m):
            c[i, j] = w * y_nb[i, j]
    sol = np.empty((p, m))
    if kk >= p:
        _householder_qr(a, c, kk, p)
        _jacobi_min_norm(a, c, p, p, ridge, sol)
    else:
        _jacobi_min_norm(a, c, kk, p, ridge, sol)
    return sol.T.copy()


@numba.njit(cache=True)
def centred_fit(
    x_nb: np.ndarray,
    y_nb: np.ndarray,
    ridge: float,
    sqrt_w: np.ndarray,
    scales: np.ndarray,
    max_condition: float,
) -> np.ndarray:
    """Affine coefficients like :func:`affine_fit`, with the slopes fitted on centred keys.

    The slopes solve the weighted least squares of ``Y - mean(Y)`` on the keys
    ``(x - mean(x)) / scales`` by a truncated SVD: singular values below
    ``max(sigma) / max_condition`` are dropped, the others inverted (or filtered by
    ``sigma / (sigma^2 + ridge)``); the intercept makes the fit pass through the weighted means.
    With full rank, no ridge and an infinite ``max_condition`` it is the least-squares fit of
    eq. 10, computed in another order.

    Parameters
    ----------
    x_nb, y_nb, ridge, sqrt_w
        As in :func:`affine_fit`.
    scales : ndarray, shape (n,)
        Key divisors of the inputs.
    max_condition : float
        Largest condition number of the centred key design that is inverted (> 1).

    Returns
    -------
    ndarray, shape (m, n + 1)
        ``beta`` in physical units; column ``n`` is the bias.
    """
    kk, n = x_nb.shape
    m = y_nb.shape[1]
    x_mean = np.zeros(n)
    y_mean = np.zeros(m)
    beta = np.zeros((m, n + 1))
    if not _weighted_means(x_nb, y_nb, sqrt_w, x_mean, y_mean):
        return beta
    rows = max(kk, n)
    a = np.zeros((rows, n))
    c = np.zeros((rows, m))
    _centred_design(x_nb, y_nb, sqrt_w, scales, x_mean, y_mean, a, c)
    sol = np.empty((n, m))
    rcond2 = 1.0 / (max_condition * max_condition)
    if kk >= n:
        _householder_qr(a, c, kk, n)
        _jacobi_min_norm(a, c, n, n, ridge, sol, rcond2, True)
    else:
        _jacobi_min_norm(a, c, kk, n, ridge, sol, rcond2, True)
    _physical_coefficients(sol, scales, x_mean, y_mean, beta)
    return beta


@numba.njit(cache=True, inline="always")
def _weighted_means(
    x_nb: np.ndarray, y_nb: np.ndarray, sqrt_w: np.ndarray, x_mean: np.ndarray, y_mean: np.ndarray
) -> bool:
    """``x_mean``, ``y_mean`` <- the neighbours' weighted means; False (means left unscaled) when
    the weights sum to 0."""
    w_sum = 0.0
    for i in range(x_nb.shape[0]):
        w = sqrt_w[i] * sqrt_w[i]
        w_sum += w
        for j in range(x_nb.shape[1]):
            x_mean[j] += w * x_nb[i, j]
        for j in range(y_nb.shape[1]):
            y_mean[j] += w * y_nb[i, j]
    if w_sum == 0.0:
        return False
    for j in range(x_nb.shape[1]):
        x_mean[j] /= w_sum
    for j in range(y_nb.shape[1]):
        y_mean[j] /= w_sum
    return True


@numba.njit(cache=True, inline="always")
def _centred_design(
    x_nb: np.ndarray, y_nb: np.ndarray, sqrt_w: np.ndarray, scales: np.ndarray,
    x_mean: np.ndarray, y_mean: np.ndarray, a: np.ndarray, c: np.ndarray,
) -> None:  # fmt: skip
    """Rows ``i < k`` of ``a`` and ``c``: the weighted centred keys and outputs."""
    for i in range(x_nb.shape[0]):
        w = sqrt_w[i]
        for j in range(x_nb.shape[1]):
            a[i, j] = w * (x_nb[i, j] - x_mean[j]) / scales[j]
        for j in range(y_nb.shape[1]):
            c[i, j] = w * (y_nb[i, j] - y_mean[j])


@numba.njit(cache=True, inline="always")
def _physical_coefficients(
    sol: np.ndarray, scales: np.ndarray, x_mean: np.ndarray, y_mean: np.ndarray, beta: np.ndarray
) -> None:
    """``beta`` <- the slopes ``sol`` (per key) in physical units, and the intercept through the
    means."""
    n = sol.shape[0]
    for o in range(sol.shape[1]):
        bias = y_mean[o]
        for j in range(n):
            slope = sol[j, o] / scales[j]
            beta[o, j] = slope
            bias -= slope * x_mean[j]
        beta[o, n] = bias
