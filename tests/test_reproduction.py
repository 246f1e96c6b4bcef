"""The paper's headline result, at reduced size: the flexible agent beats the static one.

Helmer et al. 2018, Section VI: over 64 trials of 150 episodes the FFA agent reaches a median
episode return of about -240 and the SFA agent about -800; the FFA agent has a decent policy
within about 20 episodes and dips sharply during the hold after the expansion at episode 75.
Sixteen trials per agent, on the seeds `flexhdp reproduce` uses, check each of these claims.

One trial is chaotic, and results differ in the last bits across CPUs, so which of the 16
trials learn, crash or recover differs between machines; each test asserts a statistic over
the 16 trials whose chance of a false failure was estimated from 200 trials of each agent
(seeds 5000-5199; for episodes 1-20 of the FFA, 400 more on seeds 1000-1399, whose phase 1 is
the same). The distributions are bimodal: a trial has learned (FFA: median return of the last
10 episodes -152 to -450 in 80 % of trials) or has crashed or not learned yet (mostly -3,000
to -18,000), so a median over 16 trials sits near that gap and is not robust; where it is not,
the test counts the trials that show the claim instead. Each false-failure estimate is given
as three numbers: the binomial tail at the measured fraction p, at its one-sided 99 %
Clopper-Pearson lower bound, and under the beta-binomial posterior predictive (uniform prior
on p); a statistic that is not a count was bootstrapped (2,000,000 sets of 16 trials drawn
from the 200). All are below 1e-3.

None of them can pass by doing nothing: hovering in place (a = 0) earns -750 per episode while
the first episodes of both agents earn about -20,000 to -23,000 (mean of episodes 1-3, median
over trials), so every threshold below needs learning to clear it.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.config import load_config
from flexhdp.experiment import map_trials, trial_seeds
from flexhdp.results import TrialResult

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


def _window(r: np.ndarray, first: int, last: int) -> np.ndarray:
    """Per trial, the median return of episodes ``first`` to ``last`` (1-based, inclusive):
    one crashed episode in the window does not move it."""
    return np.median(r[:, first - 1 : last], axis=1)


def _last10(r: np.ndarray) -> np.ndarray:
    return _window(r, 141, 150)


def test_ffa_ends_near_the_papers_value(returns: dict[str, np.ndarray]) -> None:
    """At least 6 of the 16 FFA trials end (median of the last 10 episodes) in (-450, -150).

    Measured: 159 of 200 trials (p = 0.80, lower bound 0.72) end in that band; over all 200
    trials the median of the last 10 episodes has quantiles 5 %: -12,794, 10 %: -3,176, 20 %:
    -490, 50 %: -245, 75 %: -198, 95 %: -167, max -152, around the paper's -240. P(fewer than 6
    of 16) = 4e-5 / 8e-4 / 1e-4. (The median over 16 trials leaves the band with probability
    6e-3 by bootstrap.)
    """
    last = _last10(returns["paper-ffa"])
    assert np.sum((last > -450.0) & (last < -150.0)) >= 6, np.round(last)


def test_ffa_beats_sfa_and_doing_nothing(returns: dict[str, np.ndarray]) -> None:
    """The FFA's median over trials of the last-10 median beats the SFA's, and at least 6 of 16
    FFA trials beat doing nothing by 300.

    Measured: the SFA's last-10 median has quantiles 25 %: -9,201, 50 %: -3,097, 75 %: -630,
    90 %: -400 over 200 trials (30 of them above -450, as the SFA learns slowly and sometimes
    well); the FFA's is given in test_ffa_ends_near_the_papers_value. The bootstrap gives 1.3e-4
    for the FFA's median over 16 trials not beating the SFA's (with a margin of 500 it would be
    2e-2: 16 SFA trials sometimes have a median near -600). P(fewer than 6 of 16 FFA trials above
    -450) = 4e-5 / 8e-4 / 1e-4.
    """
    ffa, sfa = _last10(returns["paper-ffa"]), _last10(returns["paper-sfa"])
    assert np.median(ffa) > np.median(sfa), (np.round(ffa), np.round(sfa))
    assert np.sum(ffa > DO_NOTHING + 300.0) >= 6, np.round(ffa)


def test_ffa_learns_a_decent_policy_within_20_episodes(returns: dict[str, np.ndarray]) -> None:
    """It starts from nothing (median over trials of the mean of episodes 1-3 below -5,000) and
    at least 4 of 16 trials beat doing nothing by episodes 16-20 (median of the five).

    Measured over 600 trials: the mean of episodes 1-3 is -44,380 to -3,443 (median -19,968;
    599 of 600 below -5,000), so the median over 16 trials passes the bar unless 8 trials fail
    it: 3e-14 at the upper bound of that fraction (no bootstrap set of 2,000,000 did; the
    largest median was -6,411). The median of episodes 16-20 has quantiles 10 %: -11,424, 25 %:
    -1,452, 50 %: -245, 75 %: -157; 423 of 600 (p = 0.70, lower bound 0.66) beat -750. P(fewer
    than 4 of 16) = 3e-5 / 1e-4 / 4e-5. (The median over 16 trials misses -750 with
    probability 5e-2 by bootstrap: a third of the trials have not learned by episode 20.)
    """
    r = returns["paper-ffa"]
    assert np.median(r[:, :3].mean(axis=1)) < -5000.0, np.round(r[:, :3])
    early = _window(r, 16, 20)
    assert np.sum(early > DO_NOTHING) >= 4, np.round(early)


def test_ffa_dips_during_the_hold_and_recovers(returns: dict[str, np.ndarray]) -> None:
    """At least 4 of 16 FFA trials had learned before the expansion and dip during the hold, and
    at least 4 of 16 recover to better than doing nothing.

    Per trial, before = median of episodes 66-75, hold = the worst of episodes 76-78, after =
    median of episodes 111-150. A dip is before > -750 and hold < before - 1,000: 146 of 200
    trials (p = 0.73, lower bound 0.65); a recovery is after > -750 and after > hold + 1,000:
    140 of 200 (p = 0.70, lower bound 0.62). P(fewer than 4 of 16) = 1e-5 / 2e-4 / 2e-5 for the
    dip and 3e-5 / 5e-4 / 7e-5 for the recovery. (With the per-episode medians over 16 trials,
    as before, the bootstrap gives about 1e-2 for each.)
    """
    r = returns["paper-ffa"]
    before, hold, after = _window(r, 66, 75), r[:, 75:78].min(axis=1), _window(r, 111, 150)
    dipped = (before > DO_NOTHING) & (hold < before - 1000.0)
    recovered = (after > DO_NOTHING) & (after > hold + 1000.0)
    assert np.sum(dipped) >= 4, (np.round(before), np.round(hold))
    assert np.sum(recovered) >= 4, (np.round(hold), np.round(after))


def test_sfa_improves_over_training(returns: dict[str, np.ndarray]) -> None:
    """The SFA's median over trials of the last-10 median beats its median over trials of the
    mean of episodes 1-3 by 5,000.

    Measured over 200 trials: the mean of episodes 1-3 is -36,174 to -5,669 (median -23,073);
    the bootstrap median over 16 trials of the last-10 median has quantiles 0.1 %: -13,189,
    1 %: -9,754, 50 %: -3,154. P(the difference is below 5,000) = 3e-5 by bootstrap.
    """
    sfa = returns["paper-sfa"]
    start = float(np.median(sfa[:, :3].mean(axis=1)))
    assert float(np.median(_last10(sfa))) > start + 5000.0, (start, np.round(_last10(sfa)))
