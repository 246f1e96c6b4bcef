"""One trial of a Stable-Baselines3 baseline, recorded like a trial of MLAC.

:func:`run_baseline_trial` is to a ``[baseline]`` configuration what
:func:`flexhdp.training.run_trial` is to an MLAC one: a pure function of (config, seed) that
returns a :class:`~flexhdp.results.TrialResult`, so the study runner, the results files, the
report and ``compare`` treat both alike. The seeds are the trial seed's children of
:mod:`flexhdp.seeds`, as in ``run_trial``: ``Child.LEARNER`` seeds SB3 (``seed=``: Python's,
numpy's global and torch's generators and the action space), ``Child.ENV_RESET`` the training
env's first reset (later resets continue the env's own stream), ``Child.EVALUATION`` every
greedy evaluation's reset.

Training runs ``model.learn`` with ``StopTrainingOnMaxEpisodes(episodes)``; ``total_timesteps``
is ``episodes`` times the env's step limit, the most the episodes can take, so that the
algorithms' schedules (a decaying learning rate or clip range) span the trial's budget.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from flexhdp._validation import check_instance, fail, type_name
from flexhdp.baselines.algorithms import (
    MODULES,
    action_noise,
    algorithm_class,
    check_hyperparameters,
    constructor_kwargs,
)
from flexhdp.baselines.wrappers import BaselineEnv, check_spaces, wrap_env
from flexhdp.config import BaselineConfig, ExperimentConfig
from flexhdp.envs import ModelBasedTask, make_from_config
from flexhdp.greedy import evaluation_episodes, greedy_return
from flexhdp.held_out.starts import held_out_starts
from flexhdp.mlac.task import reward_functions
from flexhdp.results.trial_result import TrialResult
from flexhdp.seeds import Child, child_int
from flexhdp.trial_state import held_out_log

__all__ = ["BaselineRun", "check_baseline", "run_baseline_trial", "train_baseline"]

#: Held while a baseline trains: SB3 seeds and draws from the process's global generators.
_GLOBAL_GENERATORS = threading.Lock()


@dataclass(frozen=True, eq=False)
class BaselineRun:
    """A trained baseline: its trial record and the SB3 model as training left it.

    Attributes
    ----------
    result : TrialResult
    model : stable_baselines3.common.base_class.BaseAlgorithm
        The model; its env is the training env (``model.get_env()``), still open.
    """

    result: TrialResult
    model: Any


def _baseline(config: Any, owner: str) -> BaselineConfig:
    """``config``'s [baseline], refusing anything but an ExperimentConfig that has one."""
    if not isinstance(config, ExperimentConfig):
        expected = "an ExperimentConfig with a [baseline], e.g. load_config('sac-default')"
        fail("config", owner, expected, type_name(config), TypeError)
    if config.baseline is None:
        expected = (
            "a configuration with a [baseline] table; an MLAC configuration's trial is "
            "flexhdp.training.run_trial"
        )
        fail("config", owner, expected, f"the MLAC configuration {config.name!r}")
    return config.baseline


def _step_limit(env: gym.Env[Any, Any], algorithm: str) -> int:
    """The env's ``max_episode_steps`` (its TimeLimit), which bounds the trial's steps."""
    limit = env.spec.max_episode_steps if env.spec is not None else None
    if limit is None:
        fail(
            "env",
            f"the {algorithm} baseline",
            "an env with a step limit (max_episode_steps), which bounds the steps of a trial",
            env.spec.id if env.spec is not None else type_name(env.unwrapped),
        )
    return int(limit)


def _task(env: gym.Env[Any, Any]) -> tuple[Any, Any, tuple[str, ...], tuple[str, ...], float]:
    """Reward, pure transition, state and action names, and dt of the greedy evaluation.

    On an env with flexhdp's :class:`~flexhdp.envs.ModelBasedTask` (both of flexhdp's envs) the
    greedy return is summed exactly as MLAC's: the task's rho, and the out-of-bounds step
    counted through the pure dynamics. On any other env it is the sum of the env's rewards.
    """
    base = env.unwrapped
    obs, act = env.observation_space, env.action_space
    assert isinstance(obs, gym.spaces.Box) and isinstance(act, gym.spaces.Box)
    if isinstance(base, ModelBasedTask):
        rho = reward_functions(base.reward_function)[0]
        return rho, base.transition, base.state_names, base.action_names, float(base.dt)
    states = tuple(f"s{i}" for i in range(obs.shape[0]))
    actions = tuple(f"a{i}" for i in range(int(np.prod(act.shape))))
    return None, None, states, actions, float(getattr(base, "dt", math.nan))


