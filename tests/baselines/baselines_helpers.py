"""Helpers of the baseline tests (a module of its own: conftest names are not unique)."""

from __future__ import annotations

import numpy as np

from flexhdp.config import ExperimentConfig, apply_overrides, load_config

#: Short episodes and small buffers: a trial of a few dozen steps, with learning updates in it.
TINY = ["episodes=3", "record_episodes=[1, 3]", "env.kwargs.max_episode_steps=30"]
TINY_HYPERPARAMETERS = {
    "SAC": ["learning_starts=10", "batch_size=16", "buffer_size=1000"],
    "TD3": ["learning_starts=10", "batch_size=16", "buffer_size=1000"],
    "PPO": ["n_steps=32", "batch_size=16", "n_epochs=2"],
}


def tiny_config(algorithm: str = "SAC", *extra: str) -> ExperimentConfig:
    """The ``<algorithm>-default`` preset, shrunk to a second or so per trial."""
    hp = [f"baseline.hyperparameters.{h}" for h in TINY_HYPERPARAMETERS[algorithm]]
    return apply_overrides(load_config(f"{algorithm.lower()}-default"), [*TINY, *hp, *extra])


def assert_same_results(a, b) -> None:
    """Two TrialResults (or TrialRecords) hold the same numbers, wall times excluded."""
    a, b = (getattr(x, "result", x) for x in (a, b))
    for name in ("returns", "greedy_returns", "steps"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert (a.phase is None) == (b.phase is None)
    if a.phase is not None:
        np.testing.assert_array_equal(a.phase, b.phase)
    assert a.memory_sizes.keys() == b.memory_sizes.keys()
    assert a.trajectories.keys() == b.trajectories.keys()
    for e in a.trajectories:
        assert a.trajectories[e].keys() == b.trajectories[e].keys()
        for k in a.trajectories[e]:
            np.testing.assert_array_equal(a.trajectories[e][k], b.trajectories[e][k])


def tiny_ffa() -> ExperimentConfig:
    """paper-ffa for 3 episodes of 30 steps with small memories, to run beside a baseline."""
    return apply_overrides(
        load_config("paper-ffa"),
        [
            *TINY,
            "agent.actor.capacity=300",
            "agent.critic.capacity=300",
            "agent.model.capacity=150",
        ],
    )


def assert_dask_matches_local(
    configs: dict[str, ExperimentConfig], tmp_path, scheduler: str, trials: int = 2
):
    """Run ``configs`` locally and on the Dask cluster at ``scheduler`` (the ``dask_scheduler``
    fixture), check every trial's numbers are the same, and return the Dask run's summary."""
    from flexhdp import results
    from flexhdp.experiment import run_study

    kwargs = {"trials": trials, "root_seed": 3, "progress": False}
    local = run_study(configs, tmp_path / "local", n_jobs=1, **kwargs)
    remote = run_study(
        configs,
        tmp_path / "dask",
        backend="dask",
        scheduler=scheduler,
        **kwargs,
    )
    assert local.complete and remote.complete
    for name in configs:
        for t in range(trials):
            assert_same_results(
                results.read_trial(results.trial_path(tmp_path / "local", name, t)),
                results.read_trial(results.trial_path(tmp_path / "dask", name, t)),
            )
    return remote
