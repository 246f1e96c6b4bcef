"""Rendering: Gymnasium's render API, pictures from the state alone, bad modes, RecordVideo."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from render_helpers import window_opens

from flexhdp.envs import MotorPendulumEnv, Quadrotor2DEnv
from flexhdp.envs.quadrotor2d import hover_scene
from flexhdp.envs.rendering import RENDER_MODES, SceneRenderer

QUAD_ID = "flexhdp/Quadrotor2D-v0"
PEND_ID = "flexhdp/MotorPendulum-v0"
HOVER = [0.0, -9.0, 0.0, 0.0, 0.0, 0.0]


def _frame(env: gym.Env, state) -> np.ndarray:
    env.reset(options={"state": state})
    return env.render()


@pytest.mark.parametrize(
    ("env_id", "shape", "fps"), [(QUAD_ID, (450, 600, 3), 50.0), (PEND_ID, (400, 400, 3), 1 / 0.03)]
)
def test_rgb_array_is_an_hxwx3_uint8_frame_at_the_control_rate(env_id, shape, fps) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    assert env.metadata["render_modes"] == list(RENDER_MODES)
    assert env.metadata["render_fps"] == pytest.approx(fps)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == shape and frame.dtype == np.uint8
    assert frame.min() < 100 < 250 <= frame.max()  # dark lines on a light background
    env.close()
    env.close()  # closing twice is allowed


def test_render_fps_follows_the_plant_step() -> None:
    assert Quadrotor2DEnv(dt=0.01).metadata["render_fps"] == pytest.approx(100.0)
    assert MotorPendulumEnv(dt=0.05).metadata["render_fps"] == pytest.approx(20.0)
    assert Quadrotor2DEnv.metadata["render_fps"] == 50  # the class's own stays the default


def test_the_quadrotor_picture_is_the_state_and_only_the_state() -> None:
    env = Quadrotor2DEnv(render_mode="rgb_array")
    level = _frame(env, HOVER)
    pitched = _frame(env, [0.0, -9.0, 0.0, 0.0, 0.3, 0.0])
    far = _frame(env, [7.0, -20.0, 1.0, 1.0, -1.0, 0.0])  # another window of the view
    # Speeds are not drawn, and redrawing an earlier state after others gives the same pixels.
    again = _frame(env, [0.0, -9.0, 3.0, -2.0, 0.0, 0.0])
    assert not np.array_equal(level, pitched) and not np.array_equal(level, far)
    np.testing.assert_array_equal(level, again)
    np.testing.assert_array_equal(level, _frame(Quadrotor2DEnv(render_mode="rgb_array"), HOVER))
    # After close() the next render() opens a fresh figure, drawing the same picture.
    env.close()
    np.testing.assert_array_equal(pitched, _frame(env, [0.0, -9.0, 0.0, 0.0, 0.3, 0.0]))


def test_the_airframe_is_drawn_at_its_pitch_altitude_up() -> None:
    arm, front_mast, front_disk, _, rear_disk = hover_scene().airframe([1.0, -9.0, 0, 0, 0.2, 0])
    (rear, front) = arm
    assert front[0] > rear[0] and front[1] > rear[1]  # nose-up: the front rotor is higher
    assert np.mean(arm[:, 1]) == pytest.approx(9.0) and np.mean(arm[:, 0]) == pytest.approx(1.0)
    assert np.hypot(*(front - rear)) == pytest.approx(0.30)  # the AR.Drone's arm, to scale
    assert front_disk[:, 1].mean() > rear_disk[:, 1].mean() and front_mast[1, 1] > front_mast[0, 1]
    scene = hover_scene()
    assert scene.view(0.3, -9.2) == (0.0, 10.0)  # near the goal: the goal's window
    assert scene.view(3.0, -9.0) == (4.0, 10.0)  # one window to the right


def test_the_pendulum_picture_follows_its_angle() -> None:
    env = MotorPendulumEnv(render_mode="rgb_array")
    down = _frame(env, [math.pi, 0.0])
    assert not np.array_equal(down, _frame(env, [0.5, 0.0]))
    np.testing.assert_array_equal(down, _frame(env, [-math.pi, 0.0]))  # the same angle, wrapped
    x, y = env.unwrapped._scene.weight_position([math.pi / 2, 0.0])
    assert x == pytest.approx(-0.042) and y == pytest.approx(0.0, abs=1e-12)  # counter-clockwise


def test_render_without_a_mode_warns_and_returns_none() -> None:
    env = Quadrotor2DEnv()
    env.reset()
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert env.render() is None


def test_render_before_reset_needs_a_reset() -> None:
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        MotorPendulumEnv(render_mode="rgb_array").render()


@pytest.mark.parametrize("env_cls", [Quadrotor2DEnv, MotorPendulumEnv])
@pytest.mark.parametrize("mode", ["rgb", "RGB_ARRAY", 1, ["human"]])
def test_a_bad_render_mode_names_the_value_and_the_valid_ones(env_cls, mode) -> None:
    with pytest.raises(ValueError, match="'render_mode' parameter of") as info:
        env_cls(render_mode=mode)
    assert "None or one of 'human', 'rgb_array'" in str(info.value)
    assert f"Got {mode!r} instead" in str(info.value)


@pytest.mark.skipif(window_opens(), reason="a window can be opened here")
def test_human_mode_without_a_window_fails_clearly_at_once() -> None:
    with pytest.raises(RuntimeError, match="needs a display") as info:
        Quadrotor2DEnv(render_mode="human")
    assert "render_mode='rgb_array'" in str(info.value)
    with pytest.raises(RuntimeError, match="MotorPendulumEnv"):
        gym.make(PEND_ID, render_mode="human")


@pytest.mark.skipif(not window_opens(), reason="no window can be opened here (no display)")
def test_human_mode_draws_in_a_window() -> None:
    env = MotorPendulumEnv(render_mode="human", max_episode_steps=3)
    env.reset()
    env.step(np.array([1.0]))
    assert env.render() is None
    env.close()


def test_the_renderer_reuses_one_figure() -> None:
    renderer = SceneRenderer(hover_scene(), "rgb_array", 50.0, "test")
    fig = renderer._fig
    for theta in (0.0, 0.1, 0.2):
        renderer.render([0.0, -9.0, 0.0, 0.0, theta, 0.0])
    assert renderer._fig is fig and len(fig.axes) == 1
    assert len(fig.axes[0].lines) == 8  # goal line, goal cross, 5 airframe lines, centre
    renderer.close()


def test_record_video_writes_an_mp4(tmp_path) -> None:
    pytest.importorskip("moviepy", reason="RecordVideo needs moviepy: the [render] extra")
    env = gym.make(QUAD_ID, render_mode="rgb_array", max_episode_steps=25)
    folder = tmp_path / "videos"
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda _: True)
    env.reset(seed=0)
    truncated = terminated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(np.array([0.2, 0.05]))
    env.close()
    (video,) = folder.glob("*.mp4")
    assert video.stat().st_size > 5_000
    assert b"ftyp" in video.read_bytes()[:16]  # an MP4 container
