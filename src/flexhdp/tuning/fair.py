"""The fair tuning protocol of paper Section V.C: several agents, one goal, one budget.

"The fairest way to go about this, is to optimize the learning parameters of both agents
separately using the same goal and the same set of candidate parameters." :func:`tune_fair`
tunes each agent in its own sub-directory with the same objective, the same number of
evaluations and random initial points, the same trials per evaluation on the same seeds, the
same proposal seed and the same episode count, then writes ``comparison.md`` (side by side)
and ``convergence.png`` (both curves).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from flexhdp.config import ExperimentConfig
from flexhdp.tuning.convergence import plot_convergence
from flexhdp.tuning.export import write_comparison
from flexhdp.tuning.history import TuningHistory, TuningResult
from flexhdp.tuning.preflight import check_tuning
from flexhdp.tuning.settings import TuningSettings
from flexhdp.tuning.space import SearchSpace
from flexhdp.tuning.tuner import HISTORY_FILE, history_settings, tune_config

__all__ = ["AgentSetup", "tune_fair"]

COMPARISON_FILE = "comparison.md"
CONVERGENCE_FILE = "convergence.png"


@dataclass(frozen=True)
class AgentSetup:
    """One agent of the fair protocol.

    Parameters
    ----------
    config : ExperimentConfig
        The configuration evaluated during tuning.
    space : SearchSpace
        Its search space.
    export_config : ExperimentConfig, optional
        Base of its exported ``best.toml`` (default ``config``).
    """

    config: ExperimentConfig
    space: SearchSpace
    export_config: ExperimentConfig | None = None


def tune_fair(
    agents: Mapping[str, AgentSetup],
    out_dir: str | Path,
    settings: TuningSettings | None = None,
    *,
    log: Callable[[str], None] | None = None,
) -> dict[str, TuningResult]:
    """Tune every agent with the same goal, budget and seeds; report them side by side.

    Parameters
    ----------
    agents : dict of name -> AgentSetup
        At least two agents; names become sub-directories of ``out_dir``.
    out_dir : str or Path
        Output directory.
    settings : TuningSettings, optional
        Shared by all agents (default ``TuningSettings()``); see
        :func:`flexhdp.tuning.tune_config`.
    log : callable, optional
        Receives progress lines.

    Returns
    -------
    dict of name -> TuningResult

    Raises
    ------
    ValueError
        If fewer than two agents are given or their episode counts differ (the window of the
        objective would then measure different stages of learning).
    """
    if len(agents) < 2:
        raise ValueError(
            f"The fair protocol needs at least two agents. Got {list(agents)} instead."
        )
    episodes = {name: int(setup.config.episodes) for name, setup in agents.items()}
    if len(set(episodes.values())) != 1:
        raise ValueError(
            f"The fair protocol needs the same episode count for every agent. Got {episodes}; "
            "set it with --episodes."
        )
    run = TuningSettings() if settings is None else settings
    out = Path(out_dir)
    # Validate every space and every existing history before the first trial of any agent.
    for i, (name, setup) in enumerate(agents.items()):
        check_tuning(
            setup.config,
            setup.space,
            run.objective,
            n_jobs=run.n_jobs,
            backend=run.backend,
            scheduler=run.scheduler,
            connect=i == 0,
        )
        recorded = history_settings(setup.config, setup.space, run)
        TuningHistory.check(out / name / HISTORY_FILE, recorded)
    results: dict[str, TuningResult] = {}
    for name, setup in agents.items():
        if log is not None:
            log(f"== tuning {name} ==")
        results[name] = tune_config(
            setup.config, setup.space, out / name, run, export_config=setup.export_config, log=log
        )
    plot_convergence(
        {name: out / name / HISTORY_FILE for name in agents},
        out / CONVERGENCE_FILE,
        title="Fair tuning: best objective per agent",
    )
    write_comparison(
        out / COMPARISON_FILE,
        [(name, results[name], agents[name].space, agents[name].config) for name in agents],
        run.objective,
        trials=run.trials,
        seed=run.seed,
    )
    return results
