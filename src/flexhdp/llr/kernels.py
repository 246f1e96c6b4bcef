"""Numba kernels of the LLR hot path: kNN search, affine pinv fit, Jacobian ([P] Sec. III.A, III.E).

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

One query is one call of :func:`knn_fit`: an exact brute-force k-nearest-neighbour search in
scaled ("key") space, followed by the affine least-squares fit of eq. 9-11,

    beta = Y X^T pinv(X X^T),    y_hat = beta [x_q; 1],

on the physical inputs of the neighbours, and the Jacobian d y_hat / d x_q = beta[:, :n].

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
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = [
    "KNN_BLOCK",
    "PINV_RCOND",
    "add_rows_clip",
    "add_scalar",
    "affine_fit",
    "decay_live",
    "features",
    "find_duplicate",
    "knn",
    "knn_fit",
    "reset_ages",
    "set_live",
    "try_insert",
    "update_live",
]

#: numpy's default ``rcond`` of ``np.linalg.pinv``, applied to the singular values of X X^T.
PINV_RCOND = 1e-15

# Two columns count as orthogonal in the Jacobi sweeps when |cos(angle)| <= rows * eps: the
# rounding level of their dot product, so the sweeps stop as soon as rotations stop helping.
_EPS = 2.220446049250313e-16
_JACOBI_MAX_SWEEPS = 60
#: Samples per block of the neighbour search (the scratch array needs this many entries).
KNN_BLOCK = 256


@numba.njit(cache=True)
def _block_d2(keys_t: np.ndarray, start: int, nb: int, q_key: np.ndarray, d2: np.ndarray) -> None:
    """``d2[:nb]``: squared key distances of samples ``start : start + nb`` to ``q_key``.

    The sum runs over the features in order, ``((u_0^2 + u_1^2) + u_2^2) + ...``. Each pass over
    ``d2`` adds two features, which halves the loads and stores of ``d2`` without changing the
    order of the additions (so the distances, and ties between them, stay the same).
    """
    n_feat = keys_t.shape[0]
    if n_feat == 1:
        q0 = q_key[0]
        row = keys_t[0, start : start + nb]
        for t in range(nb):
            u = row[t] - q0
            d2[t] = u * u
        return
    qa = q_key[0]
    qb = q_key[1]
    ra = keys_t[0, start : start + nb]
    rb = keys_t[1, start : start + nb]
    for t in range(nb):
        u = ra[t] - qa
        v = rb[t] - qb
        d2[t] = u * u + v * v
    j = 2
    while j + 1 < n_feat:
        qa = q_key[j]
        qb = q_key[j + 1]
        ra = keys_t[j, start : start + nb]
        rb = keys_t[j + 1, start : start + nb]
        for t in range(nb):
            u = ra[t] - qa
            v = rb[t] - qb
            d2[t] = (d2[t] + u * u) + v * v
        j += 2
    if j < n_feat:
        qa = q_key[j]
        ra = keys_t[j, start : start + nb]
        for t in range(nb):
            u = ra[t] - qa
            d2[t] += u * u


@numba.njit(cache=True)
def knn(
    keys_t: np.ndarray,
    count: int,
    q_key: np.ndarray,
    k: int,
    d2: np.ndarray,
    idx_out: np.ndarray,
    dist_out: np.ndarray,
) -> int:
    """Exact k nearest neighbours of ``q_key`` among the first ``count`` keys.

    The search is exact brute force with an insertion top-k, in blocks of samples.

    Parameters
    ----------
    keys_t : ndarray, shape (n_features, capacity)
        Keys (inputs divided by their scales), one column per sample.
    count : int
        Number of stored samples.
    q_key : ndarray, shape (n_features,)
        The query's key.
    k : int
        Number of neighbours wanted.
    d2 : ndarray, shape (>= min(count, KNN_BLOCK),)
        Scratch space for the squared distances of one block.
    idx_out, dist_out : ndarray, shape (>= k,)
        Receive the neighbour indices and their Euclidean key-space distances, nearest first.
        Equal distances keep the lower index first.

    Returns
    -------
    int
        The number of neighbours found, ``min(k, count)``.
    """
    m = 0
    worst = np.inf
    # Blocks keep the squared distances in L1 and let a vectorised count skip blocks with no
    # candidate; the result is the same as one full pass.
    for start in range(0, count, KNN_BLOCK):
        nb = min(KNN_BLOCK, count - start)
        _block_d2(keys_t, start, nb, q_key, d2)
        # hits bounds the insertions this block can make: once that many are made, the rest of
        # the block is at or beyond the worst (which only decreases) and is skipped
        hits = nb
        if m == k:
            hits = 0
            for t in range(nb):
                hits += d2[t] < worst
            if hits == 0:
                continue
        for t in range(nb):
            d = d2[t]
            if m < k:
                pos = m
                m += 1
            elif d < worst:
                pos = k - 1
            else:
                continue
            # insertion into the sorted top-k; strict '>' keeps earlier indices first on ties
            while pos > 0 and dist_out[pos - 1] > d:
                dist_out[pos] = dist_out[pos - 1]
                idx_out[pos] = idx_out[pos - 1]
                pos -= 1
            dist_out[pos] = d
            idx_out[pos] = start + t
            if m == k:
                worst = dist_out[k - 1]
            hits -= 1
            if hits == 0:
                break
    for i in range(m):
        dist_out[i] = np.sqrt(dist_out[i])
    return m


@numba.njit(cache=True)
def _householder_qr(a: np.ndarray, c: np.ndarray, rows: int, cols: int) -> None:
    """In place: ``a[:rows, :cols] <- R`` (upper part) and ``c[:rows] <- Q^T c`` (rows >= cols)."""
    n_rhs = c.shape[1]
    for j in range(cols):
        norm2 = 0.0
        for i in range(j, rows):
            norm2 += a[i, j] * a[i, j]
        norm = np.sqrt(norm2)
        if norm == 0.0:
            continue
        alpha = -norm if a[j, j] >= 0.0 else norm
        # v = a[j:, j] - alpha e_1, stored in place of the column below the diagonal
        v0 = a[j, j] - alpha
        vnorm2 = norm2 - a[j, j] * a[j, j] + v0 * v0
        if vnorm2 == 0.0:
            a[j, j] = alpha
            continue
        a[j, j] = v0
        for jj in range(j + 1, cols):
            s = 0.0
            for i in range(j, rows):
                s += a[i, j] * a[i, jj]
            f = 2.0 * s / vnorm2
            for i in range(j, rows):
                a[i, jj] -= f * a[i, j]
        for jj in range(n_rhs):
            s = 0.0
            for i in range(j, rows):
                s += a[i, j] * c[i, jj]
            f = 2.0 * s / vnorm2
            for i in range(j, rows):
                c[i, jj] -= f * a[i, j]
        a[j, j] = alpha
        for i in range(j + 1, rows):
            a[i, j] = 0.0


@numba.njit(cache=True)
def _jacobi_min_norm(
    a: np.ndarray, c: np.ndarray, rows: int, cols: int, ridge: float, out: np.ndarray
) -> None:
    """Minimum-norm solution ``out`` (cols x n_rhs) of ``a x = c`` by one-sided Jacobi SVD.

    ``a[:rows, :cols]`` is overwritten with ``U Sigma``. Singular values with
    ``sigma^2 <= PINV_RCOND * max(sigma)^2`` are dropped (no ridge) or every one is filtered by
    ``sigma / (sigma^2 + ridge)`` (ridge > 0).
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
    cut = PINV_RCOND * smax2
    for p in range(cols):
        if ridge > 0.0:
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
def affine_fit(x_nb: np.ndarray, y_nb: np.ndarray, ridge: float) -> np.ndarray:
    """Affine least-squares coefficients ``beta`` of eq. 10, ``Y X^T pinv(X X^T)``.

    Parameters
    ----------
    x_nb : ndarray, shape (k, n)
        Neighbour inputs in physical units.
    y_nb : ndarray, shape (k, m)
        Neighbour outputs.
    ridge : float
        Ridge (Tikhonov) weight; 0 gives the pseudo-inverse solution.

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
        for j in range(n):
            a[i, j] = x_nb[i, j]
        a[i, n] = 1.0
        for j in range(m):
            c[i, j] = y_nb[i, j]
    sol = np.empty((p, m))
    if kk >= p:
        _householder_qr(a, c, kk, p)
        _jacobi_min_norm(a, c, p, p, ridge, sol)
    else:
        _jacobi_min_norm(a, c, kk, p, ridge, sol)
    return sol.T.copy()


@numba.njit(cache=True)
def features(
    x_base: np.ndarray,
    scales: np.ndarray,
    derived_i: np.ndarray,
    derived_j: np.ndarray,
    derived_pow: np.ndarray,
    feat_out: np.ndarray,
    key_out: np.ndarray,
) -> bool:
    """Full feature vector (base inputs, then derived terms) and its key; False if not finite.

    A derived feature ``d`` is ``x[i] * x[j]`` when ``derived_j[d] >= 0``, else
    ``x[i] ** derived_pow[d]`` ([P] Sec. IV, item 5: a higher-order term of existing inputs).
    """
    n_base = x_base.shape[0]
    n_feat = scales.shape[0]
    for j in range(n_base):
        if not np.isfinite(x_base[j]):
            return False
        feat_out[j] = x_base[j]
    for d in range(n_feat - n_base):
        i0 = derived_i[d]
        j0 = derived_j[d]
        if j0 >= 0:
            feat_out[n_base + d] = x_base[i0] * x_base[j0]
        else:
            feat_out[n_base + d] = x_base[i0] ** derived_pow[d]
    for j in range(n_feat):
        key_out[j] = feat_out[j] / scales[j]
        if not np.isfinite(key_out[j]):
            return False
    return True


#: Status codes of :func:`try_insert`.
ADDED, REJECTED, BAD_X, BAD_Y, BAD_QUERY = 1, 0, -1, -2, -3


@numba.njit(cache=True)
def try_insert(
    keys_t: np.ndarray,
    x_phys: np.ndarray,
    y: np.ndarray,
    ages: np.ndarray,
    count: int,
    x_base: np.ndarray,
    y_new: np.ndarray,
    tolerance_rule: bool,
    have_query: bool,
    q_idx: np.ndarray,
    q_dist: np.ndarray,
    d2: np.ndarray,
    scales: np.ndarray,
    derived_i: np.ndarray,
    derived_j: np.ndarray,
    derived_pow: np.ndarray,
    k: int,
    eps_eff: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> int:
    """Apply an insertion rule and, if it accepts, write the sample at slot ``count``.

    ``tolerance_rule`` True is the actor/critic rule of [P] Sec. III.D: add iff
    ``min d > 0`` and (``mean d >= eps_eff`` or ``N < k``), with the distances of the ``k``
    neighbours. False adds anything that is not an exact duplicate key. With ``have_query``, the
    neighbours ``q_idx``/``q_dist`` of an earlier query of the same input are checked (indices in
    range, count ``min(k, N)``, each distance recomputed) and used instead of a new search.
    The caller guarantees a free slot at ``count``. Returns one of the status codes above.
    """
    n_feat = scales.shape[0]
    m = y.shape[1]
    feat = np.empty(n_feat)
    key = np.empty(n_feat)
    if not features(x_base, scales, derived_i, derived_j, derived_pow, feat, key):
        return BAD_X
    for j in range(m):
        if not np.isfinite(y_new[j]):
            return BAD_Y
    kk = min(k, count)
    if have_query:
        if q_idx.shape[0] != kk or q_dist.shape[0] != kk:
            return BAD_QUERY
        for r in range(kk):
            s = q_idx[r]
            if s < 0 or s >= count:
                return BAD_QUERY
            acc = 0.0
            for j in range(n_feat):
                t = keys_t[j, s] - key[j]
                acc += t * t
            dd = np.sqrt(acc)
            if abs(dd - q_dist[r]) > 1e-9 * (1.0 + dd):
                return BAD_QUERY
        idx = q_idx
        dist = q_dist
    elif tolerance_rule:
        idx = np.empty(kk, np.int64)
        dist = np.empty(kk)
        knn(keys_t, count, key, k, d2, idx, dist)
    else:
        idx = np.empty(0, np.int64)
        dist = np.empty(0)
    if kk > 0:
        if have_query or tolerance_rule:
            dmin = dist[0]
            dsum = 0.0
            for r in range(kk):
                dsum += dist[r]
                if dist[r] < dmin:
                    dmin = dist[r]
            # an exact duplicate has distance 0, so it is always among the k nearest
            if dmin <= 0.0:
                return REJECTED
            if tolerance_rule and not (dsum / kk >= eps_eff or count < k):
                return REJECTED
        elif find_duplicate(keys_t, count, key) >= 0:
            return REJECTED
    for j in range(n_feat):
        keys_t[j, count] = key[j]
        x_phys[count, j] = feat[j]
    for j in range(m):
        y[count, j] = min(max(y_new[j], lo[j]), hi[j])
    ages[count] = 0.0
    return ADDED


@numba.njit(cache=True)
def knn_fit(
    keys_t: np.ndarray,
    x_phys: np.ndarray,
    y: np.ndarray,
    count: int,
    x_base: np.ndarray,
    scales: np.ndarray,
    derived_i: np.ndarray,
    derived_j: np.ndarray,
    derived_pow: np.ndarray,
    k: int,
    fit_fewer: bool,
    ridge: float,
    lo: np.ndarray,
    hi: np.ndarray,
    d2: np.ndarray,
    value: np.ndarray,
    jac: np.ndarray,
    idx: np.ndarray,
    dist: np.ndarray,
) -> int:
    """One LLR query: features, kNN, affine fit, saturated prediction and Jacobian.

    The caller provides the result arrays (cheaper than returning new ones to Python).

    Parameters
    ----------
    keys_t : ndarray, shape (n_features, capacity)
        Stored keys, column per sample.
    x_phys : ndarray, shape (capacity, n_features)
        Stored physical inputs (base inputs, then derived features).
    y : ndarray, shape (capacity, n_outputs)
        Stored outputs.
    count : int
        Number of stored samples N.
    x_base : ndarray, shape (n_inputs,)
        Query in physical units (base inputs only).
    scales : ndarray, shape (n_features,)
        Key divisors.
    derived_i, derived_j, derived_pow : ndarray, shape (n_derived,)
        Derived feature ``f = x[i] * x[j]`` when ``j >= 0``, else ``f = x[i] ** pow``.
    k : int
        Number of neighbours.
    fit_fewer : bool
        With fewer than ``k`` samples: fit on those (True) or return zeros (False).
    ridge : float
        Ridge weight (0: pseudo-inverse).
    lo, hi : ndarray, shape (n_outputs,)
        Output bounds (use +-inf for none).
    d2 : ndarray, shape (KNN_BLOCK,)
        Scratch space of the search.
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
        1: fitted on k neighbours; 0: fewer than k samples were stored (the ``fit_fewer`` rule
        applied); -1: the query holds a non-finite value; -2: it has the wrong length (the
        outputs are undefined for both).
    """
    m = y.shape[1]
    n_base = x_base.shape[0]
    n_feat = scales.shape[0]
    n_der = n_feat - n_base
    if n_der != derived_i.shape[0] or jac.shape[1] != n_base:
        return -2
    xq = np.empty(n_feat)
    q_key = np.empty(n_feat)
    if not features(x_base, scales, derived_i, derived_j, derived_pow, xq, q_key):
        return -1
    kk = min(k, count)
    knn(keys_t, count, q_key, k, d2, idx, dist)
    fitted = count >= k
    jac[:, :] = 0.0
    if kk == 0 or (not fitted and not fit_fewer):
        for j in range(m):
            value[j] = min(max(0.0, lo[j]), hi[j])
        return 1 if fitted else 0
    x_nb = np.empty((kk, n_feat))
    y_nb = np.empty((kk, m))
    for r in range(kk):
        s = idx[r]
        for j in range(n_feat):
            x_nb[r, j] = x_phys[s, j]
        for j in range(m):
            y_nb[r, j] = y[s, j]
    beta = affine_fit(x_nb, y_nb, ridge)
    for o in range(m):
        acc = beta[o, n_feat]
        for j in range(n_feat):
            acc += beta[o, j] * xq[j]
        value[o] = min(max(acc, lo[o]), hi[o])
        for j in range(n_base):
            jac[o, j] = beta[o, j]
        for d in range(n_der):
            g = beta[o, n_base + d]
            i0 = derived_i[d]
            j0 = derived_j[d]
            if j0 >= 0:
                jac[o, i0] += g * x_base[j0]
                jac[o, j0] += g * x_base[i0]
            else:
                p = derived_pow[d]
                jac[o, i0] += g * p * x_base[i0] ** (p - 1)
    return 1 if fitted else 0


@numba.njit(cache=True)
def find_duplicate(keys_t: np.ndarray, count: int, q_key: np.ndarray) -> int:
    """Index of a stored key exactly equal to ``q_key``, or -1."""
    n_feat = keys_t.shape[0]
    q0 = q_key[0]
    row0 = keys_t[0]
    for start in range(0, count, KNN_BLOCK):
        stop = min(start + KNN_BLOCK, count)
        # a vectorised count on the first coordinate rules out almost every block
        hits = 0
        for i in range(start, stop):
            hits += row0[i] == q0
        if hits == 0:
            continue
        for i in range(start, stop):
            if row0[i] != q0:
                continue
            same = True
            for j in range(1, n_feat):
                if keys_t[j, i] != q_key[j]:
                    same = False
                    break
            if same:
                return i
    return -1


@numba.njit(cache=True)
def add_rows_clip(
    y: np.ndarray, count: int, idx: np.ndarray, delta: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> int:
    """``y[idx[r]] += delta[r]`` (delta (len, m), or (1, m) broadcast), then clip.

    Returns 1, or, changing nothing, -1 if ``delta`` is not finite and 0 if an index is out of
    range (checked in that order, before anything changes). A repeated index gets every one of
    its increments.
    """
    n = idx.shape[0]
    m = y.shape[1]
    for r in range(delta.shape[0]):
        for j in range(m):
            if not np.isfinite(delta[r, j]):
                return -1
    for r in range(n):
        if idx[r] < 0 or idx[r] >= count:
            return 0
    bcast = delta.shape[0] == 1
    for r in range(n):
        s = idx[r]
        dr = 0 if bcast else r
        for j in range(m):
            y[s, j] = min(max(y[s, j] + delta[dr, j], lo[j]), hi[j])
    return 1


@numba.njit(cache=True)
def decay_live(traces: np.ndarray, live: np.ndarray, n_live: int, factor: float) -> None:
    """``traces[live[:n_live]] *= factor`` (the replacing-trace decay z <- gamma lambda z)."""
    for r in range(n_live):
        s = live[r]
        traces[s] *= factor


@numba.njit(cache=True)
def update_live(
    y: np.ndarray,
    traces: np.ndarray,
    live: np.ndarray,
    n_live: int,
    step: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> bool:
    """``y[p] += step * trace[p]`` for every sample with a live trace, then clip ([P] eq. 13).

    ``step`` has shape (n_outputs,) or (1,) (one step for every output). Returns False, changing
    nothing, if it is not finite.
    """
    m = y.shape[1]
    for j in range(step.shape[0]):
        if not np.isfinite(step[j]):
            return False
    bcast = step.shape[0] == 1
    for r in range(n_live):
        s = live[r]
        z = traces[s]
        if z == 0.0:
            continue
        for j in range(m):
            y[s, j] = min(max(y[s, j] + step[0 if bcast else j] * z, lo[j]), hi[j])
    return True


@numba.njit(cache=True)
def add_scalar(a: np.ndarray, count: int, value: float) -> None:
    """``a[:count] += value`` (every sample ages by dt)."""
    for i in range(count):
        a[i] += value


@numba.njit(cache=True)
def set_live(
    traces: np.ndarray,
    is_live: np.ndarray,
    live: np.ndarray,
    n_live: int,
    count: int,
    idx: np.ndarray,
    value: float,
) -> int:
    """``traces[idx] = value``, keeping the list of live traces.

    Returns the new ``n_live``, or -1 (nothing changed) if an index is out of range.
    """
    for r in range(idx.shape[0]):
        if idx[r] < 0 or idx[r] >= count:
            return -1
    for r in range(idx.shape[0]):
        s = idx[r]
        traces[s] = value
        if not is_live[s]:
            is_live[s] = True
            live[n_live] = s
            n_live += 1
    return n_live


@numba.njit(cache=True)
def reset_ages(ages: np.ndarray, count: int, idx: np.ndarray) -> bool:
    """``ages[idx] = 0``; False (nothing changed) if an index is out of range."""
    for r in range(idx.shape[0]):
        if idx[r] < 0 or idx[r] >= count:
            return False
    for r in range(idx.shape[0]):
        ages[idx[r]] = 0.0
    return True
