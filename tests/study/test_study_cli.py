"""The flexhdp command line, end to end on a tiny study; bad input; exit codes."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from study_helpers import TINY

from flexhdp import results
from flexhdp.cli import main
from flexhdp.report import format_return

SETS = [x for item in TINY if not item.startswith("episodes=") for x in ("--set", item)]
FIGURES = [
    "learning_curves",
    "learning_curves_references",
    "greedy_curves_references",
    "memory_sizes",
] + [
    f"{kind}_{agent}"
    for kind in ("learning_curve", "motion", "time_histories")
    for agent in ("paper-sfa", "paper-ffa")
]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A tiny `flexhdp reproduce`: 2 trials x 6 episodes of both paper agents."""
    out = tmp_path_factory.mktemp("reproduce") / "out"
    argv = ["reproduce", "--trials", "2", "--episodes", "6", "--jobs", "1", "--out", str(out)]
    code = main([*argv, "--quiet", "--threshold", "-30000", *SETS])
    return out, argv, code


def _row(report: str, agent: str) -> list[str]:
    headline = report.split("## Headline numbers", 1)[1].split("\n## ", 1)[0]
    (line,) = [ln for ln in headline.splitlines() if ln.startswith(f"| {agent} |")]
    return [cell.strip() for cell in line.strip("|").split("|")]


