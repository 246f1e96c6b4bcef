"""The seed scheme: a study's trial seeds from one root seed, and each trial's named children.

Trial ``t`` of agent ``name`` uses ::

    numpy.random.SeedSequence(root_seed, spawn_key=(zlib.crc32(name.encode()), t))

The agent part of the key is derived from the agent's *name* (not its position in the study),
so adding or removing an agent, or changing the number of trials, never changes the other
trials' seeds. ``SeedSequence(entropy, spawn_key=...)`` is numpy's own mechanism for
independent child streams (it is what ``SeedSequence.spawn`` produces).

Within a trial every random stream is one named child of the trial's seed (:class:`Child`),
the same for MLAC and the baselines: the learner's generator, the trial's generator, the
env's first reset and the greedy evaluation's resets, and the draws of
``MLAC.predict(deterministic=False)``. The children's numbers are part of the scheme: a
child's number never changes, or every trial would.
"""

from __future__ import annotations

import enum
import zlib
from collections.abc import Sequence

import numpy as np

from flexhdp._validation import check_int, fail

__all__ = [
    "SEED_SCHEME",
    "Child",
    "agent_seed_key",
    "child_int",
    "child_rng",
    "child_seed",
    "trial_seeds",
]

SEED_SCHEME = (
    "trial t of agent NAME uses numpy.random.SeedSequence(root_seed, "
    "spawn_key=(zlib.crc32(NAME.encode('utf-8')), t))"
)


class Child(enum.IntEnum):
    """The children of a trial's seed, by what each one seeds (its number is its spawn key)."""

    #: The learner: MLAC's generator (random initial actions, exploration), SB3's ``seed=``.
    LEARNER = 0
    #: The trial's generator: MLAC's expansion draws and purges.
    TRIAL = 1
    #: The training env's first reset (later resets continue the env's own stream).
    ENV_RESET = 2
    #: Every greedy evaluation's reset, so that each starts from the same state.
    EVALUATION = 3
    #: ``MLAC.predict(deterministic=False)``'s draws, apart from what the agent learns from.
    PREDICT = 4


def child_seed(seed: np.random.SeedSequence, child: Child) -> np.random.SeedSequence:
    """The ``child`` of a trial's seed."""
    # Children derived from the spawn key rather than seed.spawn(), which would advance the
    # SeedSequence's counter and make a second call with the same object differ.
    return np.random.SeedSequence(
        entropy=seed.entropy,
        spawn_key=(*seed.spawn_key, int(Child(child))),
        pool_size=seed.pool_size,
    )


def child_rng(seed: np.random.SeedSequence, child: Child) -> np.random.Generator:
    """A generator on the ``child`` of a trial's seed."""
    return np.random.default_rng(child_seed(seed, child))


def child_int(seed: np.random.SeedSequence, child: Child) -> int:
    """The ``child`` of a trial's seed as one int in [0, 2**32), for an API that takes an int
    (``env.reset(seed=...)``, SB3's ``seed=``)."""
    return int(child_seed(seed, child).generate_state(1)[0])


def agent_seed_key(agent: str) -> int:
    """The agent part of a trial's spawn key: CRC-32 of the UTF-8 name, in [0, 2**32)."""
    return zlib.crc32(agent.encode("utf-8"))


def trial_seeds(
    root_seed: int, agent_names: Sequence[str], trials: int
) -> dict[tuple[str, int], np.random.SeedSequence]:
    """One independent seed per (agent, trial), from one root seed.

    Parameters
    ----------
    root_seed : int
        Root entropy, >= 0.
    agent_names : sequence of str
        Agent names (distinct).
    trials : int
        Trials per agent, >= 1; trials are numbered 0 .. trials-1.

    Returns
    -------
    dict of (str, int) to numpy.random.SeedSequence
        ``SeedSequence(root_seed, spawn_key=(agent_seed_key(agent), trial))``.

    Raises
    ------
    ValueError, TypeError
        On a negative or non-int seed, trials < 1, or repeated or colliding names.
    """
    root_seed = check_int(root_seed, "root_seed", "trial_seeds", low=0)
    trials = check_int(trials, "trials", "trial_seeds", low=1)
    names = list(agent_names)
    if len(set(names)) != len(names):
        fail("agent_names", "trial_seeds", "distinct names", names)
    keys = {agent_seed_key(n): n for n in names}
    if len(keys) != len(names):  # pragma: no cover - a CRC-32 collision between two names
        raise ValueError(f"Agent names {names} collide in their seed keys; rename one.")
    return {
        (name, t): np.random.SeedSequence(root_seed, spawn_key=(agent_seed_key(name), t))
        for name in names
        for t in range(trials)
    }
