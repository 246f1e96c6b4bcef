"""The held-out starts: M start states drawn once around s0 from the evaluation's own seed.

Every trial and every agent of a study is flown from the same starts (common random numbers),
so their held-out returns differ by the policy alone, and none of the draws comes from a
training stream. A start the env would end at once (its termination test, e.g. the 2D
quadrotor's z outside [-25, 0] m) is redrawn: the starts are in bounds by construction.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_instance, fail
from flexhdp.config.evaluation import EvaluationConfig
from flexhdp.config.experiment import ExperimentConfig
from flexhdp.envs import make_from_config

__all__ = ["MAX_REDRAWS", "StartDistribution", "held_out_starts", "start_distribution"]

#: Draws of one start before it is refused: a distribution with almost no mass in bounds is a
#: configuration error, not something to wait out.
MAX_REDRAWS = 1000

_OWNER = "held_out_starts"


class StartDistribution:
    """The start distribution of an ``[evaluation]`` table resolved against one env.

    Attributes
    ----------
    center, spread : ndarray, shape (n_s,)
        s0 (or the configured center) and the per-state spread.
    distribution : str
        "normal" or "uniform".
    """

    def __init__(
        self,
        center: NDArray[np.float64],
        spread: NDArray[np.float64],
        distribution: str,
        out_of_bounds: Any,
    ) -> None:
        self.center, self.spread, self.distribution = center, spread, distribution
        self._out_of_bounds = out_of_bounds

    def draw(self, m: int, seed: int) -> NDArray[np.float64]:
        """``m`` starts, in bounds, from ``seed``; start i is the same for every m > i."""
        rng = np.random.default_rng(seed)
        n = self.center.shape[0]
        out = np.empty((m, n))
        for i in range(m):
            for _ in range(MAX_REDRAWS):
                z = (
                    rng.standard_normal(n)
                    if self.distribution == "normal"
                    else rng.uniform(-1.0, 1.0, n)
                )
                s = self.center + self.spread * z
                if not self._out_of_bounds(s):
                    break
            else:
                expected = (
                    f"a spread whose starts are mostly inside the env's bounds ({MAX_REDRAWS} "
                    "draws of one start all left them)"
                )
                fail("evaluation.spread", _OWNER, expected, self.spread.tolist())
            out[i] = s
        out.setflags(write=False)
        return out


def _vector(value: Any, default: Any, name: str, n: int, source: str) -> NDArray[np.float64]:
    """``value`` (or the env's ``default``) as (n,), or an error naming ``evaluation.<name>``."""
    if value is None:
        if default is None:
            fail(f"evaluation.{name}", _OWNER, f"given: the env has no {source}", None)
        value = default
    arr = np.asarray(value, dtype=np.float64).ravel()
    if arr.shape != (n,):
        expected = f"one entry per state of the env ({n} entries)"
        fail(f"evaluation.{name}", _OWNER, expected, arr.tolist())
    return arr


def start_distribution(env: gym.Env[Any, Any], evaluation: EvaluationConfig) -> StartDistribution:
    """The start distribution of ``evaluation`` on ``env`` (dimensions checked).

    Raises
    ------
    ValueError
        If ``evaluation.spread`` or ``evaluation.center`` has not one entry per state of the
        env, or is left out where the env has no ``start_std`` (``initial_state``).
    """
    check_instance(evaluation, "evaluation", _OWNER, EvaluationConfig)
    task = env.unwrapped
    n = int(np.prod(env.observation_space.shape or (0,)))
    s0 = getattr(task, "initial_state", None)
    if s0 is None:
        s0, _ = env.reset(seed=0)
    center = _vector(evaluation.center, s0, "center", n, "initial_state")
    spread = _vector(evaluation.spread, getattr(task, "start_std", None), "spread", n, "start_std")
    test = getattr(task, "is_out_of_bounds", None)
    return StartDistribution(
        center, spread, evaluation.distribution, test if test is not None else lambda s: False
    )


def held_out_starts(
    env_or_config: gym.Env[Any, Any] | ExperimentConfig,
    evaluation: EvaluationConfig | None = None,
) -> NDArray[np.float64]:
    """The held-out starts of ``evaluation`` on an env, or of a configuration's own table.

    Parameters
    ----------
    env_or_config : gymnasium.Env or ExperimentConfig
        The env (its ``initial_state``, ``start_std`` and ``is_out_of_bounds`` are read), or a
        configuration, whose env is made from ``env.id`` and ``env.kwargs``.
    evaluation : EvaluationConfig, optional
        The start distribution; None: the configuration's ``evaluation`` table (or the
        defaults, ``EvaluationConfig()``, where it has none).

    Returns
    -------
    ndarray, shape (M, n_s), read-only
        The starts, in the env's observation form, each inside the env's bounds; the same for
        the same distribution and seed on every machine.

    Raises
    ------
    ValueError
        See :func:`start_distribution`; also when a start cannot be drawn in bounds.
    """
    if isinstance(env_or_config, ExperimentConfig):
        table = evaluation or env_or_config.evaluation or EvaluationConfig()
        env = make_from_config(env_or_config.env)
        try:
            return start_distribution(env, table).draw(table.starts, table.seed)
        finally:
            env.close()
    check_instance(env_or_config, "env_or_config", _OWNER, (gym.Env, ExperimentConfig))
    table = evaluation or EvaluationConfig()
    return start_distribution(env_or_config, table).draw(table.starts, table.seed)
