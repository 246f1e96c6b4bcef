"""Exploration by occasional Gaussian perturbation of the policy action (paper Section V.D).

Every j-th time step (and never at t = 0) the action sent to the plant is
``clip(a_t + N(0, sigma^2), low, high)`` per active action, with sigma = limit / 3 so that 99 % of
the perturbations fall inside the actuator limits. The learning sample of the original code keeps
the unperturbed action: exploration only displaces the trajectory (spec mlac_llr.md section 4.11).
The random initial actor output used while the actor holds fewer than k samples (Section V.C) is
also drawn here.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["is_exploration_step", "perturb", "random_action"]


def is_exploration_step(t: int, interval: int) -> bool:
    """Whether step ``t`` (0-based within the episode) is perturbed with exploration interval j."""
    return t > 0 and t % interval == 0


def perturb(
    a: NDArray[np.float64],
    sigma: NDArray[np.float64],
    low: NDArray[np.float64],
    high: NDArray[np.float64],
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """``clip(a + N(0, diag(sigma)^2), low, high)``; all arrays shape (n_a,), in action units."""
    out = a + sigma * rng.standard_normal(a.shape[0])
    # np.minimum/np.maximum: np.clip costs several microseconds on tiny arrays
    np.minimum(out, high, out=out)
    np.maximum(out, low, out=out)
    return out


def random_action(
    center: NDArray[np.float64],
    sigma: NDArray[np.float64],
    low: NDArray[np.float64],
    high: NDArray[np.float64],
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """``clip(center + N(0, diag(sigma)^2), low, high)``: the symmetry-breaking random action."""
    return perturb(center, sigma, low, high, rng)
