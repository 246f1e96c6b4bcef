"""A training trial is the same, bit for bit, whether the LLRs search a k-d tree or scan.

The index of the LLR (``LLR(index=...)``) is a speed switch, not a setting of the experiment, so
it is not in the config; the test forces it by the default of ``LLR``'s keyword. The trial is
the golden one shortened to 8 episodes with the phase change at episode 4, so the memories
also go through the expansion (a reload of every memory, and a rebuild of its tree).
"""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.config import apply_overrides, load_config
from flexhdp.llr import LLR
from flexhdp.results import TrialResult
from flexhdp.training import run_trial

OVERRIDES = ["episodes=8", "curriculum.phases.0.start_episode=4"]


def _trial(monkeypatch: pytest.MonkeyPatch, index: str) -> TrialResult:
    defaults = LLR.__init__.__kwdefaults__
    assert defaults is not None
    monkeypatch.setitem(defaults, "index", index)
    cfg = apply_overrides(load_config("paper-ffa"), OVERRIDES)
    return run_trial(cfg, np.random.SeedSequence(20180108))


def test_trial_is_identical_with_and_without_the_tree(monkeypatch: pytest.MonkeyPatch) -> None:
    brute = _trial(monkeypatch, "brute")
    tree = _trial(monkeypatch, "kdtree")
    np.testing.assert_array_equal(brute.returns, tree.returns)
    np.testing.assert_array_equal(brute.steps, tree.steps)
    np.testing.assert_array_equal(brute.phase, tree.phase)
    assert brute.memory_sizes.keys() == tree.memory_sizes.keys()
    for name, sizes in brute.memory_sizes.items():
        np.testing.assert_array_equal(sizes, tree.memory_sizes[name], err_msg=name)
    assert brute.trajectories.keys() == tree.trajectories.keys()
    for ep, flight in brute.trajectories.items():
        for key, values in flight.items():
            np.testing.assert_array_equal(values, tree.trajectories[ep][key], err_msg=key)
    assert max(int(s.max()) for s in brute.memory_sizes.values()) > 100
