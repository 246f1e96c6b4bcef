"""Two results directories compared agent by agent: :func:`compare_directories`.

Reads each directory's ``curves.csv`` (required) and its ``config.toml`` and ``manifest.json``
(used when present and readable: an absent, older or damaged file only loses the lines that
would come from it), checks that every agent present on both sides can be compared (same
episodes per trial, enough trials for the corrected level), and compares each such agent with
the statistics of :mod:`flexhdp.comparison.statistics`, all tests Holm-corrected together.
The result, :class:`StudyComparison` with one :class:`AgentComparison` per agent, also holds
the bit-identity of the common trials and the configuration and provenance differences of
:mod:`flexhdp.comparison.manifests`; :meth:`StudyComparison.to_dict` is the JSON form.
"""

from __future__ import annotations

import os
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexhdp.comparison.manifests import (
    agent_config_differences,
    has_provenance,
    provenance_differences,
)
from flexhdp.comparison.statistics import (
    CORRECTION,
    DEFAULT_ALPHA,
    DEFAULT_CONFIDENCE,
    DEFAULT_RESAMPLES,
    MEASURED_COLUMNS,
    METRICS,
    TEST,
    Interval,
    SampleComparison,
    compare_samples,
    holm,
    identical_trials,
    metric_values,
    min_attainable_p,
    min_trials,
)
from flexhdp.results import (
    CONFIG,
    CURVES,
    MANIFEST,
    Curves,
    ResultsFileError,
    read_curves,
    read_json,
    read_study_config,
)

__all__ = [
    "AgentComparison",
    "ComparisonError",
    "StudyComparison",
    "TooFewTrialsError",
    "UnreadableFileWarning",
    "compare_directories",
]


class ComparisonError(ValueError):
    """The directories cannot be compared (not results, no common agent, too few trials)."""


class TooFewTrialsError(ComparisonError):
    """An agent has too few trials for the test; :func:`~flexhdp.comparison.compare_bits`
    still says whether the two are bit-identical."""


class UnreadableFileWarning(UserWarning):
    """A ``config.toml`` or ``manifest.json`` of a compared directory could not be read."""


@dataclass(frozen=True)
class AgentComparison:
    """One agent present in both directories.

    Attributes
    ----------
    agent : str
    metrics : dict of str to SampleComparison
        Keys of :data:`METRICS`: "final" and "last10", and "greedy" ("held_out",
        "held_out_worst") where both directories measured a greedy return (a held-out
        evaluation) after every trial's final episode.
    adjusted_p : dict of str to float
        Holm-adjusted p-value of each metric (over all tests of the comparison).
    differ : dict of str to bool
        Whether each metric's test rejects at the family-wise level.
    verdict : {"agree", "differ"}
        "differ" when any metric differs.
    episodes : int
        Episodes per trial (the same on both sides).
    common_trials, identical_trials : int
        Trials present on both sides, and of these the bit-identical ones.
    config_differences : list of str or None
        Configuration keys of the agent that differ between the two ``config.toml``; None
        when a file could not be read.
    """

    agent: str
    metrics: dict[str, SampleComparison]
    adjusted_p: dict[str, float]
    differ: dict[str, bool]
    verdict: str
    episodes: int
    common_trials: int
    identical_trials: int
    config_differences: list[str] | None

    @property
    def bit_identical(self) -> bool:
        """Every trial is on both sides and all its returns are equal to the last bit."""
        n = self.metrics["final"]
        return self.common_trials == n.n_a == n.n_b == self.identical_trials