def _model(baseline: BaselineConfig, wrapped: BaselineEnv, seed: int | None) -> Any:
    cls = algorithm_class(baseline.algorithm, baseline.library_name)
    # check_spaces made it a flat Box
    n_actions = int(np.prod(wrapped.env.action_space.shape or (1,)))
    noise = action_noise(baseline.action_noise, n_actions)
    extra = {} if noise is None else {"action_noise": noise}
    return cls(
        "MlpPolicy",
        wrapped.env,
        seed=seed,
        device="cpu",
        verbose=0,
        **extra,
        **constructor_kwargs(baseline.hyperparameters),
    )


def check_baseline(config: ExperimentConfig) -> float:
    """Build what a trial of the baseline ``config`` builds, without training; its dt.

    Every error a trial would raise before its first step is raised here, so that a study
    refuses a configuration before it writes anything: the installation, the hyperparameter
    names, the env's spaces and step limit, and whatever SB3's constructor refuses.

    Returns
    -------
    float
        The env's control step [s] (NaN where the env has no ``dt``).

    Raises
    ------
    ImportError
        If Stable-Baselines3 is not installed.
    TypeError, ValueError
        On an unknown hyperparameter (with the valid names), an env whose spaces the wrappers
        cannot handle (a Discrete action space, say), an env without a step limit, or a value
        SB3 refuses.
    """
    baseline = _baseline(config, "check_baseline")
    check_hyperparameters(baseline.algorithm, baseline.hyperparameters, baseline.library_name)
    env = make_from_config(config.env)
    try:
        check_spaces(env, baseline.algorithm)
        _step_limit(env, baseline.algorithm)
        dt = _task(env)[4]
        if config.evaluation is not None:
            # a start distribution that does not fit the env is refused before any trial
            held_out_starts(env, config.evaluation)
        wrapped = wrap_env(env)
        try:
            _model(baseline, wrapped, seed=0)
        except (AssertionError, TypeError, ValueError) as exc:
            raise ValueError(
                f"{MODULES[baseline.library_name]}.{baseline.algorithm} refuses the [baseline] "
                f"hyperparameters {baseline.hyperparameters!r}: {exc}"
            ) from exc
    finally:
        env.close()
    return dt


def train_baseline(
    config: ExperimentConfig,
    seed: np.random.SeedSequence,
    *,
    record_episodes: Iterable[int] | None = None,
) -> BaselineRun:
    """Train the baseline of ``config`` for ``config.episodes`` episodes from trial seed ``seed``.

    Torch runs on one thread (``torch.set_num_threads(1)``), as each worker of a study has one
    core; in this process that setting stays. An SBX baseline's JAX runs on its CPU backend with
    one thread (:mod:`flexhdp.baselines.jax_cpu`, set before SBX is imported).

    SB3 draws from the process's global generators (Python's, numpy's and torch's), which its
    ``seed=`` sets, so two trainings in threads of one process would draw from each other's
    streams. Trainings in one process therefore run one at a time (a lock), and a trial's
    numbers do not depend on how many threads a Dask worker has; the parallelism of a study is
    its processes (loky workers, or Dask workers started with one thread each).

    Parameters
    ----------
    config : ExperimentConfig
        A configuration with a ``[baseline]`` table.
    seed : numpy.random.SeedSequence
        The trial's seed.
    record_episodes : iterable of int, optional
        1-based episodes whose flights are kept; ``config.record_episodes`` when None.

    Returns
    -------
    BaselineRun
        The trial's record and the trained model.
    """
    baseline = _baseline(config, "train_baseline")
    check_instance(seed, "seed", "train_baseline", np.random.SeedSequence)
    check_hyperparameters(baseline.algorithm, baseline.hyperparameters, baseline.library_name)
    import torch  # the optional [baselines] extra, which SB3 has just been found to bring

    torch.set_num_threads(1)
    with _GLOBAL_GENERATORS:
        return _train(config, baseline, seed, record_episodes)


