"""The three-view picture of the 3D quadrotor: top, rear and side views of vehicle and track.

:class:`Hover3DScene` is a :class:`~flexhdp.envs.rendering.Scene`, so it serves the 3D
environment's ``render()`` (through :class:`~flexhdp.envs.rendering.StateRendering`) and the
flight animations of :mod:`flexhdp.plotting.animation` as the 2D scenes do. A perspective picture
would hide the small offsets that matter in hover (a few centimetres of drift, a few degrees of
roll) behind the foreshortening; three orthographic views show each of them to scale, as an
engineering drawing does.

The airframe is drawn from the state alone; the track is the one thing that is not: it is the
positions drawn so far, kept by the scene's :class:`Track` until its owner clears it (the
environment does at every ``reset``).

matplotlib is imported only when something is drawn, as in :mod:`flexhdp.envs.rendering`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexhdp.envs.attitude import euler_to_quaternion, quaternion_to_euler
from flexhdp.envs.rendering import Drawing

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "VIEWS",
    "Hover3DScene",
    "Track",
    "body_to_earth",
    "plot_position",
    "project",
]

#: The three views, each as the (horizontal, vertical) indices into the plot coordinates
#: (x, y, altitude) [m]: "top" looks down (east right, north up), "rear" looks north from behind
#: the vehicle (east right, up up: a positive roll lowers the right rotor on the right), and
#: "side" looks west (north right, up up: the 2D scene's view).
VIEWS: dict[str, tuple[int, int]] = {"top": (1, 0), "rear": (1, 2), "side": (0, 2)}

_VIEW_TITLES = {
    "top": "top, looking down",
    "rear": "rear, looking north",
    "side": "side, looking west",
}

# Where each view sits in the figure (left, bottom, width, height) as figure fractions of the
# 6 x 4.5 in frame: 210 x 157.5 px at 100 dpi, the 4:3 of the views' windows, so that equal
# scaling leaves them as laid out. The rear view lies under the top view (both have y across)
# and beside the side view (both have the altitude up), as in a third-angle drawing.
_VIEW_RECTS = {
    "top": (0.092, 0.522, 0.35, 0.35),
    "rear": (0.092, 0.084, 0.35, 0.35),
    "side": (0.567, 0.084, 0.35, 0.35),
}
_KEY_RECT = (0.567, 0.522, 0.35, 0.35)
# The container axes: its title is the caption, above the views.
_AXES_RECT = (0.0, 0.0, 1.0, 0.9)

# Rotor hubs in body axes (x forward, y right, z down), in the plant's order: front, right,
# rear, left (plus configuration, spec of flexhdp.envs.quadrotor3d_dynamics), and their colours:
# front red and rear blue as in the 2D scene, the side rotors grey.
_HUBS = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
_ROTOR_COLORS = ("tab:red", "0.45", "tab:blue", "0.45")
_DISK_POINTS = 25  # per rotor disk: a closed polygon, smooth at these sizes


def body_to_earth(state: ArrayLike) -> NDArray[np.float64]:
    """Direction cosine matrix (3, 3) from body to earth (NED) axes of a 3D quadrotor state.

    The state's length gives its attitude: 12 entries hold the Euler angles (phi, theta, psi) in
    entries 6..8, 13 the quaternion (q0..q3, scalar first, normalised here) in 6..9, as
    :class:`~flexhdp.envs.quadrotor3d.Quadrotor3DEnv` observes them.

    Raises
    ------
    ValueError
        For a state of another length, or a quaternion of zero norm.
    """
    s = np.asarray(state, dtype=np.float64)
    if s.shape == (12,):
        q = euler_to_quaternion(s[6:9])
    elif s.shape == (13,):
        norm = float(np.linalg.norm(s[6:10]))
        if not norm > 0.0:
            raise ValueError(
                "The 'state' parameter of body_to_earth must hold a quaternion of non-zero norm "
                f"in entries 6..9. Got {s[6:10].tolist()} instead."
            )
        q = s[6:10] / norm
    else:
        raise ValueError(
            "The 'state' parameter of body_to_earth must be a 3D quadrotor state of shape (12,) "
            f"(Euler angles) or (13,) (quaternion). Got shape {s.shape} instead."
        )
    q0, q1, q2, q3 = (float(v) for v in q)
    # The transpose of the plant's earth-to-body matrix (quadrotor3d_dynamics), written out.
    return np.array(
        [
            [q0**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
            [2 * (q1 * q2 + q0 * q3), q0**2 - q1**2 + q2**2 - q3**2, 2 * (q2 * q3 - q0 * q1)],
            [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0**2 - q1**2 - q2**2 + q3**2],
        ]
    )


def plot_position(state: ArrayLike) -> NDArray[np.float64]:
    """The vehicle's centre in plot coordinates (x, y, altitude) [m]: NED with z flipped up."""
    s = np.asarray(state, dtype=np.float64)
    return np.array([s[0], s[1], -s[2]])


