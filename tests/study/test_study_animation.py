"""The flights' GIFs: which states they draw, the files `flexhdp plot` writes, the report's link."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from PIL import Image
from study_helpers import TINY

from flexhdp import plotting, results
from flexhdp.cli import main
from flexhdp.config import apply_overrides, load_config
from flexhdp.experiment import run_study
from flexhdp.report import write_report
from flexhdp.results import Flight

GIF = "flight_paper-sfa.gif"


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 1-trial, 2-episode study of paper-sfa (no figures, no report)."""
    out = tmp_path_factory.mktemp("animated") / "out"
    config = apply_overrides(load_config("paper-sfa"), [*TINY, "episodes=2"])
    run_study({"paper-sfa": config}, out, trials=1, root_seed=5, n_jobs=1, progress=False)
    return out


@pytest.fixture
def study(finished, tmp_path):
    out = tmp_path / "study"
    shutil.copytree(finished, out)
    return out


def test_frames_are_subsampled_to_play_in_real_time():
    idx, fps = plotting.animation_frames(151, 0.02)  # the quadrotor's 3-s episode
    np.testing.assert_array_equal(idx, [*range(0, 150, 4), 150])
    assert fps == pytest.approx(12.5)
    idx, fps = plotting.animation_frames(101, 0.03)  # the pendulum's
    assert idx[1] == 3 and idx[-1] == 100 and fps == pytest.approx(1 / 0.09)
    idx, fps = plotting.animation_frames(5, 0.02, every=1)
    np.testing.assert_array_equal(idx, range(5))
    assert fps == pytest.approx(50.0)
    np.testing.assert_array_equal(plotting.animation_frames(1, 0.02)[0], [0])
    with pytest.raises(ValueError, match="'every' parameter of animation_frames"):
        plotting.animation_frames(151, 0.02, every=0)
    with pytest.raises(ValueError, match="'dt' parameter of animation_frames"):
        plotting.animation_frames(151, 0.0)


def test_plot_writes_each_flights_gif_and_the_report_shows_it(study):
    (flight,) = results.read_trajectories(study / results.TRAJECTORIES)
    paths = plotting.plot_study(study, formats=("png",))
    gif = study / results.FIGURES_DIR / GIF
    assert gif in paths
    assert gif.read_bytes()[:6] == b"GIF89a"
    assert 10_000 < gif.stat().st_size < 500_000
    indices, _ = plotting.animation_frames(flight.states.shape[0], flight.dt)
    with Image.open(gif) as im:
        assert im.size == (480, 360)
        assert im.n_frames == len(indices)
        assert im.info["duration"] == 80  # every 4th state of 50 Hz: 12.5 frames per second
    # The motion and time-history figures are drawn as before, next to it.
    assert (study / results.FIGURES_DIR / "motion_paper-sfa.png").is_file()
    report = write_report(study, bounds=False).read_text()
    assert f"](figures/{GIF})" in report
    assert f"paper-sfa, trial {flight.trial}, episode {flight.episode}: the same flight" in report


def test_no_gif_without_a_flight_or_when_asked_for_none(study, capsys):
    assert main(["plot", str(study), "--formats", "png", "--no-animations"]) == 0
    assert not (study / results.FIGURES_DIR / GIF).exists()
    assert "motion_paper-sfa.png" in capsys.readouterr().out
    # A study that stored no flight gets no animation and no error; the report has no link.
    (study / results.TRAJECTORIES).unlink()
    paths = plotting.plot_study(study, formats=("png",))
    assert not [p for p in paths if p.suffix == ".gif"]
    assert ".gif" not in write_report(study, bounds=False).read_text()
    with pytest.raises(TypeError, match="'animations' parameter of plot_study"):
        plotting.plot_study(study, animations="no")


def _flight(state_names, states, dt):
    n_a = 1
    actions = np.zeros((states.shape[0] - 1, n_a))
    return Flight("agent", 0, 40, states, actions, actions, state_names, ("u",), dt, -800.0)


def test_a_pendulum_flight_is_animated_and_an_unknown_plant_is_skipped(tmp_path):
    theta = np.linspace(np.pi, 0.0, 101)
    pend = _flight(("theta", "thetadot"), np.column_stack([theta, np.zeros(101)]), 0.03)
    (gif,) = plotting.plot_animation(pend, tmp_path)
    assert gif.name == "flight_agent.gif"
    with Image.open(gif) as im:
        assert im.size == (320, 320) and im.n_frames == 35
    other = _flight(("q", "qdot"), np.zeros((11, 2)), 0.1)
    assert plotting.flight_scene(other) is None
    assert plotting.plot_animation(other, tmp_path / "other") == []
    assert not (tmp_path / "other").exists()
