"""Figures: the band statistics, the NED orientation of Figures 8-9, and files from files."""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp import plotting, results
from flexhdp.results import Flight


def _flight(theta: float = 0.2) -> Flight:
    t = np.linspace(0.0, 1.0, 51)
    states = np.zeros((51, 6))
    states[:, 0] = t  # x
    states[:, 1] = -9.0 - t  # z: climbing 1 m
    states[:, 4] = theta
    actions = np.full((50, 2), [0.1, 0.0])
    names = ("x", "z", "xdot", "zdot", "theta", "thetadot")
    return Flight("paper-ffa", 4, 150, states, actions, actions, names, ("a1", "a2"), 0.02, -240.0)


def test_band_is_the_median_and_the_32nd_and_68th_percentiles():
    rng = np.random.default_rng(0)
    r = rng.normal(size=(64, 5))
    med, lo, hi = plotting.band(r)
    np.testing.assert_array_equal(med, np.median(r, axis=0))
    np.testing.assert_array_equal(lo, np.percentile(r, 32, axis=0))
    np.testing.assert_array_equal(hi, np.percentile(r, 68, axis=0))
    with pytest.raises(ValueError, match="'returns'"):
        plotting.band(np.zeros(3))


def test_motion_figure_puts_up_at_the_top_and_draws_every_third_frame():
    fig = plotting.motion_figure(_flight(), every=3)
    ax = fig.axes[0]
    assert ax.yaxis_inverted()  # NED: z down, so -10 m is drawn above -9 m
    # Each frame: arm + 2 masts + 2 rotor disks = 5 lines; plus the path and the goal line.
    assert len(ax.lines) == 5 * len(range(0, 51, 3)) + 2
    # The front rotor of a nose-up (theta > 0) frame is higher (smaller z) than the rear one.
    arm = ax.lines[0].get_xydata()
    rear, front = arm[0], arm[1]
    assert front[0] > rear[0] and front[1] < rear[1]
    alphas = [ax.lines[5 * k].get_alpha() for k in range(len(range(0, 51, 3)))]
    assert alphas == sorted(alphas) and alphas[0] < 0.5 and alphas[-1] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="'every'"):
        plotting.motion_figure(_flight(), every=0)


def test_time_histories_figure_has_every_state_and_action():
    fig = plotting.time_histories_figure(_flight())
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert len(labels) == 8 and labels[0] == "x [m]" and labels[-1] == "a2 [-]"
    assert fig.axes[1].yaxis_inverted()  # z, up is up


def test_plot_study_needs_curves(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"curves\.csv"):
        plotting.plot_study(tmp_path)


def test_figures_are_written_atomically_in_each_format(tmp_path):
    paths = plotting.save_figure(plotting.motion_figure(_flight()), tmp_path, "m", ["png", "svg"])
    assert [p.name for p in paths] == ["m.png", "m.svg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.png", "m.svg"]
    with pytest.raises(ValueError, match="'formats'"):
        plotting.save_figure(plotting.motion_figure(_flight()), tmp_path, "m", ["gif"])
    assert results.FIGURES_DIR == "figures"


def _many_agents(n: int) -> results.Curves:
    """``n`` agents of 2 trials x 3 episodes, each with a training and a greedy return."""
    agents = [f"agent-{i}" for i in range(n) for _ in range(6)]
    rng = np.random.default_rng(1)
    return results.Curves(
        {
            "agent": np.array(agents, dtype=object),
            "trial": np.tile(np.repeat([0, 1], 3), n),
            "episode": np.tile([1, 2, 3], 2 * n),
            "return": rng.normal(-500.0, 50.0, 6 * n),
            "greedy_return": rng.normal(-400.0, 50.0, 6 * n),
            "phase": np.zeros(6 * n, dtype=int),
        }
    )


@pytest.fixture
def drawn(monkeypatch) -> list:
    """The figures the curve plots draw, kept instead of saved."""
    figures: list = []
    monkeypatch.setattr(
        "flexhdp.plotting.curves.save_figure", lambda fig, *a, **k: figures.append(fig) or []
    )
    return figures


def test_each_of_fourteen_agents_is_drawn_in_its_own_colour(tmp_path, drawn):
    # The baselines study compares fourteen agents in one figure; ten colours would repeat.
    plotting.plot_greedy_against_references(_many_agents(14), tmp_path, {"do nothing": -750.0})
    (fig,) = drawn
    lines = [ln for ln in fig.axes[0].lines if ln.get_label().startswith("agent-")]
    assert len(lines) == 14
    assert len({tuple(ln.get_color()) for ln in lines}) == 14


def _two_budgets() -> results.Curves:
    """``agent-0`` of 3 episodes and ``long`` of 12, 2 trials each."""
    short = _many_agents(1)
    rng = np.random.default_rng(2)
    long = {
        "agent": np.array(["long"] * 24, dtype=object),
        "trial": np.repeat([0, 1], 12),
        "episode": np.tile(np.arange(1, 13), 2),
        "return": rng.normal(-500.0, 50.0, 24),
        "greedy_return": rng.normal(-400.0, 50.0, 24),
        "phase": np.zeros(24, dtype=int),
    }
    return results.Curves({k: np.concatenate([v, long[k]]) for k, v in short.columns.items()})


_ALL_AGENTS = {
    "plot_greedy_against_references": lambda c, d: plotting.plot_greedy_against_references(
        c, d, {"do nothing": -750.0}
    ),
    "plot_against_references": lambda c, d: plotting.plot_against_references(
        c, d, {"do nothing": -750.0}
    ),
    "plot_learning_curves": lambda c, d: plotting.plot_learning_curves(c, d, agents=None),
}


@pytest.mark.parametrize("figure", sorted(_ALL_AGENTS))
def test_a_longer_budget_gets_a_second_panel_and_the_first_shows_the_shared_one(
    tmp_path, drawn, figure
):
    # A baseline run for 4 times the paper's budget would squeeze the others into a quarter of
    # the axis; the first panel keeps to the episodes every agent has.
    _ALL_AGENTS[figure](_many_agents(2), tmp_path)
    assert len(drawn[-1].axes) == 1
    _ALL_AGENTS[figure](_two_budgets(), tmp_path)
    first, second = drawn[-1].axes
    low, high = first.get_xlim()
    assert low == 0.0 and 3.0 <= high < 3.1
    assert second.get_xlim()[1] >= 12.0
    for ax in (first, second):
        labels = {ln.get_label() for ln in ax.lines}
        assert {"agent-0", "long"} <= {label.split(" ")[0] for label in labels}
    assert first.get_legend() is None and second.get_legend() is not None


@pytest.mark.parametrize("figure", ["plot_greedy_against_references", "plot_against_references"])
def test_the_log_figures_reach_down_to_the_lowest_median(tmp_path, drawn, figure):
    # From the paper's -12000, or lower where an agent that fails lies (PPO's -13,000 would
    # otherwise be off the figure).
    curves = _many_agents(2)
    draw = getattr(plotting, figure)
    draw(curves, tmp_path, {"do nothing": -750.0})
    assert drawn[-1].axes[0].get_ylim() == (-12000.0, -375.0)
    for column in ("return", "greedy_return"):
        curves.columns[column][curves.columns["agent"] == "agent-1"] -= 20000.0
    draw(curves, tmp_path, {"do nothing": -750.0})
    low = drawn[-1].axes[0].get_ylim()[0]
    lowest = np.median(curves.matrix("agent-1", "greedy_return"), axis=0).min()
    assert low < min(lowest, np.median(curves.matrix("agent-1"), axis=0).min()) < -12000.0