def project(points: ArrayLike, view: str) -> NDArray[np.float64]:
    """Points (n, 3) in plot coordinates (x, y, altitude), as seen in ``view`` (a key of
    :data:`VIEWS`): their (horizontal, vertical) coordinates, shape (n, 2)."""
    if view not in VIEWS:
        raise ValueError(
            f"The 'view' parameter of project must be one of {', '.join(map(repr, VIEWS))}. "
            f"Got {view!r} instead."
        )
    h, v = VIEWS[view]
    p = np.asarray(points, dtype=np.float64)
    return np.column_stack((p[:, h], p[:, v]))


class Track:
    """The positions (x, y, altitude) [m] a scene has drawn since it was last cleared.

    A new position is kept only where it differs from the last one, so that drawing a state
    again (``render()`` twice without a step) leaves the track as it was.
    """

    def __init__(self) -> None:
        self._points: list[NDArray[np.float64]] = []

    def clear(self) -> None:
        """Forget every position: the next one drawn starts a new track."""
        self._points.clear()

    def add(self, position: NDArray[np.float64]) -> None:
        """Append ``position`` (3,), unless it is the last one."""
        if not self._points or not np.array_equal(self._points[-1], position):
            self._points.append(np.array(position, dtype=np.float64))

    @property
    def points(self) -> NDArray[np.float64]:
        """The positions in the order drawn, shape (n, 3)."""
        return np.array(self._points).reshape(-1, 3)


@dataclasses.dataclass(frozen=True)
class Hover3DScene:
    """Top, rear and side views of the 3D quadrotor's hover task, with the track flown so far.

    Each view shows the airframe to scale, rotated by its attitude: the two arms of the plus
    configuration, each rotor's mast (up the body's -z axis) and its disk at the mast's top,
    front rotor red, rear blue, the side rotors grey. The goal is a green cross (its altitude
    dashed in the rear and side views), the ground brown, the track grey. The caption reads out
    the position, the altitude and the roll, pitch and yaw angles.

    Each view is ``width`` x ``height`` metres around the goal, in whole windows as in
    :class:`~flexhdp.envs.rendering.HoverScene`: a vehicle outside it is shown in the
    neighbouring window of the same size. The frame is 600 x 450 pixels at 100 dpi.

    Parameters
    ----------
    arm_length, rotor_radius : float
        Centre-to-rotor distance and rotor radius [m] (the plant's ``Quadrotor3DParams``).
    goal : tuple of float
        Hover goal (x, y, z) [m, NED: z = -10 is 10 m up].
    width, height : float
        Size of each view [m], across and up.
    track : Track
        The positions drawn so far; its owner clears it where an episode starts.
    """

    arm_length: float = 0.15
    rotor_radius: float = 0.10
    goal: tuple[float, float, float] = (0.0, 0.0, -10.0)
    width: float = 4.0
    height: float = 3.0
    track: Track = dataclasses.field(default_factory=Track, compare=False, repr=False)

    @property
    def figsize(self) -> tuple[float, float]:
        return (6.0, 4.5)

    @property
    def axes_rect(self) -> tuple[float, float, float, float]:
        return _AXES_RECT

    def view_centre(self, state: ArrayLike, view: str) -> tuple[float, float]:
        """Centre (horizontal, vertical) [m] of the window of ``view`` that shows ``state``."""
        h, v = VIEWS[view]
        at, goal = plot_position(state), plot_position(self.goal)
        spans = {h: self.width, v: self.height}
        ch, cv = (goal[i] + spans[i] * round((at[i] - goal[i]) / spans[i]) for i in (h, v))
        return float(ch), float(cv)

    def airframe(self, state: ArrayLike) -> list[NDArray[np.float64]]:
        """The airframe's polylines in plot coordinates (x, y, altitude) [m], each (n, 3): the
        rear-to-front arm, the left-to-right arm, then per rotor (front, right, rear, left) its
        mast (hub to top) and its disk (a closed circle)."""
        r_be = body_to_earth(state)
        centre = plot_position(state)
        flip = np.array([1.0, 1.0, -1.0])  # NED to (x, y, altitude)

        def placed(body: NDArray[np.float64]) -> NDArray[np.float64]:
            return centre + (body @ r_be.T) * flip

        hubs = self.arm_length * _HUBS
        mast = np.array([0.0, 0.0, -0.35 * self.rotor_radius])  # up is body -z
        angle = np.linspace(0.0, 2.0 * math.pi, _DISK_POINTS)
        circle = self.rotor_radius * np.column_stack(
            (np.cos(angle), np.sin(angle), np.zeros_like(angle))
        )
        parts = [placed(hubs[[2, 0]]), placed(hubs[[3, 1]])]
        for hub in hubs:
            parts += [placed(np.array([hub, hub + mast])), placed(hub + mast + circle)]
        return parts

    def prepare(self, ax: Axes) -> Drawing:
        """Clear ``ax`` and lay the three views out in it: the ground, the goal, the key, and
        the lines of the airframe, its centre and the track."""
        ax.cla()
        ax.set_axis_off()
        self.track.clear()  # a new drawing starts a new track
        goal = plot_position(self.goal)
        views: dict[str, Any] = {}
        # The rear view shares y with the top view above it, the altitude with the side view.
        views["top"] = ax.inset_axes(_in_container(_VIEW_RECTS["top"]))
        views["rear"] = ax.inset_axes(_in_container(_VIEW_RECTS["rear"]), sharex=views["top"])
        views["side"] = ax.inset_axes(_in_container(_VIEW_RECTS["side"]), sharey=views["rear"])
        for name, sub in views.items():
            _lay_out_view(sub, name, goal)
        key = ax.inset_axes(_in_container(_KEY_RECT))
        key.set_axis_off()
        key.text(
            0.05,
            0.5,
            "front rotor red, rear blue\ntrack grey, goal green\n"
            f"each view {self.width:g} m x {self.height:g} m\nNED frame: altitude = -z",
            transform=key.transAxes,
            va="center",
            fontsize="small",
        )
        lines: dict[str, list[Any]] = {}
        for name, sub in views.items():
            styles = [("k", 2.0), ("k", 2.0)]
            for color in _ROTOR_COLORS:
                styles += [("k", 1.0), (color, 1.5)]
            track = sub.plot([], [], color="0.6", linewidth=1.0)[0]
            parts = [sub.plot([], [], color=c, linewidth=w)[0] for c, w in styles]
            centre = sub.plot([], [], marker="o", color="k", markersize=2.5)[0]
            lines[name] = [track, *parts, centre]
        return _Hover3DDrawing(self, ax, views, lines)


