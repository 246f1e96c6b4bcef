"""Gaussian-process expected-improvement proposals (paper Section V.C), via ``bayes_opt``.

The paper tuned both agents with scikit-optimize's ``gp_minimize`` and the expected-improvement
acquisition. scikit-optimize's original repository is archived, so the Gaussian process and the
acquisition come from the maintained ``bayesian-optimization`` package (``bayes_opt``,
``acquisition.ExpectedImprovement``), which also handles integer parameters. The kernel mirrors
``gp_minimize``'s default: a constant times an anisotropic Matern-5/2 kernel (one length scale
per search coordinate, initialised to that coordinate's range) plus a white-noise term, because
the trial-averaged objective of a stochastic learner is noisy in its parameters.

Every proposal is a *pure function* of the registered history, the tuning seed and the index of
the evaluation: a fresh optimiser is built for each proposal, the history is registered into it,
and its random state is derived from ``SeedSequence(seed, spawn_key=(1, index))``. A tuning run
that is killed and started again therefore proposes exactly what an uninterrupted run would have.

The returns of a learning agent are heavy-tailed: one candidate that crashes the vehicle scores
-15,000 where good ones score -200 to -400. A Gaussian process fitted to such values spends its
amplitude on the crashes and sees no structure among the good candidates. The ``"symlog"`` warp
fits the process to ``sign(y) log(1 + |y|)`` instead: a monotone map, so the best candidate is
the same, but -400 and -300 now differ by as much as -16,000 and -12,000 do. The margin ``xi``
is then in warped units (0.01 is about 1 % of a return).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from flexhdp.tuning.space import SearchSpace, Value

__all__ = [
    "WARPS",
    "optimiser_random_state",
    "propose_expected_improvement",
    "propose_random",
    "warp_objective",
]

#: Maps of the objective the Gaussian process may be fitted to (see the module docstring).
WARPS = ("none", "symlog")

#: spawn_key stream of the optimiser's random states (the trial seeds use stream 0).
OPTIMISER_STREAM = 1
#: Attempts to replace a proposal that repeats an evaluated point before accepting the repeat.
_MAX_REDRAWS = 20


def optimiser_random_state(seed: int, index: int) -> np.random.RandomState:
    """The random state of proposal ``index`` of a tuning run with root ``seed``.

    ``bayes_opt`` and scikit-learn's Gaussian process take a legacy ``RandomState``; it is built
    on an MT19937 bit generator seeded from a child ``SeedSequence``, so proposals stay
    independent of the trials' streams and of each other.
    """
    sequence = np.random.SeedSequence(seed, spawn_key=(OPTIMISER_STREAM, index))
    return np.random.RandomState(np.random.MT19937(sequence))


def warp_objective(value: float, warp: str) -> float:
    """The value the Gaussian process is fitted to for objective ``value``."""
    if warp == "symlog":
        return math.copysign(math.log1p(abs(value)), value)
    return value


def _pbounds(space: SearchSpace) -> dict[str, tuple[Any, ...]]:
    out: dict[str, tuple[Any, ...]] = {}
    for p in space.parameters:
        if p.is_choice:
            out[p.name] = p.choices  # bayes_opt's categorical parameter, one-hot in the kernel
        elif p.is_library_int:
            out[p.name] = (int(p.low), int(p.high), int)
        else:
            lo, hi = p.bounds
            out[p.name] = (lo, hi)
    return out


def _build(space: SearchSpace, random_state: np.random.RandomState, xi: float) -> Any:
    # Deferred: bayes_opt and scikit-learn take 1-2 s to import, which every
    # `flexhdp` command would pay (the CLI registers `tune` by importing this package).
    from bayes_opt import BayesianOptimization, acquisition
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    with warnings.catch_warnings():
        # bayes_opt flags integer parameters as experimental; they are documented and tested.
        warnings.simplefilter("ignore", UserWarning)
        optimizer = BayesianOptimization(
            f=None,
            pbounds=_pbounds(space),
            acquisition_function=acquisition.ExpectedImprovement(xi=xi),
            random_state=random_state,
            verbose=0,
            allow_duplicate_points=False,
        )
    # One length scale per kernel input: a choice of n settings is n one-hot inputs of range 1.
    ranges = np.concatenate(
        [
            np.ones(len(p.choices)) if p.is_choice else np.diff([p.bounds])[0]
            for p in space.parameters
        ]
    )
    kernel = ConstantKernel(1.0, (1e-2, 1e3)) * Matern(
        length_scale=ranges,
        length_scale_bounds=np.column_stack([1e-2 * ranges, 1e2 * ranges]),
        nu=2.5,
    ) + WhiteKernel(noise_level=1e-2, noise_level_bounds=(1e-6, 1e1))
    # gp_minimize restarts the hyper-parameter fit twice; bayes_opt's default is 5.
    optimizer.set_gp_params(kernel=kernel, n_restarts_optimizer=2)
    return optimizer


def _library_params(space: SearchSpace, x: NDArray[np.float64]) -> dict[str, float | str]:
    """Search coordinates as ``bayes_opt`` takes them: a choice by its name, the rest as floats."""
    return {
        p.name: p.choices[int(u)] if p.is_choice else float(u)
        for p, u in zip(space.parameters, x, strict=True)
    }


def _coordinates(space: SearchSpace, point: Mapping[str, Any]) -> NDArray[np.float64]:
    """Search coordinates of a ``bayes_opt`` point (a choice comes back as its name)."""
    return np.array(
        [
            p.to_coordinate(point[p.name]) if p.is_choice else float(point[p.name])
            for p in space.parameters
        ]
    )


def propose_random(space: SearchSpace, random_state: np.random.RandomState) -> dict[str, Value]:
    """A uniform random point in search coordinates (log-uniform for log parameters)."""
    optimizer = _build(space, random_state, xi=0.0)
    point = optimizer.random_sample(1)[0]
    return space.from_coordinates(_coordinates(space, point))


def _key(space: SearchSpace, params: Mapping[str, Value]) -> tuple[float, ...]:
    return tuple(space.to_coordinates(params).tolist())


def propose_expected_improvement(
    space: SearchSpace,
    observed: Sequence[Mapping[str, Value]],
    objectives: Sequence[float],
    random_state: np.random.RandomState,
    *,
    xi: float = 0.01,
    warp: str = "none",
) -> dict[str, Value]:
    """The maximiser of expected improvement given the evaluated points.

    Parameters
    ----------
    space : SearchSpace
        The search space.
    observed : sequence of dict
        Evaluated assignments ``{name: value}``, in evaluation order.
    objectives : sequence of float
        Their maximised objectives; non-finite values (failed evaluations) are registered as
        the worst finite objective. Repeated points are registered once (the first).
    random_state : numpy.random.RandomState
        Drives the GP hyper-parameter restarts and the acquisition search.
    xi : float
        Expected-improvement margin, in units of the warped objective (``bayes_opt``'s ``xi``).
    warp : {"none", "symlog"}
        The map of the objective the Gaussian process is fitted to.

    Returns
    -------
    dict
        The proposal. If it repeats an evaluated point, a random point is drawn instead (up to
        20 times), since the objective with a fixed seed set would only give the same value.
    """
    if len(observed) != len(objectives):
        raise ValueError(
            f"The 'objectives' must have one value per observed point ({len(observed)}). "
            f"Got {len(objectives)} instead."
        )
    finite = [v for v in objectives if math.isfinite(v)]
    if not finite:
        return propose_random(space, random_state)
    worst = min(finite)
    optimizer = _build(space, random_state, xi=xi)
    seen: set[tuple[float, ...]] = set()
    for params, value in zip(observed, objectives, strict=True):
        key = _key(space, params)
        if key in seen:
            continue
        seen.add(key)
        target = warp_objective(value if math.isfinite(value) else worst, warp)
        with warnings.catch_warnings():
            # Coordinates of clipped log values may sit an ulp outside the bounds.
            warnings.simplefilter("ignore")
            optimizer.register(params=_library_params(space, np.asarray(key)), target=target)
    with warnings.catch_warnings(), threadpool_limits(limits=1):
        # scikit-learn warns when a length scale reaches its bound; the fit is still usable.
        # One BLAS thread: the matrices are tiny, so threads only contend (2-3x slower on a
        # busy machine), and a fixed thread count keeps the proposals bit-reproducible.
        warnings.simplefilter("ignore")
        suggestion = optimizer.suggest()
    proposal = space.from_coordinates(_coordinates(space, suggestion))
    for _ in range(_MAX_REDRAWS):
        if _key(space, proposal) not in seen:
            break
        proposal = propose_random(space, random_state)
    return proposal
