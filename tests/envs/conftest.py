"""Shared fixtures for the environment tests."""

from __future__ import annotations

import warnings
from collections.abc import Callable

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker
from render_helpers import window_opens

CheckerWarnings = Callable[[Callable[[], gym.Env]], list[str]]


def _checker_warnings(make_env: Callable[[], gym.Env]) -> list[str]:
    env = make_env()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # check_env makes the env in each declared render mode; "human" needs a window, which a
        # machine without a display cannot open (it raises, by design: test_env_rendering), so
        # the same check runs here, for "human" only where a window opens.
        check_env(env, skip_render_check=True)
        if env.render_mode is not None:
            env_render_passive_checker(env)
        for mode in env.metadata["render_modes"] if env.spec is not None else ():
            if mode == "human" and not window_opens():
                continue
            rendered = env.spec.make(render_mode=mode)
            rendered.reset()
            env_render_passive_checker(rendered)
            rendered.close()
    env.close()
    return [str(w.message) for w in caught]


@pytest.fixture
def checker_warnings() -> CheckerWarnings:
    """Run Gymnasium's ``check_env`` on a fresh raw environment and return its warning texts."""
    return _checker_warnings
