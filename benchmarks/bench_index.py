"""Exact kNN in key space: the k-d tree index of ``flexhdp.llr._index`` against brute force.

Both searches run compiled, in a compiled loop over a batch of queries, so the figures are the
cost of the search inside ``knn_fit`` (no Python dispatch). They run in the same process on the
same keys, one thread, alternating in chunks so that each ratio compares runs under the same
load; every row first checks that both give the same neighbours and distances, bit for bit.

The keys are sampled like an LLR memory's: episodes of 250 steps of damped oscillators driven
by noise, one (position, velocity) pair per two features, each episode from a random start in
[-1, 1]^d, so the samples lie along trajectories that crowd toward the origin. The queries are
the states of new episodes of the same process (what the agent sees next). ``--keys uniform``
draws both from the uniform box instead, the hard case of a k-d tree.

Tables: query time against N for d = 2, 4, 8 and k = 9, 30 (with the tree's build time and the
smallest N where the index wins), then a tree over N samples plus a buffer of samples appended
since the build (scanned linearly), which sets the rebuild threshold, then (``--leaf``) the
leaf size.

Usage::

    python benchmarks/bench_index.py            # all tables (about a minute)
    python benchmarks/bench_index.py --quick    # a few rows
    python benchmarks/bench_index.py --keys uniform --leaf
    python benchmarks/bench_index.py --plot docs/figures/index_scaling.png
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core for both searches

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

from flexhdp.llr._index import LEAF_SIZE, KDTree, build_tree, index_knn  # noqa: E402
from flexhdp.llr._search import KNN_BLOCK, knn  # noqa: E402

#: Queries per timed chunk, and chunks per search.
CHUNK = 200
ROUNDS = 6


def episodes(rng: np.random.Generator, n: int, d: int, steps: int = 250) -> np.ndarray:
    """``n`` keys (n, d) along episodes of noisy damped oscillators (see the module doc)."""
    n_ep = -(-n // steps)
    n_osc = -(-d // 2)
    omega = np.linspace(1.0, 3.0, n_osc)
    dt, zeta, noise = 0.05, 0.3, 1.5
    state = rng.uniform(-1.0, 1.0, (n_ep, 2 * n_osc))
    out = np.empty((steps, n_ep, 2 * n_osc))
    for t in range(steps):
        p, v = state[:, 0::2], state[:, 1::2]
        acc = -(omega**2) * p - 2.0 * zeta * omega * v + noise * rng.normal(size=v.shape)
        v = v + dt * acc
        state[:, 0::2] = p + dt * v
        state[:, 1::2] = v
        out[t] = state
    # episode after episode, as the memory stores them
    return np.ascontiguousarray(out.transpose(1, 0, 2).reshape(-1, 2 * n_osc)[:n, :d])


def draw(kind: str, rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """Keys (n, d) of the chosen kind."""
    if kind == "uniform":
        return rng.uniform(-1.0, 1.0, (n, d))
    return episodes(rng, n, d)


@numba.njit(cache=True)
def _brute_loop(
    keys_t: np.ndarray, count: int, qs: np.ndarray, a: int, b: int, k: int, d2: np.ndarray
) -> int:
    idx = np.empty(k, np.int64)
    dist = np.empty(k)
    acc = 0
    for i in range(a, b):
        acc += knn(keys_t, count, qs[i % qs.shape[0]], k, d2, idx, dist) + idx[0]
    return acc


@numba.njit(cache=True)
def _index_loop(
    tree: KDTree,
    keys_t: np.ndarray,
    count: int,
    qs: np.ndarray,
    a: int,
    b: int,
    k: int,
    d2: np.ndarray,
) -> int:
    idx = np.empty(k, np.int64)
    dist = np.empty(k)
    acc = 0
    for i in range(a, b):
        acc += index_knn(tree, keys_t, count, qs[i % qs.shape[0]], k, d2, idx, dist) + idx[0]
    return acc


def _interleaved(
    fn_a: Callable[[int, int], object], fn_b: Callable[[int, int], object], rounds: int
) -> tuple[float, float]:
    """Mean seconds per query of ``fn_a`` and ``fn_b`` (each runs queries ``[a, b)``), each over
    its fastest chunk; chunks of the two alternate, so both see the same background load."""
    best_a = best_b = np.inf
    for r in range(rounds):
        lo, hi = r * CHUNK, (r + 1) * CHUNK
        t0 = time.perf_counter()
        fn_a(lo, hi)
        t1 = time.perf_counter()
        fn_b(lo, hi)
        t2 = time.perf_counter()
        best_a = min(best_a, (t1 - t0) / CHUNK)
        best_b = min(best_b, (t2 - t1) / CHUNK)
    return best_a, best_b


def _check_same(
    tree: KDTree, keys_t: np.ndarray, count: int, qs: np.ndarray, k: int, d2: np.ndarray
) -> None:
    """Both searches give the same neighbours and distances, bit for bit."""
    i1, i2 = np.empty(k, np.int64), np.empty(k, np.int64)
    r1, r2 = np.empty(k), np.empty(k)
    for q in qs[:50]:
        m1 = knn(keys_t, count, q, k, d2, i1, r1)
        m2 = index_knn(tree, keys_t, count, q, k, d2, i2, r2)
        assert m1 == m2
        np.testing.assert_array_equal(i1[:m1], i2[:m2])
        assert r1[:m1].tobytes() == r2[:m2].tobytes()


def _build_time(keys_t: np.ndarray, n_tree: int, leaf: int) -> tuple[KDTree, float]:
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        tree = build_tree(keys_t, n_tree, leaf)
        best = min(best, time.perf_counter() - t0)
    return tree, best


def bench_row(
    kind: str, n: int, d: int, k: int, rng: np.random.Generator, buffer: int = 0, leaf: int = 0
) -> dict[str, float]:
    """Time one configuration: a tree over ``n`` keys plus ``buffer`` appended ones."""
    keys = draw(kind, rng, n + buffer, d)
    keys_t = np.ascontiguousarray(keys.T)
    qs = draw(kind, rng, ROUNDS * CHUNK, d)
    # new episodes start in order, so shuffle to spread each chunk over several of them
    qs = np.ascontiguousarray(qs[rng.permutation(qs.shape[0])])
    count = n + buffer
    d2 = np.empty(KNN_BLOCK)
    tree, t_build = _build_time(keys_t, n, leaf or LEAF_SIZE)
    _check_same(tree, keys_t, count, qs, k, d2)
    t_brute, t_index = _interleaved(
        lambda a, b: _brute_loop(keys_t, count, qs, a, b, k, d2),
        lambda a, b: _index_loop(tree, keys_t, count, qs, a, b, k, d2),
        ROUNDS,
    )
    return {"build": t_build, "brute": t_brute, "index": t_index}


Rows = dict[tuple[int, int, int], dict[str, float]]


def table_n(kind: str, ns: tuple[int, ...], ds: tuple[int, ...], ks: tuple[int, ...]) -> Rows:
    """Query time against N, and the crossover N per (d, k); returns the rows by (N, d, k)."""
    rng = np.random.default_rng(0)
    print(f"\nquery time, tree over all N samples (keys: {kind}, leaf {LEAF_SIZE})")
    head = f"{'N':>6} {'d':>2} {'k':>3} | {'build':>8} | {'brute':>8} {'index':>8} {'ratio':>6}"
    print(head)
    print("-" * len(head))
    # the crossover: the smallest N from which the index wins at every larger N measured
    crossover: dict[tuple[int, int], int | None] = {}
    rows: Rows = {}
    for d in ds:
        for k in ks:
            crossover[d, k] = None
            for n in ns:
                r = rows[n, d, k] = bench_row(kind, n, d, k, rng)
                print(
                    f"{n:>6} {d:>2} {k:>3} | {r['build'] * 1e3:>6.2f}ms |"
                    f" {r['brute'] * 1e6:>6.2f}us {r['index'] * 1e6:>6.2f}us"
                    f" {r['brute'] / r['index']:>5.1f}x",
                    flush=True,
                )
                if r["index"] >= r["brute"]:
                    crossover[d, k] = None
                elif crossover[d, k] is None:
                    crossover[d, k] = n
    print("\ncrossover: the smallest N from which the index is faster (None: not at the largest N)")
    for (d, k), n_win in crossover.items():
        print(f"  d={d} k={k}: {n_win}")
    return rows


def plot_scaling(rows: Rows, k: int, kind: str, path: str) -> None:
    """Query time against N on log-log axes, brute force and index per d, at ``k``."""
    import matplotlib  # deferred: only --plot draws

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for color, d in zip(
        ("tab:blue", "tab:orange", "tab:green"), sorted({d for _, d, _ in rows}), strict=False
    ):
        ns = sorted(n for n, dd, kk in rows if dd == d and kk == k)
        for key, style, label in (("brute", "--", "brute force"), ("index", "-", "k-d tree")):
            t = [rows[n, d, k][key] * 1e6 for n in ns]
            ax.loglog(ns, t, style, marker="o", ms=3, color=color, label=f"{label}, d = {d}")
    ax.set_xlabel("samples in memory N")
    ax.set_ylabel("query time [us]")
    ax.set_title(f"Exact kNN, k = {k}, one thread ({kind} keys)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    print(f"\nplot: {path}")


def table_buffer(
    kind: str, ns: tuple[int, ...], ds: tuple[int, ...], buffers: tuple[int, ...]
) -> None:
    """A tree over N plus a buffer of appended samples, k = 30."""
    rng = np.random.default_rng(1)
    k = 30
    print(f"\ntree over N, plus a linearly scanned buffer (keys: {kind}, k = {k})")
    head = f"{'N':>6} {'d':>2} {'buffer':>6} | {'brute':>8} {'index':>8} {'ratio':>6}"
    print(head)
    print("-" * len(head))
    for d in ds:
        for n in ns:
            for b in buffers:
                r = bench_row(kind, n, d, k, rng, buffer=b)
                print(
                    f"{n:>6} {d:>2} {b:>6} | {r['brute'] * 1e6:>6.2f}us"
                    f" {r['index'] * 1e6:>6.2f}us {r['brute'] / r['index']:>5.1f}x",
                    flush=True,
                )


def table_leaf(
    kind: str, ns: tuple[int, ...], ds: tuple[int, ...], leaves: tuple[int, ...]
) -> None:
    """Query and build time against the leaf size, k = 30."""
    rng = np.random.default_rng(2)
    k = 30
    print(f"\nleaf size (keys: {kind}, k = {k}); query us / build ms")
    print(f"{'N':>6} {'d':>2} | " + " ".join(f"{'leaf ' + str(s):>15}" for s in leaves))
    for d in ds:
        for n in ns:
            cells = []
            for s in leaves:
                r = bench_row(kind, n, d, k, rng, leaf=s)
                cells.append(f"{r['index'] * 1e6:>6.2f} / {r['build'] * 1e3:>5.2f}")
            print(f"{n:>6} {d:>2} | " + " ".join(f"{c:>15}" for c in cells), flush=True)


def main() -> None:
    """Print the tables (microseconds per query, milliseconds per build)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few rows only")
    parser.add_argument("--keys", choices=("episodes", "uniform"), default="episodes")
    parser.add_argument("--leaf", action="store_true", help="also the leaf-size table")
    parser.add_argument("--plot", metavar="PNG", help="draw query time against N (k = 30)")
    args = parser.parse_args()
    if args.quick:
        rows = table_n(args.keys, (1000, 9500, 20000), (4, 8), (30,))
        table_buffer(args.keys, (9500,), (4,), (0, 500, 2000))
    else:
        ns = (250, 500, 1000, 2000, 5000, 10000, 20000, 50000)
        rows = table_n(args.keys, ns, (2, 4, 8), (9, 30))
        table_buffer(args.keys, (2000, 10000, 20000), (4, 8), (0, 100, 500, 2000))
    if args.leaf:
        table_leaf(args.keys, (2000, 10000, 50000), (2, 4, 8), (8, 16, 32, 64))
    if args.plot:
        plot_scaling(rows, 30, args.keys, args.plot)


if __name__ == "__main__":
    main()