@dataclass(frozen=True)
class StudyComparison:
    """Two results directories compared by :func:`compare_directories`.

    Attributes
    ----------
    dir_a, dir_b : str
    alpha : float
        Family-wise level of the verdicts.
    confidence : float
        Level of the intervals.
    n_resamples, seed : int
        Bootstrap settings.
    test, correction : str
        The test and the multiple-comparison correction.
    n_tests : int
        Number of tests corrected together (agents x metrics).
    agents : list of AgentComparison
    only_a, only_b : list of str
        Agents found in one directory only (not compared).
    provenance : list of tuple (str, str, str)
        ``(field, value in A, value in B)`` for every recorded machine or software fact that
        differs between the two manifests ("not recorded" where one lacks it).
    provenance_recorded : tuple of bool
        Whether each manifest records the machine (:mod:`flexhdp.provenance`).
    verdict : {"agree", "differ"}
        "differ" when any agent differs.
    """

    dir_a: str
    dir_b: str
    alpha: float
    confidence: float
    n_resamples: int
    seed: int
    test: str
    correction: str
    n_tests: int
    agents: list[AgentComparison]
    only_a: list[str]
    only_b: list[str]
    provenance: list[tuple[str, str, str]] = field(default_factory=list)
    provenance_recorded: tuple[bool, bool] = (False, False)
    verdict: str = "agree"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable form (the ``--json`` file of ``flexhdp compare``)."""

        def interval(i: Interval) -> dict[str, float]:
            return {"estimate": i.estimate, "low": i.low, "high": i.high}

        return {
            "dir_a": self.dir_a,
            "dir_b": self.dir_b,
            "alpha": self.alpha,
            "confidence": self.confidence,
            "n_resamples": self.n_resamples,
            "seed": self.seed,
            "test": self.test,
            "correction": self.correction,
            "n_tests": self.n_tests,
            "verdict": self.verdict,
            "only_a": list(self.only_a),
            "only_b": list(self.only_b),
            "provenance_recorded": list(self.provenance_recorded),
            "provenance_differences": [{"field": f, "a": a, "b": b} for f, a, b in self.provenance],
            "agents": {
                ac.agent: {
                    "verdict": ac.verdict,
                    "episodes": ac.episodes,
                    "common_trials": ac.common_trials,
                    "identical_trials": ac.identical_trials,
                    "bit_identical": ac.bit_identical,
                    "config_differences": ac.config_differences,
                    "metrics": {
                        m: {
                            "description": METRICS[m],
                            "n_a": s.n_a,
                            "n_b": s.n_b,
                            "median_a": interval(s.median_a),
                            "median_b": interval(s.median_b),
                            "difference": interval(s.difference),
                            "statistic": s.statistic,
                            "p_value": s.p_value,
                            "adjusted_p": ac.adjusted_p[m],
                            "prob_a_greater": s.prob_a_greater,
                            "iqm_a": interval(s.iqm_a),
                            "iqm_b": interval(s.iqm_b),
                            "prob_improvement": interval(s.prob_improvement),
                            "differ": ac.differ[m],
                        }
                        for m, s in ac.metrics.items()
                    },
                }
                for ac in self.agents
            },
        }


def _read_curves(path: Path) -> Curves:
    # A missing or damaged file is a file error (OSError, ResultsFileError), not bad input.
    try:
        return read_curves(path / CURVES)
    except (OSError, ResultsFileError):
        raise
    except (ValueError, IndexError) as exc:
        raise ResultsFileError(f"Cannot read '{path / CURVES}': {exc}") from exc


def _read_optional(path: Path, reader: Any) -> dict[str, Any] | None:
    if not path.is_file():
        return None  # an absent file only loses the lines that would come from it
    try:
        data = reader(path)
    except (OSError, ValueError) as exc:  # ResultsFileError included
        warnings.warn(
            f"'{path}' cannot be read ({exc}); what it records is left out of the comparison "
            "(shown as not recorded).",
            UnreadableFileWarning,
            stacklevel=3,
        )
        return None
    return data if isinstance(data, dict) else None


def _agent_returns(
    curves_a: Any, curves_b: Any, common: list[str]
) -> tuple[
    dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    dict[tuple[str, str], tuple[np.ndarray, np.ndarray]],
]:
    """Per common agent (trials A, returns A, trials B, returns B), and the metrics measured
    only where a study measured them (greedy and held-out returns) where both sides did after
    every trial's final episode."""
    data: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
    measured: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}
    for agent in common:
        try:
            ra, rb = curves_a.matrix(agent), curves_b.matrix(agent)
            for m, column in MEASURED_COLUMNS.items():
                ga, gb = curves_a.matrix(agent, column), curves_b.matrix(agent, column)
                if not (np.isnan(ga[:, -1]).any() or np.isnan(gb[:, -1]).any()):
                    measured[(agent, m)] = (ga, gb)
        except (KeyError, ValueError) as exc:
            raise ComparisonError(str(exc)) from exc
        data[agent] = (curves_a.trials(agent), ra, curves_b.trials(agent), rb)
    return data, measured


