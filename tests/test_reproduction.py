"""The paper's headline result, at reduced size: the flexible agent beats the static one.

Helmer et al. 2018, Section VI: over 64 trials of 150 episodes the FFA agent reaches a median
episode return of about -240 and the SFA agent about -800; the FFA agent has a decent policy
within about 20 episodes and dips sharply during the hold after the expansion at episode 75.
Sixteen trials per agent, on the seeds `flexhdp reproduce` uses, check each of these claims.

None of them can pass by chance or by doing nothing: the trials are seeded, and hovering in
place (a = 0) earns -750 per episode while the first episodes of both agents earn about -16,000
to -22,000, so every threshold below needs learning to clear it.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.config import load_config
from flexhdp.experiment import map_trials, trial_seeds
from flexhdp.training import TrialResult

pytestmark = pytest.mark.slow

TRIALS = 16
ROOT_SEED = 2018
DO_NOTHING = -750.0


@pytest.fixture(scope="module")
def returns() -> dict[str, np.ndarray]:
    """Per-episode returns, shape (TRIALS, 150), for paper-sfa and paper-ffa."""
    agents = ("paper-sfa", "paper-ffa")
    seeds = trial_seeds(ROOT_SEED, agents, TRIALS)
    keys = list(seeds)
    tasks = [(load_config(agent), seeds[agent, t]) for agent, t in keys]
    out: dict[str, np.ndarray] = {a: np.empty((TRIALS, 150)) for a in agents}
    for index, result in map_trials(tasks, n_jobs=-1, progress=False):
        assert isinstance(result, TrialResult), result
        agent, t = keys[index]
        out[agent][t] = result.returns
    return out


def _last10(r: np.ndarray) -> float:
    return float(np.median(r[:, -10:].mean(axis=1)))


def test_ffa_ends_near_the_papers_value(returns: dict[str, np.ndarray]) -> None:
    # the paper: about -240; 64 trials here give -270 (last 10) and -234 (final episode)
    assert -450.0 < _last10(returns["paper-ffa"]) < -150.0


def test_ffa_beats_sfa_and_doing_nothing(returns: dict[str, np.ndarray]) -> None:
    ffa, sfa = _last10(returns["paper-ffa"]), _last10(returns["paper-sfa"])
    assert ffa > sfa + 500.0
    assert ffa > DO_NOTHING + 300.0


def test_ffa_learns_a_decent_policy_within_20_episodes(returns: dict[str, np.ndarray]) -> None:
    median = np.median(returns["paper-ffa"], axis=0)
    assert median[0] < -5000.0  # it starts from nothing
    assert median[19] > DO_NOTHING


def test_ffa_dips_during_the_hold_and_recovers(returns: dict[str, np.ndarray]) -> None:
    median = np.median(returns["paper-ffa"], axis=0)
    before, hold, after = median[74], median[75:78].min(), median[110:].max()
    assert hold < before - 1000.0
    assert after > hold + 1000.0


def test_sfa_improves_over_training(returns: dict[str, np.ndarray]) -> None:
    sfa = returns["paper-sfa"]
    assert _last10(sfa) > float(np.median(sfa[:, :10].mean(axis=1))) + 5000.0
