"""Rendering of the 3D quadrotor: the three views' geometry, the track, the render API, videos."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image
from render_helpers import window_opens

from flexhdp.envs import Quadrotor3DEnv
from flexhdp.envs.attitude import euler_to_quaternion
from flexhdp.envs.quadrotor3d import hover3d_scene, state_names
from flexhdp.envs.rendering import RENDER_MODES
from flexhdp.envs.rendering3d import VIEWS, Hover3DScene, body_to_earth, project
from flexhdp.plotting import plot_animation
from flexhdp.results import Flight

ENV_ID = "flexhdp/Quadrotor3D-v0"
ARM = 0.15  # the AR.Drone's centre-to-rotor distance [m]


def _state(position=(0.0, 0.0, -9.0), euler=(0.0, 0.0, 0.0)) -> np.ndarray:
    s = np.zeros(12)
    s[0:3], s[6:9] = position, euler
    return s


def _quaternion_state(s: np.ndarray) -> np.ndarray:
    return np.concatenate([s[:6], euler_to_quaternion(s[6:9]), s[9:]])


def _frame(env: gym.Env, state) -> np.ndarray:
    env.reset(options={"state": state})
    return env.render()


def _rear_view(frame: np.ndarray) -> np.ndarray:
    """The pixels of the rear view's panel (its rect: 0.092, 0.084, 0.35, 0.35 of 600 x 450)."""
    return frame[int(450 * (1 - 0.434)) : int(450 * (1 - 0.084)), int(600 * 0.092) : 270]


