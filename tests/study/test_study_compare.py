"""`flexhdp compare` and flexhdp.comparison: agreement of two results directories.

The directories are synthetic: ``curves.csv`` written by the project's writer from returns of
a known distribution, ``R = -500 exp(Z)`` with ``Z`` standard normal, independent over
episodes and trials (heavy-tailed like the real returns: a few trials are ten times worse than
the median). 64 trials x 12 episodes per agent.

Error probabilities of the verdicts asserted here (none rests on a lucky draw):

* Same distribution, ``--alpha 1e-4``: Holm's procedure bounds the probability that any agent
  is called "differ" by alpha = 1e-4 (Mann-Whitney's level holds for any continuous
  distribution), so a false verdict has probability about 1e-4 < 1e-3.
* Returns multiplied by 20 (a shift of 3 standard deviations of log(-R)): the final-episode
  test alone has z = 9.4 (sd 0.17 over 4000 simulated pairs of directories, the largest
  p-value 1e-17), against Holm's largest threshold needed, alpha / 4 = 2.5e-5 (z = 4.2), so a
  false "agree" has probability far below 1e-6.
* Agents that are not shifted in the same comparison are false "differ" with probability
  below alpha = 1e-4 (Holm controls the family-wise error over the true hypotheses).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from flexhdp import comparison, results
from flexhdp.cli import main
from flexhdp.results import TrialIdentity, TrialRecord, TrialResult

TRIALS, EPISODES = 64, 12
STRICT = ["--alpha", "1e-4"]


def draw(seed: int, scale: float = 500.0, trials: int = TRIALS, episodes: int = EPISODES):
    """Returns of a known distribution, shape (trials, episodes)."""
    rng = np.random.default_rng(seed)
    return -scale * np.exp(rng.standard_normal((trials, episodes)))


def write_dir(path, agents, *, manifest=None, config=True):
    """A results directory holding ``curves.csv`` (and config.toml, manifest.json) only."""
    records = []
    for agent, returns in agents.items():
        n, e = returns.shape
        for t in range(n):
            records.append(
                TrialRecord(
                    identity=TrialIdentity(agent, t, 0, (0, t), e, None),
                    result=TrialResult(
                        returns=returns[t],
                        steps=np.full(e, 150),
                        phase=np.ones(e, dtype=np.int64),
                        memory_sizes={k: np.zeros(e, dtype=np.int64) for k in ("actor", "critic")},
                        wall_time=np.full(e, 0.01),
                    ),
                )
            )
    results.write_curves(path / results.CURVES, records)
    if config:
        results.write_study_config(
            path / results.CONFIG,
            {
                "study": {"agents": list(agents), "trials": TRIALS, "root_seed": 0},
                "agents": {a: {"name": a, "episodes": r.shape[1]} for a, r in agents.items()},
            },
        )
    if manifest is not None:
        results.write_json(path / results.MANIFEST, manifest)
    return path


def manifest(cpu="AMD EPYC", blas="Haswell", numpy_version="2.4.6"):
    prov = {
        "cpu": {"model": cpu, "simd_flags": ["avx", "avx2", "fma"], "source": "/proc/cpuinfo"},
        "blas": [
            {
                "internal_api": "openblas",
                "version": "0.3.30",
                "architecture": blas,
                "num_threads": 1,
            }
        ],
        "numpy": {"version": numpy_version, "baseline": [], "dispatch": [], "enabled": ["AVX2"]},
        "numba": {"version": "0.68.1", "cpu_name": "znver1", "cpu_features": []},
        "libc": {"name": "glibc", "version": "2.36"},
        "python": {"implementation": "CPython", "version": "3.11.7"},
        "env": {},
    }
    return {
        "environment": {
            "python": "3.11.7",
            "packages": {"numpy": numpy_version, "scipy": "1.17.1"},
            "git": {"commit": "abc", "dirty": False},
            "host": {"platform": "Linux"},
            "provenance": prov,
        },
        "timings": {"sessions": [{"provenance": prov}]},
    }


@pytest.fixture
def same(tmp_path):
    """Two directories drawn from one distribution (other random draws)."""
    a = write_dir(tmp_path / "a", {"sfa": draw(1), "ffa": draw(2)}, manifest=manifest())
    b = write_dir(
        tmp_path / "b", {"sfa": draw(3), "ffa": draw(4)}, manifest=manifest(cpu="Intel Xeon")
    )
    return a, b


# --------------------------------------------------------------------------------------------
# the statistics
def test_compare_samples_is_mann_whitney_with_reproducible_bootstrap_intervals():
    x, y = draw(10)[:, -1], draw(11, scale=800.0)[:, -1]
    res = comparison.compare_samples(x, y, n_resamples=2000, seed=5)
    ref = stats.mannwhitneyu(x, y, alternative="two-sided")
    assert res.statistic == ref.statistic and res.p_value == pytest.approx(ref.pvalue)
    assert res.prob_a_greater == pytest.approx(ref.statistic / (x.size * y.size))
    assert (res.n_a, res.n_b, res.confidence) == (TRIALS, TRIALS, 0.95)
    assert res.median_a.estimate == np.median(x) and res.median_b.estimate == np.median(y)
    assert res.difference.estimate == pytest.approx(np.median(x) - np.median(y))
    for i in (res.median_a, res.median_b, res.difference):
        assert i.low <= i.estimate <= i.high and i.low < i.high
    # the same seed gives the same intervals; the intervals widen with the level
    assert comparison.compare_samples(x, y, n_resamples=2000, seed=5) == res
    wide = comparison.compare_samples(x, y, n_resamples=2000, seed=5, confidence=0.99)
    assert wide.median_a.low <= res.median_a.low and wide.median_a.high >= res.median_a.high


def test_compare_samples_of_one_sample_with_itself():
    x = draw(12)[:, -1]
    res = comparison.compare_samples(x, x, n_resamples=500)
    assert res.p_value == 1.0 and res.prob_a_greater == 0.5 and res.difference.estimate == 0.0


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [([1.0], [1.0, 2.0], "'a'"), ([1.0, 2.0], [1.0, np.nan], "'b'")],
)
def test_compare_samples_rejects_bad_samples(a, b, match):
    with pytest.raises(ValueError, match=match):
        comparison.compare_samples(a, b)


def test_metric_values():
    r = np.arange(24, dtype=float).reshape(2, 12)
    np.testing.assert_array_equal(comparison.metric_values(r, "final"), [11.0, 23.0])
    np.testing.assert_array_equal(comparison.metric_values(r, "last10"), [6.5, 18.5])
    # fewer episodes than 10: all of them
    np.testing.assert_array_equal(comparison.metric_values(r[:, :4], "last10"), [1.5, 13.5])
    with pytest.raises(ValueError, match="'metric'"):
        comparison.metric_values(r, "median")


def test_holm_against_hand_computed_values():
    adjusted, reject = comparison.holm([0.01, 0.04, 0.03, 0.005], 0.05)
    np.testing.assert_allclose(adjusted, [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_array_equal(reject, [True, False, False, True])
    # one test: no correction
    adjusted, reject = comparison.holm([0.2], 0.05)
    assert adjusted.tolist() == [0.2] and reject.tolist() == [False]


def test_min_trials_and_the_smallest_p_value():
    assert comparison.min_attainable_p(6, 6) == pytest.approx(2 / 924)  # exact: 2 / C(12, 6)
    # 2 agents x 2 metrics at alpha 0.01: alpha / 4 = 0.0025 needs 6 trials, 5 give 2 / 252
    assert comparison.min_trials(0.01, 4) == 6
    assert comparison.min_attainable_p(5, 5) > 0.0025 >= comparison.min_attainable_p(6, 6)
    assert comparison.min_trials(1e-4, 4) > comparison.min_trials(0.01, 4)


def test_identical_trials_compares_bit_patterns():
    r = draw(13, trials=3, episodes=4)
    t = np.arange(3)
    assert comparison.identical_trials(t, r, t, r.copy()) == (3, 3)
    other = r.copy()
    other[1, 2] = np.nextafter(other[1, 2], 0.0)  # one last bit
    assert comparison.identical_trials(t, r, t, other) == (3, 2)
    zeros = np.zeros((1, 2))
    assert comparison.identical_trials(t[:1], zeros, t[:1], -zeros) == (1, 0)
    # only the trials on both sides count
    assert comparison.identical_trials(t, r, t[1:], r[1:]) == (2, 2)
    # other episodes: nothing is identical
    assert comparison.identical_trials(t, r, t, r[:, :3]) == (3, 0)


def test_provenance_differences_reads_old_and_new_manifests():
    diff = dict((f, (a, b)) for f, a, b in comparison.provenance_differences(manifest(), None))
    assert diff["CPU model"] == ("AMD EPYC", "not recorded")
    assert comparison.provenance_differences(manifest(), manifest()) == []
    assert comparison.provenance_differences(None, {"environment": []}) == []
    diff = {
        f: (a, b)
        for f, a, b in comparison.provenance_differences(
            manifest(), manifest(cpu="Intel Xeon", blas="SkylakeX", numpy_version="2.3.0")
        )
    }
    assert diff["CPU model"] == ("AMD EPYC", "Intel Xeon")
    assert "Haswell" in diff["BLAS"][0] and "SkylakeX" in diff["BLAS"][1]
    assert diff["package numpy"] == ("2.4.6", "2.3.0")
    assert "CPU models of the runs" not in diff  # one machine each: the same as "CPU model"
    resumed = manifest()
    resumed["timings"]["sessions"].append(manifest(cpu="Intel Xeon")["timings"]["sessions"][0])
    diff = {f: (a, b) for f, a, b in comparison.provenance_differences(resumed, manifest())}
    assert diff == {"CPU models of the runs": ("AMD EPYC + Intel Xeon", "AMD EPYC")}


# --------------------------------------------------------------------------------------------
# the command
def test_directories_of_one_distribution_agree(same, capsys):
    a, b = same
    code = main(["compare", str(a), str(b), *STRICT, "--json", str(a.parent / "c.json")])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "sfa: AGREE" in out and "ffa: AGREE" in out and "verdict: AGREE" in out
    assert "bit-identical: no, 0 of 64 common trials identical" in out
    assert "CPU model: AMD EPYC | Intel Xeon" in out
    data = json.loads((a.parent / "c.json").read_text())
    assert data["verdict"] == "agree" and data["n_tests"] == 4 and data["correction"] == "holm"
    final = data["agents"]["sfa"]["metrics"]["final"]
    assert final["n_a"] == final["n_b"] == TRIALS and 0.0 < final["p_value"] <= 1.0
    assert final["adjusted_p"] >= final["p_value"]
    assert final["median_a"]["low"] <= final["median_a"]["estimate"] <= final["median_a"]["high"]


def test_output_is_reproducible(same, capsys):
    a, b = same
    main(["compare", str(a), str(b), "--resamples", "500"])
    first = capsys.readouterr().out
    main(["compare", str(a), str(b), "--resamples", "500"])
    assert capsys.readouterr().out == first


def test_shifted_returns_differ_with_exit_code_4(tmp_path, capsys):
    a = write_dir(tmp_path / "a", {"sfa": draw(1), "ffa": draw(2)})
    b = write_dir(tmp_path / "b", {"sfa": draw(3, scale=500.0 * 20), "ffa": draw(4)})
    code = main(["compare", str(a), str(b), *STRICT, "--json", str(tmp_path / "c.json")])
    out = capsys.readouterr().out
    assert code == 4, out
    assert "sfa: DIFFER" in out and "ffa: AGREE" in out
    assert "verdict: DIFFER at family-wise level 0.0001: sfa" in out
    data = json.loads((tmp_path / "c.json").read_text())
    sfa = data["agents"]["sfa"]["metrics"]
    assert data["verdict"] == "differ" and sfa["final"]["differ"] and sfa["last10"]["differ"]
    # A's returns are higher (less negative): the difference and its interval are positive
    assert sfa["final"]["difference"]["low"] > 0 and sfa["final"]["prob_a_greater"] > 0.9


def test_a_directory_compared_with_itself_is_bit_identical(tmp_path, capsys):
    a = write_dir(tmp_path / "a", {"sfa": draw(1), "ffa": draw(2)}, manifest=manifest())
    code = main(["compare", str(a), str(a)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert out.count("bit-identical: yes, all 64 trials") == 2
    assert "configuration: identical" in out
    assert "recorded differences between the manifests: none" in out
    result = comparison.compare_directories(a, a, n_resamples=200)
    for ac in result.agents:
        assert ac.bit_identical and ac.verdict == "agree"
        assert all(s.p_value == 1.0 for s in ac.metrics.values())


def test_agents_in_one_directory_only_are_listed_not_compared(tmp_path, capsys):
    a = write_dir(tmp_path / "a", {"sfa": draw(1), "extra": draw(5)})
    b = write_dir(tmp_path / "b", {"sfa": draw(1), "other": draw(6)})
    code = main(["compare", str(a), str(b)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "only in A (not compared): extra" in out and "only in B (not compared): other" in out
    assert "extra:" not in out and "sfa: AGREE" in out and "bit-identical: yes" in out
    assert "machines: neither manifest records" in out


def test_configuration_differences_are_named(tmp_path, capsys):
    a = write_dir(tmp_path / "a", {"sfa": draw(1)})
    b = write_dir(tmp_path / "b", {"sfa": draw(1)})
    study = results.read_study_config(b / results.CONFIG)
    study["agents"]["sfa"]["agent"] = {"alpha_actor": 0.2}
    results.write_study_config(b / results.CONFIG, study)
    main(["compare", str(a), str(b)])
    assert "configuration differs: agent.alpha_actor" in capsys.readouterr().out


def _bad(tmp_path, argv, capsys):
    code = main(["compare", *argv])
    return code, capsys.readouterr().err


def test_not_a_results_directory_exits_2_and_a_damaged_one_3(tmp_path, capsys):
    a = write_dir(tmp_path / "a", {"sfa": draw(1)})
    code, err = _bad(tmp_path, [str(a), str(tmp_path / "nowhere")], capsys)
    assert code == 2 and "is not a results directory" in err
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / results.CONFIG).write_text("")
    (tmp_path / "c" / results.CURVES).write_text("not,a,curves,file\n")
    # a damaged curves.csv is a file error, exit 3, as for plot and report
    code, err = _bad(tmp_path, [str(a), str(tmp_path / "c")], capsys)
    assert code == 3 and "not a curves file" in err


def test_no_common_agent_exits_2(tmp_path, capsys):
    a = write_dir(tmp_path / "a", {"sfa": draw(1)})
    b = write_dir(tmp_path / "b", {"ffa": draw(1)})
    code, err = _bad(tmp_path, [str(a), str(b)], capsys)
    assert code == 2 and "no agent in common" in err


def test_too_few_trials_says_how_many_and_checks_the_bits_alone(tmp_path, capsys):
    a = write_dir(tmp_path / "a", {"sfa": draw(1, trials=5), "ffa": draw(2, trials=5)})
    b = write_dir(tmp_path / "b", {"sfa": draw(3, trials=64), "ffa": draw(4, trials=5)})
    assert main(["compare", str(a), str(b)]) == 4  # not bit-identical
    out = capsys.readouterr().out
    assert "too few to test" in out and "at least 6 trials" in out
    assert "sfa: NOT IDENTICAL (0 of 5 common trials identical; A has 5 trials, B 64)" in out
    c = write_dir(tmp_path / "c", {"sfa": draw(1, trials=5), "ffa": draw(2, trials=5)})
    assert main(["compare", str(a), str(c)]) == 0
    assert "ffa: IDENTICAL (all 5 trials, every return)" in capsys.readouterr().out


def test_other_episode_counts_exit_2(tmp_path, capsys):
    a = write_dir(tmp_path / "a", {"sfa": draw(1)})
    b = write_dir(tmp_path / "b", {"sfa": draw(1, episodes=10)})
    code, err = _bad(tmp_path, [str(a), str(b)], capsys)
    assert code == 2 and "12 episodes per trial" in err


@pytest.mark.parametrize("alpha", ["0", "1", "x", "nan"])
def test_bad_alpha_exits_2(same, alpha, capsys):
    a, b = same
    with pytest.raises(SystemExit) as exc:
        main(["compare", str(a), str(b), "--alpha", alpha])
    assert exc.value.code == 2
    assert "--alpha" in capsys.readouterr().err


def test_a_key_left_out_compares_as_its_default():
    """A config.toml written before a key existed equals one with the key at its default."""
    from flexhdp.comparison.manifests import agent_config_differences
    from flexhdp.config import config_to_dict, load_config

    new = config_to_dict(load_config("paper-ffa"))
    old = {**new, "agent": {k: v for k, v in new["agent"].items() if k != "weighting"}}
    del old["evaluation_interval"]
    assert agent_config_differences({"agents": {"a": old}}, {"agents": {"a": new}}, "a") == []
    other = {**new, "agent": {**new["agent"], "weighting": "tricube"}}
    assert agent_config_differences({"agents": {"a": old}}, {"agents": {"a": other}}, "a") == [
        "agent.weighting"
    ]
