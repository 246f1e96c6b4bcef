"""The report of a study with baselines: the table against the baselines, the greedy figure,
the cost breakdown of a baseline's flight, and the action noise of an off-policy baseline."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip(
    "stable_baselines3", reason="the baselines need the [baselines] extra (stable-baselines3)"
)

from baselines_helpers import tiny_config, tiny_ffa

from flexhdp import results
from flexhdp.baselines import train_baseline
from flexhdp.cli import main
from flexhdp.config import config_to_dict, load_config
from flexhdp.experiment.directory import study_dict
from flexhdp.report import cost_breakdown, write_report
from flexhdp.report.baselines import first_greedy_episodes

NOISE = 'baseline.action_noise={kind = "normal", sigma = 0.1}'


@pytest.fixture(scope="module")
def mixed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`flexhdp experiment` of a tiny FFA, SAC and TD3 (with action noise), with the report."""
    import tomli_w

    root = tmp_path_factory.mktemp("mixed")
    files = []
    for name, cfg in (
        ("ffa", tiny_ffa()),
        ("sac", tiny_config("SAC")),
        ("td3", tiny_config("TD3", NOISE)),
    ):
        d = config_to_dict(cfg)
        d["name"] = name
        path = root / f"{name}.toml"
        path.write_text(tomli_w.dumps(d))
        files.append(str(path))
    out = root / "out"
    argv = ["experiment", *files, "--trials", "2", "--seed", "3", "--jobs", "1", "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    return out


def test_the_report_names_the_baselines_and_compares_them(mixed: Path) -> None:
    report = (mixed / "report.md").read_text()
    assert report.startswith("# Study report: MLAC and Stable-Baselines3 baselines")
    section = report.split("## Against the baselines", 1)[1].split("\n## ", 1)[0]
    table = section.split("\n### ", 1)[0]  # the reliable statistics follow
    rows = [ln for ln in table.splitlines() if ln.startswith("| ffa |")]
    assert [r.split("|")[2].strip() for r in rows] == ["sac", "td3"]
    # two trials each can never reject at 0.01 (the least attainable p is 1/3)
    assert all("| no clear difference |" in r for r in rows)
    assert "a baseline's deterministic policy" in report
    for ext in ("png", "pdf"):
        assert (mixed / "figures" / f"greedy_curves_references.{ext}").stat().st_size > 1000
    assert "figures/greedy_curves_references.png" in report


def test_a_baselines_cost_breakdown_adds_up_to_its_return(mixed: Path) -> None:
    reward = next(iter(results.read_bounds(mixed / "bounds.json")["tasks"].values()))["reward"]
    curves = results.read_curves(mixed / "curves.csv")
    flights = {f.agent: f for f in results.read_trajectories(mixed / "trajectories.npz")}
    assert sorted(flights) == ["ffa", "sac", "td3"]
    for agent, f in flights.items():
        recorded = curves.matrix(agent)[list(curves.trials(agent)).index(f.trial), -1]
        terms = cost_breakdown(f, reward, executed=agent != "ffa")
        assert sum(terms.values()) == pytest.approx(recorded, rel=1e-9)
    # the executed actions are not the policy's: charging those would not add up
    sac = flights["sac"]
    assert not np.array_equal(sac.actions, sac.policy_actions)


def _record(agent: str, trial: int, greedy: np.ndarray) -> results.TrialRecord:
    n = greedy.size
    return results.TrialRecord(
        identity=results.TrialIdentity(agent, trial, 1, (0, trial), n, None),
        result=results.TrialResult(
            returns=greedy.copy(),
            steps=np.full(n, 150),
            wall_time=np.ones(n),
            greedy_returns=greedy,
        ),
    )


def test_the_table_gives_holm_verdicts_and_episodes_to_threshold(tmp_path: Path) -> None:
    configs = {
        "ffa": load_config("paper-ffa"),
        "sac": load_config("sac-default"),
        "td3": load_config("td3-default"),
    }
    study = study_dict(configs, 12, 1)
    results.write_study_config(tmp_path / results.CONFIG, study)
    records = []
    for t in range(12):
        # ffa reaches -300 after episode 2, sac never does and ends far worse; td3 is ffa's
        # twin in distribution, one episode later
        ffa = np.array([-2000.0, -250.0, -200.0, -150.0, -100.0 - t])
        sac = np.array([-2000.0, -1500.0, -900.0, -800.0, -700.0 - t])
        td3 = np.array([-2000.0, -2000.0, -250.0, -150.0, -100.5 - t])
        records += [_record("ffa", t, ffa), _record("sac", t, sac), _record("td3", t, td3)]
    results.write_curves(tmp_path / results.CURVES, records)
    curves = results.read_curves(tmp_path / results.CURVES)
    assert first_greedy_episodes(curves, "ffa", (-1000.0, -300.0)) == (2, 2)
    assert first_greedy_episodes(curves, "sac", (-1000.0, -300.0)) == (3, None)
    assert first_greedy_episodes(curves, "td3", (-1000.0, -300.0)) == (3, 3)
    write_report(tmp_path, bounds=False)
    report = (tmp_path / "report.md").read_text()
    section = report.split("## Against the baselines", 1)[1].split("\n## ", 1)[0]
    table = section.split("\n### ", 1)[0].splitlines()  # the reliable statistics follow
    (sac,) = [ln for ln in table if ln.startswith("| ffa | sac |")]
    (td3,) = [ln for ln in table if ln.startswith("| ffa | td3 |")]
    assert "| ffa better |" in sac and "| 1.00 |" in sac
    assert "| 2 / 3 (ffa first) | 2 / never (ffa first) |" in sac
    assert "| no clear difference |" in td3 and "| 2 / 3 (ffa first) | 2 / 3 (ffa first) |" in td3
    assert "over the table's 2 tests" in section
    # The reliable statistics, known by construction: ffa's final greedy returns are -100 - t
    # for t = 0..11, so the IQM cuts 3 from each end and averages -103..-108; td3's are
    # -100.5 - s, and ffa's trial t beats td3's trial s iff s >= t: 78 of 144 pairs.
    reliable = section.split("### Reliable statistics", 1)[1]
    assert "| ffa | 12 | -105.5 [" in reliable and "| sac | 12 | -705.5 [" in reliable
    assert "| td3 | 12 | -106.0 [" in reliable
    (sac_poi,) = [ln for ln in reliable.splitlines() if ln.startswith("| ffa | sac | 1.00")]
    assert sac_poi.startswith("| ffa | sac | 1.00 [1.00, 1.00] |")
    (td3_poi, td3_sooner) = [ln for ln in reliable.splitlines() if ln.startswith("| ffa | td3 |")]
    assert td3_poi.startswith(f"| ffa | td3 | {78 / 144:.2f} [")
    # per trial, ffa reaches both thresholds at episode 2 and td3 at 3: always sooner
    assert td3_sooner == "| ffa | td3 | 5 | 1.00 [1.00, 1.00] | 1.00 [1.00, 1.00] |"
    assert "| ffa | 5 | 2.0 [2.0, 2.0] (12 of 12) | 2.0 [2.0, 2.0] (12 of 12) |" in reliable
    # sac reaches -1000 at 3 and never -300: censored at 6 in all 12 trials
    assert "| sac | 5 | 3.0 [3.0, 3.0] (12 of 12) | 6.0 [6.0, 6.0] (0 of 12) |" in reliable
    assert (tmp_path / "figures" / "performance_profiles.png").stat().st_size > 1000
    assert "figures/performance_profiles.png" in reliable


def test_a_baseline_on_a_longer_budget_is_marked_with_its_episodes(tmp_path: Path) -> None:
    # the 4x-budget row of docs/baselines.md: its final episode is not the flexible agent's
    long = replace(load_config("sac-default"), name="sac-long", episodes=20)
    configs = {"ffa": load_config("paper-ffa"), "sac": load_config("sac-default"), "sac-long": long}
    results.write_study_config(tmp_path / results.CONFIG, study_dict(configs, 3, 1))
    records = []
    for t in range(3):
        records += [
            _record("ffa", t, np.linspace(-2000.0, -200.0, 5) - t),
            _record("sac", t, np.linspace(-2000.0, -900.0, 5) - t),
            _record("sac-long", t, np.linspace(-2000.0, -150.0, 20) - t),
        ]
    results.write_curves(tmp_path / results.CURVES, records)
    write_report(tmp_path, bounds=False)
    report = (tmp_path / "report.md").read_text()
    section = report.split("## Against the baselines", 1)[1].split("\n## ", 1)[0]
    table = section.split("\n### ", 1)[0].splitlines()  # the reliable statistics follow
    rows = [ln.split("|")[2].strip() for ln in table if ln.startswith("| ffa |")]
    assert rows == ["sac", "sac-long (20 episodes)"]
    # its greedy return is the one after its own final episode, not after ffa's
    (row,) = [ln for ln in table if "sac-long (20 episodes)" in ln]
    assert row.split("|")[4].strip().startswith("-151")


def test_action_noise_reaches_the_model_and_changes_the_training(tmp_path: Path) -> None:
    from stable_baselines3.common.noise import NormalActionNoise

    seed = np.random.SeedSequence(5)
    noisy = train_baseline(tiny_config("TD3", NOISE), seed)
    plain = train_baseline(tiny_config("TD3"), seed)
    noise = noisy.model.action_noise
    assert isinstance(noise, NormalActionNoise)
    np.testing.assert_array_equal(noise._sigma, [0.1, 0.1])
    assert plain.model.action_noise is None
    assert not np.array_equal(noisy.result.returns, plain.result.returns)


def test_episodes_to_threshold_per_trial_with_iqms_on_the_common_budget(tmp_path: Path) -> None:
    long = replace(load_config("sac-default"), name="sac-long", episodes=20)
    configs = {"ffa": load_config("paper-ffa"), "sac-long": long}
    results.write_study_config(tmp_path / results.CONFIG, study_dict(configs, 8, 1))
    records = []
    for t in range(8):
        # every flight is above -1000; half of ffa's trials reach -300 at episode 2, the other
        # half never within their 5 episodes; sac-long reaches it at episode 10 of its 20
        if t < 4:
            ffa = np.array([-900.0, -250.0, -200.0, -150.0, -100.0 - t])
        else:
            ffa = np.array([-900.0, -800.0, -700.0, -600.0, -500.0 - t])
        sac = np.concatenate([np.full(9, -900.0), [-250.0], np.full(10, -200.0 - t)])
        records += [_record("ffa", t, ffa), _record("sac-long", t, sac)]
    results.write_curves(tmp_path / results.CURVES, records)
    write_report(tmp_path, bounds=False)
    report = (tmp_path / "report.md").read_text()
    reliable = report.split("### Reliable statistics", 1)[1].split("\n## ", 1)[0]
    lines = reliable.splitlines()
    # ffa: 2, 2, 2, 2 and four censored at 5 + 1 = 6; the IQM keeps 2, 2, 6, 6
    (ffa,) = [ln for ln in lines if ln.startswith("| ffa | 5 |")]
    assert ffa.startswith("| ffa | 5 | 1.0 [1.0, 1.0] (8 of 8) | 4.0 [")
    assert ffa.endswith("] (4 of 8) |")
    (sac,) = [ln for ln in lines if ln.startswith("| sac-long | 20 |")]
    assert sac == "| sac-long | 20 | 1.0 [1.0, 1.0] (8 of 8) | 10.0 [10.0, 10.0] (8 of 8) |"
    # on the common 5 episodes sac-long never gets to -300: ffa's 4 reaching trials are sooner
    # than each of its 8, the 4 censored ones tie (half): (32 + 16) / 64. Judged on sac-long's
    # own 20 episodes the censored ones would count as sooner (6 < 10) and give 1.00.
    (pair,) = [ln for ln in lines if ln.startswith("| ffa | sac-long | 5 |")]
    cells = [c.strip() for c in pair.strip("|").split("|")]
    assert cells[3] == "0.50 [0.50, 0.50]"  # -1000: every trial at episode 1, all ties
    assert cells[4].startswith("0.75 [")