def _rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body to NED earth, 3-2-1: Rz(psi) Ry(theta) Rx(phi), recomputed here from its factors."""
    c, s = np.cos, np.sin
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    return rz @ ry @ rx


# -- geometry -------------------------------------------------------------------------------------
def test_the_attitude_matrix_is_the_3_2_1_rotation_for_both_state_forms() -> None:
    euler = (0.3, -0.2, 1.1)
    s = _state((1.0, 2.0, -9.0), euler)
    np.testing.assert_allclose(body_to_earth(s), _rotation(*euler), atol=1e-12)
    np.testing.assert_allclose(body_to_earth(_quaternion_state(s)), _rotation(*euler), atol=1e-12)
    q_unnormalised = _quaternion_state(s)
    q_unnormalised[6:10] *= 3.0
    np.testing.assert_allclose(body_to_earth(q_unnormalised), _rotation(*euler), atol=1e-12)


def test_the_arms_end_where_the_rotation_puts_them_in_each_view() -> None:
    euler = (0.4, 0.25, -0.7)
    s = _state((0.5, -0.3, -9.5), euler)
    rear_front, left_right, *_ = hover3d_scene().airframe(s)
    hubs = ARM * np.array([[-1.0, 0, 0], [1.0, 0, 0], [0, -1.0, 0], [0, 1.0, 0]])
    ned = s[:3] + hubs @ _rotation(*euler).T
    expected = np.column_stack((ned[:, 0], ned[:, 1], -ned[:, 2]))  # (x, y, altitude)
    ends = np.vstack((rear_front, left_right))
    np.testing.assert_allclose(ends, expected, atol=1e-12)
    for view, (h, v) in VIEWS.items():
        np.testing.assert_allclose(project(ends, view), expected[:, [h, v]], atol=1e-12)


def test_roll_pitch_and_yaw_move_the_rotors_the_right_way() -> None:
    scene = hover3d_scene()
    # Roll right (phi > 0, NED): the right rotor dips, on the right of the rear view.
    _, (left, right), *_ = scene.airframe(_state(euler=(0.3, 0.0, 0.0)))
    np.testing.assert_allclose(
        project(right[None], "rear")[0], [ARM * math.cos(0.3), 9.0 - ARM * math.sin(0.3)]
    )
    assert left[2] > 9.0 > right[2]
    # Nose up (theta > 0): the front rotor rises, on the right of the side view (north right).
    (rear, front), *_ = scene.airframe(_state(euler=(0.0, 0.2, 0.0)))
    assert project(front[None], "side")[0, 1] > 9.0 > project(rear[None], "side")[0, 1]
    # Yaw east (psi > 0): the nose turns right in the top view (east right, north up).
    (_, front), *_ = scene.airframe(_state(euler=(0.0, 0.0, 0.5)))
    np.testing.assert_allclose(
        project(front[None], "top")[0], [ARM * math.sin(0.5), ARM * math.cos(0.5)], atol=1e-12
    )
    # Level: the masts stand up, and each rotor disk is a circle of the rotor radius.
    parts = scene.airframe(_state())
    mast, disk = parts[2], parts[3]
    assert mast[1, 2] > mast[0, 2]
    np.testing.assert_allclose(np.linalg.norm(disk[:, :2] - [ARM, 0.0], axis=1), 0.10)


def test_the_views_move_in_whole_windows() -> None:
    scene = Hover3DScene()
    assert scene.view_centre(_state((0.3, -0.4, -9.2)), "rear") == (0.0, 10.0)
    assert scene.view_centre(_state((0.3, -0.4, -9.2)), "top") == (0.0, 0.0)
    assert scene.view_centre(_state((3.0, 2.5, -9.0)), "top") == (4.0, 3.0)  # (y, x) windows
    assert scene.view_centre(_state((3.0, 2.5, -9.0)), "side") == (4.0, 10.0)


def test_geometry_rejects_what_is_not_a_3d_state_or_a_view() -> None:
    with pytest.raises(ValueError, match=r"'state' parameter of body_to_earth.*Got shape \(6,\)"):
        body_to_earth(np.zeros(6))
    with pytest.raises(ValueError, match="quaternion of non-zero norm"):
        body_to_earth(np.zeros(13))
    with pytest.raises(ValueError, match="'view' parameter of project must be one of 'top'"):
        project(np.zeros((1, 3)), "front")


# -- render() -------------------------------------------------------------------------------------
@pytest.mark.parametrize("attitude", ["euler", "quaternion"])
def test_rgb_array_is_a_450x600x3_uint8_frame_at_the_control_rate(attitude) -> None:
    env = gym.make(ENV_ID, attitude=attitude, render_mode="rgb_array")
    assert env.metadata["render_modes"] == list(RENDER_MODES)
    assert env.metadata["render_fps"] == pytest.approx(50.0)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (450, 600, 3)
    assert frame.dtype == np.uint8
    assert frame.min() < 100 < 250 <= frame.max()  # dark lines on a light background
    env.close()
    env.close()  # closing twice is allowed
    assert Quadrotor3DEnv(dt=0.01).metadata["render_fps"] == pytest.approx(100.0)


def test_the_picture_follows_the_attitude_and_both_state_forms_agree() -> None:
    env = Quadrotor3DEnv(render_mode="rgb_array")
    level = _frame(env, _state())
    rolled = _frame(env, _state(euler=(0.4, 0.0, 0.0)))
    assert not np.array_equal(_rear_view(level), _rear_view(rolled))
    np.testing.assert_array_equal(level, _frame(env, _state()))  # a new episode: the same
    quaternion_env = Quadrotor3DEnv(attitude="quaternion", render_mode="rgb_array")
    s = _state((0.2, -0.1, -9.3), (0.1, -0.05, 0.3))
    np.testing.assert_array_equal(_frame(env, s), _frame(quaternion_env, _quaternion_state(s)))


def test_the_track_grows_with_the_flight_and_restarts_with_each_episode() -> None:
    env = Quadrotor3DEnv(render_mode="rgb_array", max_episode_steps=40)
    start = _frame(env, _state())
    assert np.array_equal(start, env.render())  # drawing a state again adds no track
    for _ in range(30):
        env.step(np.array([0.3, 0.05, -0.05, 0.0]))
        env.render()
    after_flight = env.unwrapped._track.points
    # One position per frame drawn, a repeated one (a step that did not move) kept once.
    assert 20 < len(after_flight) <= 31 and after_flight[-1, 2] > after_flight[0, 2]  # climbed
    # Back at the start state within the episode, the track from the flight is still drawn;
    # after reset it is gone and the picture is the first one again.
    env.unwrapped._state = _state()
    assert not np.array_equal(start, env.render())
    np.testing.assert_array_equal(start, _frame(env, _state()))
    assert env.unwrapped._track.points.shape == (1, 3)
    env.close()


def test_render_without_a_mode_warns_and_returns_none() -> None:
    env = Quadrotor3DEnv()
    env.reset()
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert env.render() is None


def test_render_before_reset_needs_a_reset() -> None:
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        Quadrotor3DEnv(render_mode="rgb_array").render()


@pytest.mark.parametrize("mode", ["rgb", "RGB_ARRAY", 1, ["human"]])
def test_a_bad_render_mode_names_the_value_and_the_valid_ones(mode) -> None:
    with pytest.raises(ValueError, match="'render_mode' parameter of Quadrotor3DEnv") as info:
        Quadrotor3DEnv(render_mode=mode)
    assert "None or one of 'human', 'rgb_array'" in str(info.value)
    assert f"Got {mode!r} instead" in str(info.value)


@pytest.mark.skipif(window_opens(), reason="a window can be opened here")
def test_human_mode_without_a_window_fails_clearly_at_once() -> None:
    with pytest.raises(RuntimeError, match="needs a display") as info:
        Quadrotor3DEnv(render_mode="human")
    assert "Quadrotor3DEnv" in str(info.value) and "render_mode='rgb_array'" in str(info.value)


@pytest.mark.skipif(not window_opens(), reason="no window can be opened here (no display)")
def test_human_mode_draws_in_a_window() -> None:
    env = Quadrotor3DEnv(render_mode="human", max_episode_steps=3)
    env.reset()
    env.step(np.zeros(4))
    assert env.render() is None
    env.close()


@pytest.mark.parametrize("attitude", ["euler", "quaternion"])
def test_check_env_stays_clean_when_rendering(checker_warnings, attitude) -> None:
    def make() -> gym.Env:
        return gym.make(ENV_ID, attitude=attitude, render_mode="rgb_array").unwrapped

    assert checker_warnings(make) == []


def test_record_video_writes_an_mp4(tmp_path) -> None:
    pytest.importorskip("moviepy", reason="RecordVideo needs moviepy: the [render] extra")
    env = gym.make(ENV_ID, render_mode="rgb_array", max_episode_steps=25)
    folder = tmp_path / "videos"
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda _: True)
    env.reset(seed=0)
    truncated = terminated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(np.array([0.2, 0.05, -0.05, 0.0]))
    env.close()
    (video,) = folder.glob("*.mp4")
    assert video.stat().st_size > 5_000
    assert b"ftyp" in video.read_bytes()[:16]  # an MP4 container


# -- the flight's GIF -----------------------------------------------------------------------------
@pytest.mark.parametrize("attitude", ["euler", "quaternion"])
def test_plot_animation_draws_a_3d_flight(tmp_path, attitude) -> None:
    env = Quadrotor3DEnv(attitude=attitude)
    states = [env.reset()[0]]
    actions = np.tile([0.2, 0.05, -0.05, 0.01], (12, 1))
    episode_return = 0.0
    for a in actions:
        s, r, *_ = env.step(a)
        states.append(s)
        episode_return += r
    flight = Flight(
        agent="test-3d",
        trial=0,
        episode=1,
        states=np.array(states),
        actions=actions,
        policy_actions=actions,
        state_names=state_names(attitude),
        action_names=env.action_names,
        dt=env.dt,
        episode_return=episode_return,
    )
    (gif,) = plot_animation(flight, tmp_path, every=3)
    assert gif == tmp_path / "flight_test-3d.gif"
    assert gif.read_bytes()[:6] == b"GIF89a"
    with Image.open(gif) as im:
        assert im.size == (480, 360)
        assert im.n_frames == 5  # states 0, 3, 6, 9 and the last, 12
