"""Helpers of the rendering tests (a module of its own: conftest names are not unique)."""

from __future__ import annotations

import functools

from flexhdp.envs import Quadrotor2DEnv


@functools.cache
def window_opens() -> bool:
    """Whether render_mode="human" can open its window here (a display and a GUI backend)."""
    try:
        Quadrotor2DEnv(render_mode="human").close()
    except RuntimeError:
        return False
    return True