def compare_directories(
    dir_a: str | os.PathLike[str],
    dir_b: str | os.PathLike[str],
    *,
    alpha: float = DEFAULT_ALPHA,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = 0,
) -> StudyComparison:
    """Compare, agent by agent, the ``curves.csv`` of two results directories.

    Parameters
    ----------
    dir_a, dir_b : path-like
        Results directories (``curves.csv``; ``config.toml`` and ``manifest.json`` are used
        when present and readable).
    alpha : float
        Family-wise level of the verdicts, in (0, 1); Holm's correction over all tests (two
        or, with greedy returns on both sides, three per agent).
    confidence, n_resamples, seed
        Bootstrap intervals, as in :func:`compare_samples`. Each agent's generator is seeded
        from ``seed`` and the agent's name, so that adding an agent changes no other output.

    Returns
    -------
    StudyComparison

    Raises
    ------
    ComparisonError
        When a ``curves.csv`` cannot be read, the directories have no agent in common, an
        agent's trials differ in episodes between the directories, or an agent has too few
        trials for the test to reach the corrected level (:func:`min_trials`).
    """
    if not 0.0 < alpha < 1.0:
        raise ComparisonError(f"alpha must be in (0, 1). Got {alpha!r} instead.")
    a, b = Path(dir_a), Path(dir_b)
    curves_a, curves_b = _read_curves(a), _read_curves(b)
    common = [x for x in curves_a.agents if x in curves_b.agents]
    only_a = [x for x in curves_a.agents if x not in curves_b.agents]
    only_b = [x for x in curves_b.agents if x not in curves_a.agents]
    if not common:
        raise ComparisonError(
            f"'{a}' (agents {curves_a.agents}) and '{b}' (agents {curves_b.agents}) have no "
            "agent in common: nothing to compare."
        )
    data, measured = _agent_returns(curves_a, curves_b, common)
    tested = {
        a: [m for m in METRICS if m not in MEASURED_COLUMNS or (a, m) in measured] for a in common
    }
    n_tests = sum(len(ms) for ms in tested.values())
    needed = min_trials(alpha, n_tests)
    for agent in common:
        _, ra, _, rb = data[agent]
        if ra.shape[1] != rb.shape[1]:
            raise ComparisonError(
                f"Agent {agent!r} has {ra.shape[1]} episodes per trial in '{a}' and "
                f"{rb.shape[1]} in '{b}': its final episodes are not comparable."
            )
        best = min_attainable_p(ra.shape[0], rb.shape[0])
        if best > alpha / n_tests:
            raise TooFewTrialsError(
                f"Agent {agent!r} has {ra.shape[0]} trial(s) in '{a}' and {rb.shape[0]} in "
                f"'{b}': too few to test. The smallest p-value the Mann-Whitney test can give "
                f"with these is {best:.2g}, above Holm's first level alpha / {n_tests} = "
                f"{alpha / n_tests:.2g} ({n_tests} tests of {len(common)} agent(s)); at "
                f"least {needed} trials per directory are needed."
            )

    samples: dict[str, dict[str, SampleComparison]] = {}
    for agent, (_, ra, _, rb) in data.items():
        agent_seed = [seed, zlib.crc32(agent.encode())]
        samples[agent] = {
            m: compare_samples(
                metric_values(measured[(agent, m)][0] if m in MEASURED_COLUMNS else ra, m),
                metric_values(measured[(agent, m)][1] if m in MEASURED_COLUMNS else rb, m),
                confidence=confidence,
                n_resamples=n_resamples,
                seed=int(np.random.SeedSequence(agent_seed).generate_state(1)[0]),
            )
            for m in tested[agent]
        }
    keys = [(agent, m) for agent in common for m in tested[agent]]
    adjusted, reject = holm([samples[agent][m].p_value for agent, m in keys], alpha)
    adj = {k: float(p) for k, p in zip(keys, adjusted, strict=True)}
    rej = {k: bool(r) for k, r in zip(keys, reject, strict=True)}

    config_a = _read_optional(a / CONFIG, read_study_config)
    config_b = _read_optional(b / CONFIG, read_study_config)
    agents = []
    for agent in common:
        ta, ra, tb, rb = data[agent]
        n_common, n_same = identical_trials(ta, ra, tb, rb)
        differ = {m: rej[(agent, m)] for m in tested[agent]}
        agents.append(
            AgentComparison(
                agent=agent,
                metrics=samples[agent],
                adjusted_p={m: adj[(agent, m)] for m in tested[agent]},
                differ=differ,
                verdict="differ" if any(differ.values()) else "agree",
                episodes=int(ra.shape[1]),
                common_trials=n_common,
                identical_trials=n_same,
                config_differences=agent_config_differences(config_a, config_b, agent),
            )
        )
    manifest_a = _read_optional(a / MANIFEST, read_json)
    manifest_b = _read_optional(b / MANIFEST, read_json)
    return StudyComparison(
        dir_a=str(a),
        dir_b=str(b),
        alpha=float(alpha),
        confidence=float(confidence),
        n_resamples=int(n_resamples),
        seed=int(seed),
        test=TEST,
        correction=CORRECTION,
        n_tests=n_tests,
        agents=agents,
        only_a=only_a,
        only_b=only_b,
        provenance=provenance_differences(manifest_a, manifest_b),
        provenance_recorded=(has_provenance(manifest_a), has_provenance(manifest_b)),
        verdict="differ" if any(x.verdict == "differ" for x in agents) else "agree",
    )