def _in_container(rect: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """A figure-fraction rect as a fraction of the container axes (inset_axes' coordinates)."""
    left, bottom, width, height = rect
    c_left, c_bottom, c_width, c_height = _AXES_RECT
    return (
        (left - c_left) / c_width,
        (bottom - c_bottom) / c_height,
        width / c_width,
        height / c_height,
    )


def _lay_out_view(sub: Axes, name: str, goal: NDArray[np.float64]) -> None:
    labels = {0: "x [m]", 1: "y [m]", 2: "altitude -z [m]"}
    h, v = VIEWS[name]
    sub.set_aspect("equal", adjustable="box")
    sub.tick_params(labelsize="x-small")
    sub.set_xlabel(labels[h], fontsize="x-small", labelpad=1)
    sub.set_ylabel(labels[v], fontsize="x-small", labelpad=1)
    sub.grid(True, linewidth=0.3)
    if v == 2:  # the views with altitude up show the ground and the goal's altitude
        sub.axhspan(-1e3, 0.0, color="#b5a27a", zorder=0)
        sub.axhline(goal[2], color="tab:green", linestyle="--", linewidth=0.8)
    sub.plot([goal[h]], [goal[v]], marker="x", color="tab:green", markersize=7)
    sub.text(
        0.02,
        0.97,
        _VIEW_TITLES[name],
        transform=sub.transAxes,
        va="top",
        fontsize="x-small",
        bbox={"facecolor": "white", "alpha": 0.7, "linewidth": 0, "pad": 1},
    )


@dataclasses.dataclass
class _Hover3DDrawing:
    scene: Hover3DScene
    ax: Axes
    views: dict[str, Any]
    lines: dict[str, list[Any]]

    def show(self, state: ArrayLike, title: str | None = None) -> None:
        s = np.asarray(state, dtype=np.float64)
        scene = self.scene
        parts = scene.airframe(s)  # checks the state's shape before the track takes it
        position = plot_position(s)
        scene.track.add(position)
        track = scene.track.points
        half = (scene.width / 2, scene.height / 2)
        for name, sub in self.views.items():
            ch, cv = scene.view_centre(s, name)
            # Setting the same limits again would make matplotlib recompute the ticks each
            # frame (and a shared axis takes the limits of its partner anyway).
            if sub.get_xlim() != (ch - half[0], ch + half[0]):
                sub.set_xlim(ch - half[0], ch + half[0])
            if sub.get_ylim() != (cv - half[1], cv + half[1]):
                sub.set_ylim(cv - half[1], cv + half[1])
            track_line, *part_lines, centre = self.lines[name]
            track_line.set_data(*project(track, name).T)
            for line, part in zip(part_lines, parts, strict=True):
                line.set_data(*project(part, name).T)
            centre.set_data(*project(position[None, :], name).T)
        phi, theta, psi = _euler_angles(s)
        readout = (
            f"x = {position[0]:+.2f} m, y = {position[1]:+.2f} m, altitude = {position[2]:.2f} m"
            f"\nroll = {math.degrees(phi):+.1f} deg, pitch = {math.degrees(theta):+.1f} deg, "
            f"yaw = {math.degrees(psi):+.1f} deg"
        )
        self.ax.set_title(readout if title is None else f"{title}\n{readout}", fontsize="small")


def _euler_angles(s: NDArray[np.float64]) -> tuple[float, float, float]:
    """(phi, theta, psi) [rad] of a 12-state as it holds them, of a 13-state as
    :func:`~flexhdp.envs.attitude.quaternion_to_euler` reads its quaternion."""
    phi, theta, psi = s[6:9] if s.shape == (12,) else quaternion_to_euler(s[6:10])
    return float(phi), float(theta), float(psi)
