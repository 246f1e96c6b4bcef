"""The animation of a stored flight: a GIF drawn by the environment's own rendering code.

Each frame is the scene that the environment's ``render()`` draws
(:mod:`flexhdp.envs.rendering`, :mod:`flexhdp.envs.rendering3d`), for one recorded state of the
flight, so the animation shows exactly what ``render_mode="rgb_array"`` shows (the 3D
quadrotor's track runs through the states drawn so far). The flight is the one of
``trajectories.npz``: the final episode of the trial whose final-episode return is closest to
the median (:func:`flexhdp.experiment.choose_flight`).

A GIF of every control step would be large (150 frames for the quadrotor), so every
``every``-th state is drawn, by default as many as keep the GIF at 15 frames per second or
fewer (every 4th quadrotor state, 12.5 frames per second; every 3rd pendulum state), and the
GIF plays in real time. The last state is always drawn.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.animation import PillowWriter

from flexhdp._validation import check_int, check_real
from flexhdp.envs import pendulum, quadrotor2d, quadrotor3d
from flexhdp.envs.rendering import Scene, scene_figure
from flexhdp.results import Flight, atomic_write

__all__ = ["GIF_DPI", "MAX_GIF_FPS", "animation_frames", "flight_scene", "plot_animation"]

#: The most frames per second a flight's GIF plays at (the default subsampling's target).
MAX_GIF_FPS = 15.0

#: Pixels per inch of the GIF's frames: 480 x 360 for the quadrotors, 320 x 320 for the pendulum.
GIF_DPI = 80


def flight_scene(flight: Flight) -> Scene | None:
    """The scene of the environment that flew ``flight``, known by its state names; None for an
    environment that has none."""
    names = tuple(flight.state_names)
    if names == quadrotor2d.STATE_NAMES:
        return quadrotor2d.hover_scene()
    if names == pendulum.STATE_NAMES:
        return pendulum.pendulum_scene()
    if names in (quadrotor3d.state_names(a) for a in quadrotor3d.ATTITUDES):
        return quadrotor3d.hover3d_scene()
    return None


def animation_frames(
    n_states: int, dt: float, every: int | None = None, *, max_fps: float = MAX_GIF_FPS
) -> tuple[np.ndarray, float]:
    """Which states a GIF draws, and its frame rate for playing in real time.

    Parameters
    ----------
    n_states : int
        States of the flight, s_0 ... s_T (T + 1 >= 1).
    dt : float
        Control step [s].
    every : int or None
        Draw every ``every``-th state; None: the smallest step that keeps the frame rate at
        ``max_fps`` or below.
    max_fps : float

    Returns
    -------
    indices : ndarray of int
        0, every, 2 every, ..., and the last state.
    fps : float
        1 / (every dt).
    """
    owner = "animation_frames"
    check_int(n_states, "n_states", owner, low=1)
    check_real(dt, "dt", owner, low=0.0, low_inclusive=False)
    check_real(max_fps, "max_fps", owner, low=0.0, low_inclusive=False)
    if every is None:
        # 1e-9 keeps an exact ratio (dt = 0.02 at 12.5 fps) from rounding up a step.
        every = max(1, math.ceil(1.0 / (dt * max_fps) - 1e-9))
    check_int(every, "every", owner, low=1)
    indices = np.arange(0, n_states, every)
    if indices[-1] != n_states - 1:
        indices = np.append(indices, n_states - 1)
    return indices, 1.0 / (every * dt)


def plot_animation(
    flight: Flight,
    out_dir: str | os.PathLike[str],
    *,
    every: int | None = None,
    dpi: float = GIF_DPI,
) -> list[Path]:
    """Write the flight's GIF, ``out_dir/flight_<agent>.gif``, atomically.

    Parameters
    ----------
    flight : Flight
    out_dir : path-like
    every : int or None
        See :func:`animation_frames`.
    dpi : float
        Pixels per inch of the frames (see :data:`GIF_DPI`).

    Returns
    -------
    list of Path
        The GIF, or nothing for a flight of an environment without a scene.
    """
    check_real(dpi, "dpi", "plot_animation", low=0.0, low_inclusive=False)
    scene = flight_scene(flight)
    if scene is None:
        return []
    indices, fps = animation_frames(flight.states.shape[0], flight.dt, every)
    fig, ax = scene_figure(scene, dpi=dpi)
    drawing = scene.prepare(ax)
    head = f"{flight.agent}, trial {flight.trial}, episode {flight.episode}"
    path = Path(out_dir) / f"flight_{flight.agent}.gif"
    # matplotlib's stubs say int, but the writer only computes the frame duration 1000 / fps [ms],
    # and 12.5 frames per second must stay 80 ms, not become 12 (83 ms).
    writer = PillowWriter(fps=fps)  # type: ignore[arg-type]
    # PillowWriter writes to a named file; the GIF is made in a scratch folder and then moved
    # into place in one step, as every figure is.
    with tempfile.TemporaryDirectory() as scratch:
        scratch_gif = Path(scratch) / path.name
        with writer.saving(fig, str(scratch_gif), dpi):
            for k in indices:
                drawing.show(flight.states[k], title=f"{head}: t = {k * flight.dt:.2f} s")
                writer.grab_frame()
        with atomic_write(path, "wb") as fh:
            fh.write(scratch_gif.read_bytes())
    return [path]
