"""The seed scheme's named children: each name is the spawn key it always was."""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.seeds import Child, child_int, child_rng, child_seed

#: The children's numbers before they had names; every trial's numbers rest on them.
NUMBERS = {
    Child.LEARNER: 0,
    Child.TRIAL: 1,
    Child.ENV_RESET: 2,
    Child.EVALUATION: 3,
    Child.PREDICT: 4,
}


@pytest.mark.parametrize("child", list(Child))
def test_a_named_child_is_its_spawn_key_under_the_trial_seed(child: Child) -> None:
    seed = np.random.SeedSequence(2018, spawn_key=(12345, 3))
    expected = np.random.SeedSequence(2018, spawn_key=(12345, 3, NUMBERS[child]))
    got = child_seed(seed, child)
    assert got.spawn_key == expected.spawn_key and got.entropy == 2018
    assert got.generate_state(4).tolist() == expected.generate_state(4).tolist()
    assert child_int(seed, child) == int(expected.generate_state(1)[0])
    assert child_rng(seed, child).random() == np.random.default_rng(expected).random()


def test_children_are_distinct_and_asking_twice_gives_the_same_child() -> None:
    seed = np.random.SeedSequence(7)
    assert len({child_int(seed, c) for c in Child}) == len(Child)
    # derived from the spawn key, not seed.spawn(), which would advance a counter
    assert child_int(seed, Child.TRIAL) == child_int(seed, Child.TRIAL)
    assert seed.n_children_spawned == 0
