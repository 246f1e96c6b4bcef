"""Shared fixtures for the environment tests."""

from __future__ import annotations

import warnings
from collections.abc import Callable

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

CheckerWarnings = Callable[[Callable[[], gym.Env]], list[str]]


def _checker_warnings(make_env: Callable[[], gym.Env]) -> list[str]:
    env = make_env()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    env.close()
    return [str(w.message) for w in caught]


@pytest.fixture
def checker_warnings() -> CheckerWarnings:
    """Run Gymnasium's ``check_env`` on a fresh raw environment and return its warning texts."""
    return _checker_warnings
