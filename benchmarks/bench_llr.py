"""LLR query and insert-then-query latency against the paper's way of doing it ([P] Sec. III.E).

The reference stores the samples in numpy arrays, rebuilds a scipy ``cKDTree`` on the keys after
every insertion (as [P] and its code do) and fits eq. 10 with ``np.linalg.pinv``. Both run in
the same process on the same data, one thread each, and must give the same predictions (checked).
A second table times the per-step bookkeeping calls of a memory against the bare numpy operation
each performs.

Usage::

    python benchmarks/bench_llr.py            # the full table (about 15 s)
    python benchmarks/bench_llr.py --quick    # three rows
    python benchmarks/bench_llr.py --crossover    # where the k-d tree beats the scan

``--crossover`` times ``LLR.query`` with ``index="brute"`` against ``index="kdtree"`` on the
same samples (a fresh tree, an empty buffer), alternately, for growing N: the smallest N from
which the tree is faster is the crossover that ``index="auto"`` uses
(``flexhdp.llr.search_index.crossover``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core for both implementations

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from flexhdp.llr import LLR, Rule  # noqa: E402


class ReferenceLLR:
    """The paper's LLR: arrays + a KD-tree rebuilt after each insertion + the pinv fit of eq. 10."""

    def __init__(self, x: np.ndarray, y: np.ndarray, scales: np.ndarray, k: int) -> None:
        self.x = x.copy()
        self.y = y.copy()
        self.scales = scales
        self.k = k
        self.tree = cKDTree(self.x / self.scales)

    def insert(self, x: np.ndarray, y: np.ndarray) -> None:
        self.x = np.vstack([self.x, x])
        self.y = np.vstack([self.y, y])
        self.tree = cKDTree(self.x / self.scales)

    def query(self, xq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        _, idx = self.tree.query(xq / self.scales, k=self.k)
        a = np.vstack([self.x[idx].T, np.ones(self.k)])
        beta = self.y[idx].T @ a.T @ np.linalg.pinv(a @ a.T)
        return beta @ np.append(xq, 1.0), beta[:, :-1], idx


def _interleaved(
    fn_a: Callable[[int], object],
    fn_b: Callable[[int], object],
    size_a: int,
    size_b: int,
    rounds: int,
) -> tuple[float, float]:
    """Mean seconds per call of ``fn_a`` and ``fn_b``, each over its fastest chunk.

    Chunks of the two alternate (round r calls ``fn_a(i)`` for i in ``[r size_a, (r+1) size_a)``,
    then the same for ``fn_b``), so both see the same background load on a shared machine.
    """
    best_a = best_b = np.inf
    for r in range(rounds):
        t0 = time.perf_counter()
        for i in range(r * size_a, (r + 1) * size_a):
            fn_a(i)
        t1 = time.perf_counter()
        for i in range(r * size_b, (r + 1) * size_b):
            fn_b(i)
        t2 = time.perf_counter()
        best_a = min(best_a, (t1 - t0) / size_a)
        best_b = min(best_b, (t2 - t1) / size_b)
    return best_a, best_b


def bench_row(n: int, n_in: int, k: int, rng: np.random.Generator) -> dict[str, float]:
    """Time one configuration; assert both implementations agree."""
    n_out = 2
    scales = rng.uniform(0.5, 6.0, n_in)
    x = rng.normal(size=(n, n_in)) * scales
    a = rng.normal(size=(n_out, n_in))
    y = x @ a.T + 0.1 * np.sin(x).sum(axis=1, keepdims=True)
    ours = LLR(n_in, n_out, k=k, capacity=n, scales=scales)
    for xi, yi in zip(x, y, strict=True):
        ours.add(xi, yi, rule=Rule.NEW_KEY)
    ref = ReferenceLLR(x, y, scales, k)

    n_q = 2000
    xq = rng.normal(size=(n_q, n_in)) * scales
    for i in range(50):  # agreement, and warm-up of both paths
        q = ours.query(xq[i])
        v, jac, idx = ref.query(xq[i])
        assert set(q.indices.tolist()) == set(np.asarray(idx).tolist())
        np.testing.assert_allclose(q.value, v, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(q.jacobian, jac, rtol=1e-6, atol=1e-8)
    t_ours_q, t_ref_q = _interleaved(
        lambda i: ours.query(xq[i % n_q]), lambda i: ref.query(xq[i % n_q]), 500, 100, 8
    )

    # insert-then-query: one new sample, then a query (N grows by one per cycle). Chunks of the
    # two alternate; ours runs longer chunks so that the caches the reference's tree rebuild
    # evicts do not dominate its figure.
    rounds, size_ours, size_ref = 4, 60, 15
    x_ours = rng.normal(size=(rounds * size_ours, n_in)) * scales
    x_ref = rng.normal(size=(rounds * size_ref, n_in)) * scales
    y_ours, y_ref = x_ours @ a.T, x_ref @ a.T

    def cycle_ours(i: int) -> None:
        ours.add(x_ours[i], y_ours[i], rule=Rule.NEW_KEY)
        ours.query(xq[i])

    def cycle_ref(i: int) -> None:
        ref.insert(x_ref[i], y_ref[i])
        ref.query(xq[i])

    t_ours_c, t_ref_c = _interleaved(cycle_ours, cycle_ref, size_ours, size_ref, rounds)
    # the same insertions in our LLR give the reference's predictions
    check = LLR(n_in, n_out, k=k, capacity=n, scales=scales)
    for xi, yi in zip(ref.x, ref.y, strict=True):
        assert check.add(xi, yi, rule=Rule.NEW_KEY)
    for i in range(20):
        q = check.query(xq[-1 - i])
        v, _, _ = ref.query(xq[-1 - i])
        np.testing.assert_allclose(q.value, v, rtol=1e-7, atol=1e-9)
    return {"q_ours": t_ours_q, "q_ref": t_ref_q, "c_ours": t_ours_c, "c_ref": t_ref_c}


def bench_step_calls(rng: np.random.Generator, n: int = 9500, n_in: int = 4, k: int = 30) -> None:
    """Per-call cost of the bookkeeping an MLAC step does on a memory, against the bare numpy
    operation each call performs (no validation), measured alternately in the same run."""
    scales = rng.uniform(0.5, 6.0, n_in)
    x = rng.normal(size=(n, n_in)) * scales
    llr = LLR(n_in, 1, k=k, capacity=n, scales=scales, traces=True)
    for xi in x:
        llr.add(xi, [0.0], rule=Rule.NEW_KEY)
    xq = rng.normal(size=n_in) * scales
    q = llr.query(xq)
    idx = q.indices
    y = np.zeros((n, 1))
    ages = np.zeros(n)
    traces = np.zeros(n)
    traces[idx] = 0.5
    live = np.flatnonzero(traces)
    step = np.float64(1e-9)
    delta = np.array([1e-9])

    def update_by_traces_np(_i: int) -> None:
        y[live, 0] += step * traces[live]

    def decay_np(_i: int) -> None:
        traces[live] *= 1.0

    # decay by 1.0 so that repeated calls do not run into subnormal traces
    calls: list[tuple[str, Callable[[int], object], Callable[[int], object]]] = [
        ("age(dt)", lambda _i: llr.age(0.02), lambda _i: ages.__iadd__(0.02)),
        ("reset_age(idx)", lambda _i: llr.reset_age(idx), lambda _i: ages.__setitem__(idx, 0.0)),
        (
            "set_traces(idx)",
            lambda _i: llr.set_traces(idx, 1.0),
            lambda _i: traces.__setitem__(idx, 1.0),
        ),
        ("decay_traces(f)", lambda _i: llr.decay_traces(1.0), decay_np),
        ("update_by_traces(s)", lambda _i: llr.update_by_traces(step), update_by_traces_np),
        ("update(idx, d)", lambda _i: llr.update(idx, delta), lambda _i: np.add.at(y, idx, delta)),
    ]
    print(f"\nstep calls on N={n}, n_in={n_in}, k={k} (bare: the numpy operation, unvalidated)")
    print(f"{'call':<22}{'ours':>10}{'bare':>10}")
    for name, ours, bare in calls:
        t_ours, t_bare = _interleaved(ours, bare, 2000, 2000, 5)
        print(f"{name:<22}{t_ours * 1e6:>8.2f}us{t_bare * 1e6:>8.2f}us")
    t_add, _ = _interleaved(
        lambda _i: llr.add(xq, delta, query=q, rule=Rule.TOLERANCE), lambda _i: None, 2000, 1, 5
    )
    print(f"{'add(x, y, query)':<22}{t_add * 1e6:>8.2f}us{'-':>10}")


def bench_crossover(rng: np.random.Generator, k: int = 27) -> None:
    """``LLR.query`` with the tree against the scan, by N and n_features, and the crossover."""
    sizes = (100, 200, 300, 400, 500, 700, 1000, 1400, 2000)
    print(f"\nLLR.query, k={k}: brute / kdtree (fresh tree), microseconds")
    print(f"{'n_in':>4} " + " ".join(f"{n:>12}" for n in sizes) + "   crossover")
    for d in (2, 4, 6, 8):
        cells, cross = [], None
        for n in sizes:
            scales = rng.uniform(0.5, 6.0, d)
            x = rng.normal(size=(n, d)) * scales
            llrs = [LLR(d, 2, k=k, capacity=n, scales=scales, index=m) for m in ("brute", "kdtree")]
            for llr in llrs:
                for xi in x:
                    llr.add(xi, xi[:2], rule=Rule.NEW_KEY)
            llrs[1]._mem.refresh_index()  # a tree over all N, no buffer
            xq = rng.normal(size=(1000, d)) * scales
            t_b, t_t = _interleaved(
                lambda i, a=llrs[0], q=xq: a.query_unchecked(q[i % 1000]),
                lambda i, b=llrs[1], q=xq: b.query_unchecked(q[i % 1000]),
                500,
                500,
                8,
            )
            cells.append(f"{t_b * 1e6:>5.1f}/{t_t * 1e6:<5.1f}")
            if cross is None and t_t < t_b:
                cross = n
        print(f"{d:>4} " + " ".join(f"{c:>12}" for c in cells) + f"   {cross}")


def main() -> None:
    """Print the latency table (microseconds) with the reference/ours ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three rows only")
    parser.add_argument("--crossover", action="store_true", help="the tree/scan crossover only")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    if args.crossover:
        bench_crossover(rng)
        return
    if args.quick:
        rows = [(1000, 2, 9), (6600, 4, 21), (9500, 4, 30)]
    else:
        rows = [(n, d, k) for n in (1000, 6600, 9500) for d in (2, 4, 6) for k in (9, 30)]
    print("LLR latency, one thread; ours vs the reference (cKDTree rebuilt per insert + pinv)")
    head = (
        f"{'N':>5} {'n_in':>4} {'k':>3} | {'query ours':>11} {'query ref':>10} {'ratio':>6} |"
        f" {'cycle ours':>11} {'cycle ref':>10} {'ratio':>6}"
    )
    print(head)
    print("-" * len(head))
    for n, d, k in rows:
        r = bench_row(n, d, k, rng)
        print(
            f"{n:>5} {d:>4} {k:>3} | {r['q_ours'] * 1e6:>9.1f}us {r['q_ref'] * 1e6:>8.1f}us"
            f" {r['q_ref'] / r['q_ours']:>5.1f}x | {r['c_ours'] * 1e6:>9.1f}us"
            f" {r['c_ref'] * 1e6:>8.1f}us {r['c_ref'] / r['c_ours']:>5.0f}x",
            flush=True,
        )
    print("targets: query < 50 us at N=9500, n_in=4, k=30; cycle >= 30x faster than the reference")
    bench_step_calls(rng)


if __name__ == "__main__":
    main()