def _train(
    config: ExperimentConfig,
    baseline: BaselineConfig,
    seed: np.random.SeedSequence,
    record_episodes: Iterable[int] | None,
) -> BaselineRun:
    from stable_baselines3.common.callbacks import CallbackList, StopTrainingOnMaxEpisodes

    from flexhdp.baselines._callback import EpisodeLog

    record = set(config.record_episodes if record_episodes is None else record_episodes)
    env = make_from_config(config.env)
    eval_env = make_from_config(config.env) if config.evaluation_interval else None
    held_out = held_out_log(config)
    try:
        check_spaces(env, baseline.algorithm)
        limit = _step_limit(env, baseline.algorithm)
        rho, transition, states, actions, _ = _task(env)
        wrapped = wrap_env(env)
        model = _model(baseline, wrapped, seed=child_int(seed, Child.LEARNER))
        # SB3's seed= also seeds the env's next reset; the env's own seed replaces it, as in
        # run_trial. It applies to the first reset only.
        model.get_env().seed(child_int(seed, Child.ENV_RESET))
        evaluation_seed = child_int(seed, Child.EVALUATION)
        policy = wrapped.policy(model)

        def greedy() -> float:
            assert eval_env is not None
            return greedy_return(eval_env, policy, rho, transition, evaluation_seed)

        def fly(episode: int) -> None:
            # the same held-out starts as MLAC's, summed the same way
            assert held_out is not None
            held_out.measure(episode, policy, rho, transition)

        evaluate = evaluation_episodes(config.episodes, config.evaluation_interval)
        log = EpisodeLog(
            wrapped,
            config.episodes,
            evaluate if eval_env is not None else (),
            greedy,
            record,
            held_out=None if held_out is None else (held_out.due, fly),
        )
        stop = StopTrainingOnMaxEpisodes(max_episodes=config.episodes)
        model.learn(total_timesteps=config.episodes * limit, callback=CallbackList([log, stop]))
    except BaseException:
        env.close()
        raise
    finally:
        if eval_env is not None:
            eval_env.close()
        if held_out is not None:
            held_out.close()
    if log.done != config.episodes:  # pragma: no cover - the step bound is never reached first
        raise RuntimeError(f"training stopped after {log.done} of {config.episodes} episodes")
    # no memory sizes and no phases: a baseline has neither LLR memories nor a curriculum
    result = TrialResult(
        returns=log.returns,
        steps=log.steps,
        wall_time=log.wall_time,
        trajectories=log.trajectories,
        state_names=states,
        action_names=actions,
        greedy_returns=log.greedy_returns,
        **(held_out.fields() if held_out is not None else {}),
    )
    return BaselineRun(result=result, model=model)


def run_baseline_trial(
    config: ExperimentConfig,
    seed: np.random.SeedSequence,
    *,
    record_episodes: Iterable[int] | None = None,
) -> TrialResult:
    """Run one trial of the baseline ``config``: :func:`train_baseline`, keeping the record.

    The study runner's trial function for ``[baseline]`` configurations
    (:func:`flexhdp.experiment.map_trials` picks it). A pure function of (config, seed).

    Returns
    -------
    TrialResult
        ``returns``: each episode's sum of env rewards, earned with the algorithm's own
        exploration; ``greedy_returns``: as for MLAC (:mod:`flexhdp.greedy`), measured
        after every ``config.evaluation_interval``-th episode and the last; the held-out
        fields (an ``[evaluation]`` table): the deterministic policy flown from the same
        held-out starts as MLAC's (:mod:`flexhdp.held_out`); ``steps``: env
        steps per episode; ``wall_time``: seconds per episode, its learning updates and greedy
        evaluation included; ``memory_sizes``: empty (a baseline has no LLR memories);
        ``phase``: None (it has no curriculum).
    """
    run = train_baseline(config, seed, record_episodes=record_episodes)
    run.model.get_env().close()
    return run.result
