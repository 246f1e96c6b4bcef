"""Pictures of the environments' states: the side views behind ``render()`` and the flight GIFs.

There is one drawing code per environment: a scene (:class:`HoverScene`, :class:`PendulumScene`)
lays its picture out on a matplotlib Axes once (``prepare``), then draws each state on it from the
state alone (``show``: only the moving parts and the caption change, so a frame costs little).
:class:`SceneRenderer` gives an environment its ``render()`` (one figure per environment, redrawn
for each frame), and :mod:`flexhdp.plotting.animation` draws the frames of a recorded flight with
the same scene.

matplotlib is imported only when something is drawn, so that importing the environments (and
training, which never renders) does not pay for it.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from typing import TYPE_CHECKING, Any, Protocol

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "RENDER_MODES",
    "Drawing",
    "HoverScene",
    "PendulumScene",
    "Scene",
    "SceneRenderer",
    "StateRendering",
    "has_display",
    "scene_figure",
]

#: The render modes of every environment of the package.
RENDER_MODES: tuple[str, ...] = ("human", "rgb_array")

#: Pixels per inch of a rendered frame: 6 x 4.5 in gives the quadrotor's 600 x 450 frames.
RENDER_DPI = 100


class Drawing(Protocol):
    """A scene laid out on an Axes, redrawn for each state."""

    def show(self, state: ArrayLike, title: str | None = None) -> None:
        """Draw ``state``, under ``title`` (a first caption line above the state's readout)."""
        ...


class Scene(Protocol):
    """What a renderer needs of a scene: a figure size and the drawing of states on an Axes."""

    @property
    def figsize(self) -> tuple[float, float]:
        """Figure size [in]."""
        ...

    @property
    def axes_rect(self) -> tuple[float, float, float, float]:
        """Where the axes sit in the figure (left, bottom, width, height), as figure fractions:
        fixed, so that every frame has the same layout and equal states give equal pixels."""
        ...

    def prepare(self, ax: Axes) -> Drawing:
        """Clear ``ax`` and lay the scene out on it."""
        ...


def _caption(title: str | None, readout: str) -> str:
    return readout if title is None else f"{title}\n{readout}"


@dataclasses.dataclass(frozen=True)
class HoverScene:
    """Side view of the 2D quadrotor's hover task: the x-z plane with altitude (-z) upward.

    The airframe is drawn to scale: the arm between the front and rear rotors, each rotor disk
    seen edge-on on a short mast above the arm (front red, rear blue), tilted by the pitch
    (nose-up positive). The goal is a green cross with its altitude dashed; the ground is brown.

    The view is ``width`` x ``height`` metres around the goal. A vehicle outside it is shown in
    the neighbouring window of the same size (the view moves in whole windows, so a picture
    depends on the state alone and the goal stays put while the vehicle is near it).

    Parameters
    ----------
    arm_length, rotor_radius : float
        Centre-to-rotor distance and rotor radius [m] (the plant's ``Quadrotor2DParams``).
    goal_x, goal_z : float
        Hover goal [m, NED: ``goal_z = -10`` is 10 m up].
    width, height : float
        Size of the view [m].
    """

    arm_length: float = 0.15
    rotor_radius: float = 0.10
    goal_x: float = 0.0
    goal_z: float = -10.0
    width: float = 4.0
    height: float = 3.0

    @property
    def figsize(self) -> tuple[float, float]:
        return (6.0, 4.5)

    @property
    def axes_rect(self) -> tuple[float, float, float, float]:
        return (0.12, 0.11, 0.84, 0.78)  # room for the tick labels

    def view(self, x: float, z: float) -> tuple[float, float]:
        """Centre (x, altitude) [m] of the window that shows a vehicle at (x, z)."""
        alt, goal_alt = -z, -self.goal_z
        cx = self.goal_x + self.width * round((x - self.goal_x) / self.width)
        ch = goal_alt + self.height * round((alt - goal_alt) / self.height)
        return cx, ch

    def airframe(self, state: ArrayLike) -> list[NDArray[np.float64]]:
        """The airframe's segments in (x, altitude) [m], each an array (2, 2) of its end points:
        arm (rear to front), front mast, front rotor disk, rear mast, rear rotor disk."""
        s = np.asarray(state, dtype=np.float64)
        x, alt, theta = float(s[0]), -float(s[1]), float(s[4])
        c, sn = math.cos(theta), math.sin(theta)

        def segment(b0: tuple[float, float], b1: tuple[float, float]) -> NDArray[np.float64]:
            # Body points (forward, above the arm), by the pure pitch rotation of the body frame
            # (spec quadrotor_plant.md §2), in (x, altitude).
            body = np.array([b0, b1])
            return np.column_stack(
                (x + c * body[:, 0] - sn * body[:, 1], alt + sn * body[:, 0] + c * body[:, 1])
            )

        arm, r = self.arm_length, self.rotor_radius
        mast = 0.35 * r
        parts = [segment((-arm, 0.0), (arm, 0.0))]
        for hub in (arm, -arm):
            parts += [segment((hub, 0.0), (hub, mast)), segment((hub - r, mast), (hub + r, mast))]
        return parts

    def prepare(self, ax: Axes) -> Drawing:
        """Clear ``ax`` and lay out the view: ground, goal, axis labels, the airframe's lines."""
        ax.cla()
        ax.set_aspect("equal", adjustable="box")
        ax.axhspan(-1e3, 0.0, color="#b5a27a", zorder=0)  # the ground: altitude below 0 m
        goal_alt = -self.goal_z
        ax.axhline(goal_alt, color="tab:green", linestyle="--", linewidth=0.8)
        ax.plot([self.goal_x], [goal_alt], marker="x", color="tab:green", markersize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("altitude -z [m]")
        ax.grid(True, linewidth=0.3)
        styles = [("k", 2.0), ("k", 1.2), ("tab:red", 2.5), ("k", 1.2), ("tab:blue", 2.5)]
        lines = [ax.plot([], [], color=color, linewidth=width)[0] for color, width in styles]
        centre = ax.plot([], [], marker="o", color="k", markersize=4)[0]
        return _HoverDrawing(self, ax, lines, centre)


@dataclasses.dataclass
class _HoverDrawing:
    scene: HoverScene
    ax: Axes
    lines: list[Any]
    centre: Any

    def show(self, state: ArrayLike, title: str | None = None) -> None:
        s = np.asarray(state, dtype=np.float64)
        x, z, theta = float(s[0]), float(s[1]), float(s[4])
        cx, ch = self.scene.view(x, z)
        half_w, half_h = self.scene.width / 2, self.scene.height / 2
        # Setting the same limits again would make matplotlib recompute the ticks each frame.
        if self.ax.get_xlim() != (cx - half_w, cx + half_w):
            self.ax.set_xlim(cx - half_w, cx + half_w)
        if self.ax.get_ylim() != (ch - half_h, ch + half_h):
            self.ax.set_ylim(ch - half_h, ch + half_h)
        for line, seg in zip(self.lines, self.scene.airframe(s), strict=True):
            line.set_data(seg[:, 0], seg[:, 1])
        self.centre.set_data([x], [-z])
        readout = f"x = {x:+.2f} m, altitude = {-z:.2f} m, pitch = {math.degrees(theta):+.1f} deg"
        self.ax.set_title(_caption(title, readout), fontsize="small")


@dataclasses.dataclass(frozen=True)
class PendulumScene:
    """Front view of the motor-driven pendulum: the motor, the rod at its angle, the weight.

    theta = 0 is upright (dashed) and theta grows counter-clockwise. The motor housing is the
    grey disk at the shaft, the weight the dark disk at the centre of mass, ``length`` from it.

    Parameters
    ----------
    length : float
        Shaft to centre of mass [m] (``PendulumParams.length``).
    """

    length: float = 0.042

    @property
    def figsize(self) -> tuple[float, float]:
        return (4.0, 4.0)

    @property
    def axes_rect(self) -> tuple[float, float, float, float]:
        return (0.04, 0.03, 0.92, 0.86)  # no ticks: only the caption needs room

    def weight_position(self, state: ArrayLike) -> tuple[float, float]:
        """Centre of the weight [m] for ``state`` = [theta, thetadot], the shaft at (0, 0)."""
        theta = float(np.asarray(state, dtype=np.float64)[0])
        return -self.length * math.sin(theta), self.length * math.cos(theta)

    def prepare(self, ax: Axes) -> Drawing:
        """Clear ``ax`` and lay out the view: the upright, the motor, the rod and the weight."""
        from matplotlib.patches import Circle

        ell = self.length
        ax.cla()
        reach = 1.45 * ell
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.plot([0.0, 0.0], [0.0, 1.3 * ell], color="tab:green", linestyle="--", linewidth=0.8)
        ax.add_patch(Circle((0.0, 0.0), 0.28 * ell, color="0.6", zorder=1))
        rod = ax.plot([], [], color="k", linewidth=3.0, zorder=2)[0]
        weight = ax.add_patch(Circle((0.0, ell), 0.16 * ell, color="0.15", zorder=3))
        ax.add_patch(Circle((0.0, 0.0), 0.06 * ell, color="k", zorder=4))  # the shaft
        return _PendulumDrawing(self, ax, rod, weight)


@dataclasses.dataclass
class _PendulumDrawing:
    scene: PendulumScene
    ax: Axes
    rod: Any
    weight: Any

    def show(self, state: ArrayLike, title: str | None = None) -> None:
        s = np.asarray(state, dtype=np.float64)
        tip = self.scene.weight_position(s)
        self.rod.set_data([0.0, tip[0]], [0.0, tip[1]])
        self.weight.set_center(tip)
        readout = (
            f"theta = {math.degrees(float(s[0])):+.1f} deg from upright, "
            f"thetadot = {float(s[1]):+.2f} rad/s"
        )
        self.ax.set_title(_caption(title, readout), fontsize="small")


def has_display() -> bool:
    """Whether a window can be opened here: always on macOS and Windows, else an X or Wayland
    display must be named in the environment."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def scene_figure(scene: Scene, dpi: float = RENDER_DPI) -> tuple[Figure, Axes]:
    """A figure on the Agg canvas (no pyplot, no window) laid out for ``scene``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=scene.figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig, fig.add_axes(scene.axes_rect)


def _window_figure(scene: Scene, owner: str) -> tuple[Figure, Axes]:
    """A figure in a window of an interactive matplotlib backend, or a RuntimeError."""
    hint = (
        f"render_mode='human' of {owner} draws in a matplotlib window, so it needs a display "
        "and an interactive matplotlib backend (such as 'TkAgg' or 'QtAgg', chosen with the "
        "MPLBACKEND environment variable). Without a display, use render_mode='rgb_array' "
        "(for example under gymnasium.wrappers.RecordVideo)."
    )
    try:
        from matplotlib import pyplot

        fig = pyplot.figure(figsize=scene.figsize, dpi=RENDER_DPI)
    # A GUI toolkit that cannot start raises its own types (ImportError, TclError, ...).
    except Exception as exc:
        raise RuntimeError(f"{hint} Opening the window failed: {exc}") from exc
    # Without a display pyplot falls back to Agg, which would draw nowhere without a word.
    if getattr(fig.canvas, "required_interactive_framework", None) is None:
        pyplot.close(fig)
        where = "a display was found" if has_display() else "no display was found"
        raise RuntimeError(
            f"{hint} matplotlib's backend here is {pyplot.get_backend()!r}, which cannot "
            f"show a window ({where})."
        )
    return fig, fig.add_axes(scene.axes_rect)


class SceneRenderer:
    """The figure behind an environment's ``render()``: one per environment, redrawn per frame.

    ``"rgb_array"`` draws on the Agg canvas and returns the frame; ``"human"`` draws in a window
    and shows each frame for ``1 / fps`` seconds. ``owner`` names the environment in errors.

    Raises
    ------
    RuntimeError
        For ``"human"`` where no window can be opened (no display, or no interactive backend).
    """

    def __init__(self, scene: Scene, render_mode: str, fps: float, owner: str) -> None:
        self.scene = scene
        self.render_mode = render_mode
        self.fps = fps
        if render_mode == "human":
            self._fig, ax = _window_figure(scene, owner)
            self._fig.show()
        else:
            self._fig, ax = scene_figure(scene)
        self._drawing = scene.prepare(ax)

    def render(self, state: ArrayLike) -> NDArray[np.uint8] | None:
        """Draw ``state``: the (H, W, 3) uint8 frame for "rgb_array", None for "human"."""
        self._drawing.show(state)
        canvas: Any = self._fig.canvas
        if self.render_mode == "human":
            canvas.draw_idle()
            # Runs the window's event loop for one frame period: the flight plays in real time.
            canvas.start_event_loop(1.0 / self.fps)
            return None
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        """Release the figure (and close the window of "human")."""
        if self.render_mode == "human":
            from matplotlib import pyplot

            pyplot.close(self._fig)
        else:
            self._fig.clear()


class StateRendering:
    """``render()`` and ``close()`` of an environment whose picture is its state's scene.

    The environment calls :meth:`_start_rendering` at the end of its constructor, and
    ``render()`` itself after ``reset`` and ``step`` in "human" mode, as Gymnasium's
    environments do. It keeps its state (None before the first reset) in ``_state``.
    """

    render_mode: str | None
    metadata: dict[str, Any]
    _state: NDArray[np.float64] | None

    def _start_rendering(self, scene: Scene, render_mode: str | None) -> None:
        self.render_mode = render_mode
        self._scene = scene
        self._renderer: SceneRenderer | None = None
        if render_mode == "human":  # open the window now, so that a missing display fails early
            self._renderer = self._new_renderer(render_mode)

    def _new_renderer(self, render_mode: str) -> SceneRenderer:
        fps = float(self.metadata["render_fps"])
        return SceneRenderer(self._scene, render_mode, fps, type(self).__name__)

    def render(self) -> NDArray[np.uint8] | None:
        """The current state's picture: an (H, W, 3) uint8 array for ``render_mode="rgb_array"``
        (600 x 450 for the quadrotor, 400 x 400 for the pendulum); None for "human" (drawn in
        the window) and, with a warning, for no render mode.

        Raises
        ------
        gymnasium.error.ResetNeeded
            Before the first ``reset``.
        """
        if self.render_mode is None:
            # Gymnasium's own environments warn and return None here.
            gym.logger.warn(
                "You are calling render method without specifying any render mode. You can "
                f"specify the render_mode at initialization, e.g. {type(self).__name__}"
                '(render_mode="rgb_array")'
            )
            return None
        if self._state is None:
            raise gym.error.ResetNeeded("Call reset() before render().")
        if self._renderer is None:  # first frame, or the first after close()
            self._renderer = self._new_renderer(self.render_mode)
        return self._renderer.render(self._state)

    def close(self) -> None:
        """Release the rendering figure (and window); safe to call more than once."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