def test_reproduce_writes_every_file_and_figure(study):
    out, _, code = study
    assert code == 0
    for name in (
        "config.toml",
        "curves.csv",
        "manifest.json",
        "trajectories.npz",
        "bounds.json",
        "report.md",
        "summary.json",
        "flight_stats.csv",
    ):
        assert (out / name).is_file(), name
    for stem in FIGURES:
        for ext in ("png", "pdf"):
            path = out / "figures" / f"{stem}.{ext}"
            assert path.is_file() and path.stat().st_size > 1000, path
    assert (out / "figures" / "learning_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "figures" / "learning_curves.pdf").read_bytes()[:5] == b"%PDF-"
    for agent in ("paper-sfa", "paper-ffa"):  # each agent's flight, animated
        assert (out / "figures" / f"flight_{agent}.gif").read_bytes()[:6] == b"GIF89a"
    report = (out / "report.md").read_text()
    for link in re.findall(r"\]\((figures/[^)]+)\)", report):
        assert (out / link).is_file(), link
    manifest = results.read_json(out / "manifest.json")
    assert manifest["status"] == "complete" and manifest["counts"]["succeeded"] == 4
    assert manifest["environment"]["packages"]["numpy"] == np.__version__
    assert len(manifest["flights"]) == 2


def test_report_numbers_equal_those_recomputed_from_curves(study):
    out, _, _ = study
    report = (out / "report.md").read_text()
    curves = results.read_curves(out / "curves.csv")
    for agent in ("paper-sfa", "paper-ffa"):
        r = curves.matrix(agent)
        assert r.shape == (2, 6)
        final, last = r[:, -1], r[:, -6:].mean(axis=1)
        lo, hi = np.percentile(final, [32, 68])
        llo, lhi = np.percentile(last, [32, 68])
        median_curve = np.median(r, axis=0)
        reached = np.flatnonzero(median_curve >= -30000)
        first = str(reached[0] + 1) if reached.size else "never"
        row = _row(report, agent)
        assert row[1] == "2 (0)"
        assert (
            row[2]
            == f"{format_return(np.median(final))} [{format_return(lo)}, {format_return(hi)}]"
        )
        assert (
            row[3]
            == f"{format_return(np.median(last))} [{format_return(llo)}, {format_return(lhi)}]"
        )
        greedy = curves.matrix(agent, "greedy_return")[:, -1]  # measured after every episode
        glo, ghi = np.percentile(greedy, [32, 68])
        assert not np.isnan(curves.matrix(agent, "greedy_return")).any()
        assert (
            row[4]
            == f"{format_return(np.median(greedy))} [{format_return(glo)}, {format_return(ghi)}]"
        )
        assert row[5].startswith({"paper-sfa": "-800.0", "paper-ffa": "-240.0"}[agent])
        assert row[6] == first
    bounds = results.read_bounds(out / "bounds.json")
    (task,) = bounds["tasks"].values()
    assert f"| {format_return(task['do_nothing'])} |" in report
    assert format_return(task["optimal"]) in report
    assert sorted(bounds["exploration"]) == ["paper-ffa", "paper-sfa"]
    assert bounds["exploration"]["paper-sfa"]["settings"]["interval"] == 2


def test_cost_breakdown_adds_up_to_the_recorded_return(study):
    from flexhdp.report import cost_breakdown

    out, _, _ = study
    reward = next(iter(results.read_bounds(out / "bounds.json")["tasks"].values()))["reward"]
    curves = results.read_curves(out / "curves.csv")
    flights = results.read_trajectories(out / "trajectories.npz")
    assert len(flights) == 2
    for f in flights:
        recorded = curves.matrix(f.agent)[list(curves.trials(f.agent)).index(f.trial), -1]
        assert f.episode_return == recorded
        assert sum(cost_breakdown(f, reward).values()) == pytest.approx(recorded, rel=1e-9)


def test_running_the_same_command_again_runs_nothing(study, capsys):
    out, argv, _ = study
    before = (out / "curves.csv").read_bytes()
    assert main([*argv, "--threshold", "-30000", *SETS]) == 0
    assert "0 trial(s) run, 4 reused" in capsys.readouterr().err
    assert (out / "curves.csv").read_bytes() == before
    # Each run that ends adds its wall time, and the header says over how many runs.
    sessions = results.read_json(out / "manifest.json")["timings"]["sessions"]
    assert len(sessions) == 2
    wall = sum(x["wall_time_s"] for x in sessions)
    header = (out / "report.md").read_text().split("## Headline numbers", 1)[0]
    assert "over the 2 run(s) of this directory that ended (a killed run records none)" in header
    shown = f"{wall:.1f} s" if wall < 120 else f"{wall / 60:.1f} min"
    assert f"- Study wall time: {shown} over the 2 run(s)" in header


def test_plot_and_report_commands_work_from_the_files(study, capsys):
    out, _, _ = study
    (out / "figures" / "learning_curves.png").unlink()
    assert main(["plot", str(out), "--formats", "png"]) == 0
    assert (out / "figures" / "learning_curves.png").is_file()
    assert main(["report", str(out), "--threshold=-1e9"]) == 0
    assert "| 1 |" in (out / "report.md").read_text()  # the median is above -1e9 at once
    assert "paper-ffa: final-episode median" in capsys.readouterr().out


def _figures_section(report: str) -> str:
    return report.split("## Figures\n", 1)[1].split("\n## ", 1)[0]


def test_the_figures_section_lists_what_is_drawn_and_says_when_nothing_is(study, tmp_path):
    out, _, _ = study
    drawn = _figures_section((out / "report.md").read_text())
    assert "\n\n\n\n" not in drawn  # no gap where a figure was not drawn
    bare = tmp_path / "bare"
    shutil.copytree(out, bare, ignore=shutil.ignore_patterns("figures"))
    assert main(["report", str(bare), "--no-bounds"]) == 0
    section = _figures_section((bare / "report.md").read_text())
    assert section.strip() == (
        "None drawn yet: `flexhdp plot RESULTS_DIR` draws them into `figures/`."
    )


def test_report_assemble_reports_the_trials_finished_so_far(study, tmp_path, capsys):
    # A study still running, or killed: its trial files, no curves.csv or manifest yet.
    out, _, _ = study
    partial = tmp_path / "partial"
    shutil.copytree(out, partial, ignore=shutil.ignore_patterns("figures"))
    for name in ("curves.csv", "manifest.json", "report.md"):
        (partial / name).unlink()
    results.trial_path(partial, "paper-ffa", 1).unlink()
    assert main(["report", str(partial), "--no-bounds"]) == 2
    err = capsys.readouterr().err
    assert "curves.csv is missing" in err and "`flexhdp report --assemble`" in err
    assert main(["report", str(tmp_path / "nowhere"), "--assemble"]) == 2
    assert "config.toml is missing" in capsys.readouterr().err
    assert main(["report", str(partial), "--no-bounds", "--assemble"]) == 0
    report = (partial / "report.md").read_text()
    header = report.split("## Headline numbers", 1)[0]
    assert "**Incomplete:** 3 of 4 trials finished; still to run: paper-ffa 1." in header
    assert "no run of this directory has ended yet" in header and "? backend" not in header
    assert _row(report, "paper-ffa")[1] == "1 (0)"  # trials (failed)
    curves = results.read_curves(partial / "curves.csv")
    assert curves.trials("paper-ffa").tolist() == [0]
    assert results.read_json(partial / "manifest.json")["missing"] == ["paper-ffa/1"]
    assert "Incomplete" not in (out / "report.md").read_text()


def test_the_report_gives_the_first_episode_at_every_threshold(study):
    out, _, _ = study
    curves = results.read_curves(out / "curves.csv")
    median = np.median(curves.matrix("paper-sfa", "return"), axis=0)
    # Two thresholds the tiny study's median curve reaches at different episodes, and one it
    # never reaches.
    low, high = float(np.min(median)) - 1.0, float(np.max(median))
    first_high = int(np.flatnonzero(median >= high)[0]) + 1
    argv = ["report", str(out), "--no-bounds"]
    assert main([*argv, "--threshold", str(low), "--threshold", str(high), "--threshold=1"]) == 0
    headline = (out / "report.md").read_text().split("## Headline numbers", 1)[1]
    assert f"First episode with median >= {low:g} " in headline
    assert f"First episode with median >= {high:g} " in headline
    row = _row((out / "report.md").read_text(), "paper-sfa")
    header = next(ln for ln in headline.splitlines() if ln.startswith("| Agent |"))
    cells = [c.strip() for c in header.strip("|").split("|")]
    firsts = [row[i] for i, c in enumerate(cells) if c.startswith("First episode")]
    assert firsts == ["1", str(first_high), "never"]
    summary = results.read_json(out / "summary.json")
    assert summary["thresholds"] == [low, high, 1.0]
    sfa = next(a for a in summary["agents"] if a["agent"] == "paper-sfa")
    assert sfa["first_episodes"] == [1, first_high, None]
    # Without --threshold: -1000 and -300.
    assert main(argv) == 0
    assert results.read_json(out / "summary.json")["thresholds"] == [-1000.0, -300.0]


def _snapshot(root):
    return {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["experiment", "paper-fa"], "Did you mean"),
        (["experiment", "paper-ffa", "--set", "agent.alpha_actr=0.1"], "alpha_actor"),
        (
            ["experiment", "paper-ffa", "--set", "agent.actor.k=1.5"],
            "'k' parameter of [agent.actor]",
        ),
        (["experiment", "paper-ffa", "--set", "agent.actor.k"], "key=value"),
        (["train", "no-such-preset"], "preset name"),
        (["plot", "."], "not a results directory"),
        (["report", "."], "not a results directory"),
    ],
)
def test_bad_input_exits_2_with_a_clear_message_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    reads_results = argv[0] in ("plot", "report")
    argv = [argv[0], str(tmp_path)] if reads_results else [*argv, "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error:" in err and message in err
    assert not out.exists()


def test_a_results_directory_of_another_study_is_refused(study, capsys):
    out, argv, _ = study
    before = _snapshot(out)
    assert main([*argv, "--quiet", *SETS, "--set", "agent.alpha_critic=0.5"]) == 2
    assert "different configuration" in capsys.readouterr().err
    assert _snapshot(out) == before


@pytest.mark.parametrize("argv", [["reproduce", "--trials", "0"], ["reproduce", "--jobs", "x"]])
def test_bad_option_values_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_a_failed_trial_sets_exit_code_1_and_the_others_finish(tmp_path, monkeypatch, capsys):
    import flexhdp.training

    real = flexhdp.training.run_trial

    def flaky(config, seed, *, record_episodes=None):
        if seed.spawn_key[-1] == 0:
            raise FloatingPointError("diverged")
        return real(config, seed, record_episodes=record_episodes)

    monkeypatch.setattr(flexhdp.training, "run_trial", flaky)
    argv = ["experiment", "paper-sfa", "--trials", "2", "--episodes", "3", "--jobs", "1"]
    assert main([*argv, "--out", str(tmp_path), "--quiet", *SETS]) == 1
    err = capsys.readouterr().err
    assert "1 trial(s) failed" in err and "FloatingPointError: diverged" in err
    assert results.read_curves(tmp_path / "curves.csv").trials("paper-sfa").tolist() == [1]
    assert "## Failed trials" in (tmp_path / "report.md").read_text()


def test_train_prints_the_per_episode_returns(tmp_path, capsys):
    argv = ["train", "paper-ffa", "--episodes", "3", "--out", str(tmp_path), "--quiet", *SETS]
    assert main(argv) == 0
    lines = [ln.split() for ln in capsys.readouterr().out.splitlines() if ln[:7].strip().isdigit()]
    curves = results.read_curves(tmp_path / "curves.csv")
    assert [int(ln[0]) for ln in lines] == [1, 2, 3]
    np.testing.assert_allclose(
        [float(ln[1]) for ln in lines], curves.matrix("paper-ffa")[0], atol=0.051
    )


@pytest.mark.parametrize("command", ["reproduce", "experiment", "train", "plot", "report"])
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    assert f"usage: flexhdp {command}" in capsys.readouterr().out


def test_python_dash_m_flexhdp_works():
    done = subprocess.run(
        [sys.executable, "-m", "flexhdp", "--help"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0
    for command in ("reproduce", "experiment", "train", "plot", "report"):
        assert command in done.stdout


def test_a_study_whose_trials_all_fail_still_gets_a_report(tmp_path, monkeypatch, capsys):
    import flexhdp.training

    def broken(config, seed, *, record_episodes=None):
        raise ValueError("no plant today")

    monkeypatch.setattr(flexhdp.training, "run_trial", broken)
    argv = ["experiment", "paper-sfa", "--trials", "2", "--episodes", "3", "--jobs", "1"]
    assert main([*argv, "--out", str(tmp_path), "--quiet"]) == 1
    assert "ValueError: no plant today" in capsys.readouterr().err
    report = (tmp_path / "report.md").read_text()
    assert "| paper-sfa | 0 (2) |" in report and "no plant today" in report


def test_scheduler_option_runs_the_study_on_dask_with_the_same_results(tmp_path, dask_scheduler):
    argv = ["experiment", "paper-ffa", "--trials", "2", "--episodes", "3", "--no-report"]
    argv += ["--quiet", *SETS]
    assert main([*argv, "--jobs", "1", "--out", str(tmp_path / "local")]) == 0
    out = tmp_path / "dask"
    assert main([*argv, "--scheduler", dask_scheduler, "--out", str(out)]) == 0
    local = results.read_curves(tmp_path / "local" / "curves.csv")
    remote = results.read_curves(out / "curves.csv")
    np.testing.assert_array_equal(local.matrix("paper-ffa"), remote.matrix("paper-ffa"))
    assert results.read_json(out / "manifest.json")["timings"]["sessions"][-1]["backend"] == "dask"


def test_reproduce_takes_a_tuned_preset_and_keeps_the_paper_comparison(tmp_path):
    import tomli_w

    from flexhdp.config import apply_overrides, config_to_dict, load_config
    from flexhdp.paper import paper_final_median

    tuned = apply_overrides(load_config("paper-ffa"), ["name='paper-ffa-tuned'"])
    path = tmp_path / "best.toml"
    path.write_bytes(tomli_w.dumps(config_to_dict(tuned)).encode())
    out = tmp_path / "out"
    argv = ["reproduce", "--ffa", str(path), "--trials", "1", "--episodes", "3", "--jobs", "1"]
    code = main([*argv, "--out", str(out), "--quiet", "--threshold", "-30000", *SETS])
    assert code == 0
    report = (out / "report.md").read_text()
    assert _row(report, "paper-ffa-tuned")[5].startswith(format_return(-240.0))
    assert _row(report, "paper-sfa")[5].startswith(format_return(-800.0))
    assert paper_final_median("paper-ffa-tuned") == -240.0
    assert paper_final_median("paper-ffab") is None
    assert paper_final_median("pendulum") is None


def test_flights_that_end_early_are_counted_against_the_episode_length(study, tmp_path):
    """An episode that leaves the bounds at its last transition has one step more than the
    episode length (the out-of-bounds step is learned from too); it does not make the flights
    of full length count as ended early."""
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(study[0], out)
    header = "agent,trial,episode,return,steps,max_abs_theta,final_theta\n"
    rows = []
    for agent in ("paper-sfa", "paper-ffa"):
        rows.append(f"{agent},0,1,-900.0,151,0.1,0.1\n")  # left the bounds at step 150
        rows.append(f"{agent},0,6,-300.0,150,0.1,0.1\n")  # a full episode
        rows.append(f"{agent},1,6,-5000.0,40,1.6,1.5\n")  # ended early, pitched
    (out / "flight_stats.csv").write_text(header + "".join(rows))
    assert main(["report", str(out)]) == 0
    section = (out / "report.md").read_text().split("## Flights that pitch past 80 degrees")[1]
    for agent in ("paper-sfa", "paper-ffa"):
        (line,) = [ln for ln in section.splitlines() if ln.startswith(f"| {agent} |")]
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[1:3] == ["2", "1"] and cells[-1] == "1", cells
