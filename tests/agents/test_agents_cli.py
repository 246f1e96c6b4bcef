"""The command line of saved agents: train --save / --from, experiment --save-agents, fly."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from flexhdp import results
from flexhdp.agents import AgentFileError, load_trial
from flexhdp.agents.file import read_agent_file, write_agent_file
from flexhdp.cli import main
from flexhdp.errors import EXIT_FILES, EXIT_INPUT

AGENTS = Path(__file__).resolve().parents[2] / "docs" / "results" / "agents"
TINY = ["--episodes", "3", "--quiet"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> tuple[Path, Path]:
    """``flexhdp train flexhdp-ffa --episodes 3 --save``: its results directory and --save file."""
    out = tmp_path_factory.mktemp("train")
    saved = out / "mine.npz"
    assert main(["train", "flexhdp-ffa", *TINY, "--out", str(out / "r"), "--save", str(saved)]) == 0
    return out / "r", saved


def test_train_keeps_the_final_agent_and_save_copies_it(trained, capsys) -> None:
    out, saved = trained
    kept = out / "agents" / "flexhdp-ffa" / "trial-0000.npz"
    assert kept.read_bytes() == saved.read_bytes()
    state, _ = load_trial(saved)
    record = results.read_trial(results.trial_path(out, "flexhdp-ffa", 0))
    # the agent kept is the trial's: its memories have the sizes the trial recorded last
    assert state.episodes_done == 3
    assert len(state.agent.critic) == record.result.memory_sizes["critic"][-1]
    state.close()


def test_train_from_continues_and_a_contradicting_config_names_the_keys(
    trained, tmp_path, capsys, monkeypatch
) -> None:
    _, saved = trained
    more = tmp_path / "more.npz"
    assert main(["train", "--from", str(saved), "--episodes", "2", "--save", str(more)]) == 0
    out = capsys.readouterr().out
    assert "\n      4 " in out and "\n      5 " in out  # the episodes go on from 4
    state, _ = load_trial(more)
    assert state.episodes_done == 5
    state.close()
    # the same continuation from Python gives the same agent, bit for bit
    code = main(["train", "--from", str(saved), "--episodes", "2", "--save", str(tmp_path / "b")])
    assert code == 0
    a, b = read_agent_file(more)[1], read_agent_file(tmp_path / "b")[1]
    assert all(np.array_equal(a[k], b[k]) for k in a)
    sets = ["--set", "agent.alpha_actor=0.2", "--set", "curriculum.exploration_interval=3"]
    code = main(["train", "flexhdp-ffa", "--from", str(saved), *sets])
    assert code == EXIT_INPUT
    err = capsys.readouterr().err
    assert "agent.alpha_actor: saved 0.6, given 0.2" in err
    assert "curriculum.exploration_interval: saved 2, given 3" in err
    # the run's sizes may differ: not a contradiction; without --save the agent goes to
    # results/train-<name>/agents/<name>/continued-NNNN.npz under the working directory
    monkeypatch.chdir(tmp_path)
    code = main(["train", "--from", str(saved), "--set", "trials=3", "--episodes", "1"])
    assert code == 0
    assert (tmp_path / "results/train-flexhdp-ffa/agents/flexhdp-ffa/continued-0004.npz").is_file()


def test_damaged_truncated_foreign_and_newer_files_exit_3_with_the_path(
    trained, tmp_path, capsys
) -> None:
    _, saved = trained
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(saved.read_bytes()[: saved.stat().st_size // 2])
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.zeros(2))
    newer = tmp_path / "newer.npz"
    header, arrays = read_agent_file(saved)
    write_agent_file(newer, {**header, "format_version": 99}, arrays)
    for path in (truncated, foreign, newer, tmp_path / "missing.npz"):
        for argv in (["train", "--from", str(path)], ["fly", str(path)]):
            assert main(argv) == EXIT_FILES, argv
            err = capsys.readouterr().err
            assert str(path) in err, err
    with pytest.raises(AgentFileError, match=r"format version 99.*reads format version 1"):
        load_trial(newer)


def test_experiment_save_agents_keeps_every_trial_and_states_the_size(tmp_path, capsys) -> None:
    out = tmp_path / "study"
    argv = ["experiment", "flexhdp-ffa", "--set", "trials=2", *TINY, "--no-report"]
    assert main([*argv, "--out", str(out), "--save-agents", "--jobs", "1"]) == 0
    files = sorted((out / "agents" / "flexhdp-ffa").iterdir())
    assert [f.name for f in files] == ["trial-0000.npz", "trial-0001.npz"]
    # the trials are the study's own: saving changes no number
    plain = tmp_path / "plain"
    assert main([*argv, "--out", str(plain), "--jobs", "1"]) == 0
    for t in (0, 1):
        a = results.read_trial(results.trial_path(out, "flexhdp-ffa", t))
        b = results.read_trial(results.trial_path(plain, "flexhdp-ffa", t))
        np.testing.assert_array_equal(a.result.returns, b.result.returns)


def test_fly_prints_the_table_of_a_saved_agent_and_its_greedy_return(trained, capsys) -> None:
    out, saved = trained
    assert main(["fly", str(saved), "--no-optimum"]) == 0
    text = capsys.readouterr().out
    record = results.read_trial(results.trial_path(out, "flexhdp-ffa", 0))
    # from s0 the flight is the trial's last greedy evaluation
    assert f"{record.result.greedy_returns[-1]:10.1f}" in text
    assert "x PD" in text and "out of bounds" in text
    assert main(["fly", str(saved), "--starts", "3", "--no-optimum"]) == 0
    text = capsys.readouterr().out
    assert "3 starts s0 + spread * N(0, 1)" in text and " mean " in text
    assert main(["fly", str(saved), "--state", "0,-9,0,0,0.1,0", "--no-optimum"]) == 0
    assert "theta = 0.1" in capsys.readouterr().out
    assert main(["fly", str(saved), "--state", "0,1"]) == EXIT_INPUT
    assert "--state takes 6" in capsys.readouterr().err


def test_fly_records_a_gif(trained, tmp_path) -> None:
    _, saved = trained
    gif = tmp_path / "f.gif"
    assert main(["fly", str(saved), "--no-optimum", "--video", str(gif)]) == 0
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


def test_fly_records_an_mp4_with_the_render_extra(trained, tmp_path, capsys) -> None:
    pytest.importorskip("moviepy")
    _, saved = trained
    mp4 = tmp_path / "f.mp4"
    assert main(["fly", str(saved), "--no-optimum", "--video", str(mp4)]) == 0
    assert mp4.read_bytes()[4:8] == b"ftyp"
    assert main(["fly", str(saved), "--no-optimum", "--video", str(tmp_path / "f.avi")]) == 2
    assert ".gif or an .mp4" in capsys.readouterr().err


def test_fly_takes_the_committed_sb3_model(capsys) -> None:
    pytest.importorskip("stable_baselines3")
    model = AGENTS / "sac-tuned.zip"
    assert model.stat().st_size < 5e6 and (AGENTS / "flexhdp-ffa.npz").stat().st_size < 5e6
    assert main(["fly", str(model), "--no-optimum"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("sac-tuned (SAC), greedy, from s0")
    # the model flies the raw env as its trial's greedy evaluation did, which measured
    # -321.229 after the last episode (SB3's float32 networks: a few digits, not all)
    assert "\n    1     -321.2   150" in text


def test_fly_needs_the_config_of_a_model_saved_by_sb3_itself(tmp_path, capsys) -> None:
    pytest.importorskip("stable_baselines3")
    bare = tmp_path / "bare.zip"
    with zipfile.ZipFile(AGENTS / "sac-tuned.zip") as src, zipfile.ZipFile(bare, "w") as dst:
        for item in src.infolist():
            if item.filename != "flexhdp-config.json":
                dst.writestr(item, src.read(item.filename))
    assert main(["fly", str(bare), "--no-optimum"]) == EXIT_INPUT
    assert "--config" in capsys.readouterr().err
    assert main(["fly", str(bare), "--no-optimum", "--config", "sac-tuned"]) == 0


def test_the_committed_agent_loads_and_flies(tmp_path) -> None:
    copy = tmp_path / "a.npz"
    shutil.copyfile(AGENTS / "flexhdp-ffa.npz", copy)
    state, _ = load_trial(copy)
    assert state.episodes_done == 150 and state.agent.actions == ("a1", "a2")
    state.close()
    from flexhdp.flying import fly, load_pilot

    pilot = load_pilot(copy)
    s0 = np.asarray(pilot.env.unwrapped.initial_state)[None, :]
    # the greedy return its trial measured after episode 150 (docs/cli.md)
    assert fly(pilot, s0).returns[0] == pytest.approx(-315.0212239, rel=1e-7)
    pilot.close()


def test_a_baseline_trial_keeps_its_sb3_model_and_flies_it(tmp_path, capsys) -> None:
    pytest.importorskip("stable_baselines3")
    out, saved = tmp_path / "r", tmp_path / "sac.zip"
    argv = ["train", "sac-tuned", "--episodes", "1", "--quiet", "--out", str(out)]
    assert main([*argv, "--save", str(saved)]) == 0
    assert (out / "agents" / "sac-tuned" / "trial-0000.zip").read_bytes() == saved.read_bytes()
    record = results.read_trial(results.trial_path(out, "sac-tuned", 0))
    capsys.readouterr()
    assert main(["fly", str(saved), "--no-optimum"]) == 0
    assert f"{record.result.greedy_returns[-1]:10.1f}" in capsys.readouterr().out
