"""The seed of every trial of a study, derived from one root seed.

Trial ``t`` of agent ``name`` uses ::

    numpy.random.SeedSequence(root_seed, spawn_key=(zlib.crc32(name.encode()), t))

The agent part of the key is derived from the agent's *name* (not its position in the study),
so adding or removing an agent, or changing the number of trials, never changes the other
trials' seeds. ``SeedSequence(entropy, spawn_key=...)`` is numpy's own mechanism for
independent child streams (it is what ``SeedSequence.spawn`` produces).
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence

import numpy as np

from flexhdp._validation import check_int, fail

__all__ = ["SEED_SCHEME", "agent_seed_key", "trial_seeds"]

SEED_SCHEME = (
    "trial t of agent NAME uses numpy.random.SeedSequence(root_seed, "
    "spawn_key=(zlib.crc32(NAME.encode('utf-8')), t))"
)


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
