"""SBX baselines (CrossQ, TQC, DroQ): the library switch, its errors, JAX's pinning, trials.

The configuration checks need no SBX; the trials (a few dozen env steps with tiny networks)
are skipped without the [sbx] extra. Every check is exact by construction.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexhdp.config import (
    ALGORITHMS,
    SBX_ALGORITHMS,
    BaselineConfig,
    apply_overrides,
    config_from_dict,
    config_to_dict,
    load_config,
)

FRONTIER = ("crossq", "tqc", "droq")

#: A trial of a few dozen steps: tiny networks and batches, learning from step 10.
TINY = ["episodes=3", "record_episodes=[1, 3]", "env.kwargs.max_episode_steps=30"]
TINY_NETS = {
    "crossq": "{ net_arch = { pi = [16], qf = [32] } }",
    "tqc": "{ net_arch = [16], n_critics = 2, n_quantiles = 5 }",
    "droq": "{ net_arch = [16], dropout_rate = 0.01, layer_norm = true }",
}


def tiny(name: str, *extra: str) -> object:
    hp = "baseline.hyperparameters"
    steps = ["gradient_steps=2", "policy_delay=2"] if name == "droq" else []
    return apply_overrides(
        load_config(name),
        [
            *TINY,
            f"{hp}.learning_starts=10",
            f"{hp}.batch_size=8",
            f"{hp}.buffer_size=1000",
            f"{hp}.policy_kwargs={TINY_NETS[name]}",
            *(f"{hp}.{s}" for s in steps),
            *extra,
        ],
    )


@pytest.mark.parametrize("name", FRONTIER)
def test_frontier_presets_run_paper_ffa_task_and_budget_in_sbx(name: str) -> None:
    cfg, paper = load_config(name), load_config("paper-ffa")
    assert cfg.baseline is not None and cfg.baseline.library == "sbx"
    assert (cfg.env, cfg.episodes, cfg.trials) == (paper.env, paper.episodes, 16)
    assert config_from_dict(config_to_dict(cfg)) == cfg
    start = load_config(f"{name}-random-start")
    assert start.baseline == cfg.baseline
    assert start.evaluation == load_config("flexhdp-ffa-random-start").evaluation
    assert start.env == load_config("flexhdp-ffa-random-start").env


def test_published_settings() -> None:
    crossq = load_config("crossq").baseline.hyperparameters
    assert crossq["policy_kwargs"]["net_arch"] == {"pi": [256, 256], "qf": [2048, 2048]}
    assert (crossq["learning_rate"], crossq["policy_delay"]) == (0.001, 3)
    tqc = load_config("tqc").baseline.hyperparameters
    assert (tqc["policy_kwargs"]["n_critics"], tqc["policy_kwargs"]["n_quantiles"]) == (5, 25)
    assert tqc["top_quantiles_to_drop_per_net"] == 2
    droq = load_config("droq")
    assert droq.baseline.algorithm == "SAC"
    hp = droq.baseline.hyperparameters
    assert (hp["gradient_steps"], hp["policy_delay"]) == (20, 20)
    assert hp["policy_kwargs"]["dropout_rate"] == 0.01 and hp["policy_kwargs"]["layer_norm"]


def test_sb3_configurations_keep_their_dict_form() -> None:
    sac = load_config("sac-tuned")
    assert "library" not in config_to_dict(sac)["baseline"]
    # "sb3" spelt out is the default
    assert BaselineConfig("SAC", library="sb3") == BaselineConfig("SAC")


@pytest.mark.parametrize("algorithm", sorted(set(SBX_ALGORITHMS) - set(ALGORITHMS)))
def test_an_sbx_algorithm_in_an_sb3_table_names_the_valid_ones(algorithm: str) -> None:
    with pytest.raises(ValueError) as err:
        BaselineConfig(algorithm, owner="[baseline] of my.toml")
    message = str(err.value)
    assert message.startswith("The 'algorithm' parameter of [baseline] of my.toml")
    assert "must be one of 'A2C', 'DDPG', 'PPO', 'SAC', 'TD3' with library = 'sb3'" in message
    assert "set library = 'sbx'" in message and ", ".join(SBX_ALGORITHMS) in message
    assert f"Got {algorithm!r} instead." in message


def test_an_sb3_algorithm_in_an_sbx_table_names_the_valid_ones() -> None:
    with pytest.raises(ValueError) as err:
        BaselineConfig("A2C", library="sbx")
    message = str(err.value)
    assert "must be one of " + ", ".join(map(repr, SBX_ALGORITHMS)) in message
    assert "'A2C' is an algorithm of 'sb3' (set library = 'sb3'" in message


def test_an_unknown_library_is_refused() -> None:
    with pytest.raises(ValueError, match=r"'library' parameter .* 'sbx'.*Got 'jax'"):
        BaselineConfig("TQC", library="jax")


def test_a_missing_sbx_is_reported_before_anything_is_written(tmp_path: Path) -> None:
    # A fresh interpreter in which `import sbx` fails, as without the [sbx] extra.
    code = (
        "import sys; sys.modules['sbx'] = None\n"
        "from flexhdp.cli import main\n"
        f"sys.exit(main(['experiment', 'tqc', '--trials', '1', '--out', {str(tmp_path / 'o')!r}]))"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 2, run.stderr
    assert "pip install 'flexhdp[sbx]'" in run.stderr
    assert not (tmp_path / "o").exists()


#: A jitted matrix product timed in a fresh interpreter: the CPU ticks each thread spent on it.
THREAD_PROBE = """
import os, sys
from flexhdp.baselines.jax_cpu import pin_jax_to_one_cpu_thread
pin_jax_to_one_cpu_thread()
import jax, jax.numpy as jnp
def ticks():
    out = {}
    for t in os.listdir("/proc/self/task"):
        f = open(f"/proc/self/task/{t}/stat").read().rsplit(")", 1)[1].split()
        out[t] = int(f[11]) + int(f[12])
    return out
x = jnp.ones((1200, 1200))
f = jax.jit(lambda a: (a @ a).sum())
f(x).block_until_ready()
before = ticks()
for _ in range(15):
    f(x).block_until_ready()
after = ticks()
print(" ".join(str(after[t] - before.get(t, 0)) for t in after))
"""


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="reads Linux's per-thread times")
def test_jax_computes_on_one_thread() -> None:
    # Unpinned, XLA spreads a matrix product over a pool of one thread per CPU (on the 2-core
    # development machine, ticks like 153, 101, 45); pinned, one thread does all of it.
    pytest.importorskip("jax", reason="needs the [sbx] extra (jax)")
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "PJRT_NPROC")}
    out = subprocess.run(
        [sys.executable, "-c", THREAD_PROBE], capture_output=True, text=True, env=env, check=True
    )
    busy = sorted((int(t) for t in out.stdout.split()), reverse=True)
    assert busy[0] > 0 and sum(busy[1:]) <= 0.05 * sum(busy), busy


def test_pinning_sets_one_cpu_thread_and_keeps_the_users_flags() -> None:
    code = (
        "import os; os.environ['XLA_FLAGS'] = '--xla_dump_to=/tmp/x'\n"
        "from flexhdp.baselines.jax_cpu import pin_jax_to_one_cpu_thread as pin\n"
        "pin(); pin(); print(os.environ['XLA_FLAGS']); print(os.environ['JAX_PLATFORMS']); "
        "print(os.environ['PJRT_NPROC'])"
    )
    drop = ("XLA_FLAGS", "JAX_PLATFORMS", "PJRT_NPROC")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    ).stdout.split("\n")
    assert out[0] == (
        "--xla_dump_to=/tmp/x --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    )
    assert out[1] == "cpu" and out[2] == "1"


# ---------------------------------------------------------------- with the [sbx] extra


def _sbx() -> None:
    pytest.importorskip("sbx", reason="the SBX baselines need the [sbx] extra (sbx-rl)")


def test_an_unknown_hyperparameter_names_sbxs_valid_ones() -> None:
    _sbx()
    from flexhdp.baselines import check_baseline, hyperparameter_names

    bad = apply_overrides(load_config("tqc"), ["baseline.hyperparameters.top_quantiles=3"])
    with pytest.raises(ValueError) as err:
        check_baseline(bad)
    message = str(err.value)
    assert "keyword arguments of sbx.TQC" in message
    assert "'top_quantiles_to_drop_per_net'" in message  # the close match
    assert ", ".join(hyperparameter_names("TQC", "sbx")) in message
    # CrossQ has no target network, so no tau
    crossq = apply_overrides(load_config("crossq"), ["baseline.hyperparameters.tau=0.005"])
    with pytest.raises(ValueError, match=r"sbx\.CrossQ.*Got 'tau' instead"):
        check_baseline(crossq)


def test_the_backend_is_jaxs_cpu() -> None:
    _sbx()
    from flexhdp.baselines.algorithms import algorithm_class

    algorithm_class("TQC", "sbx")
    import jax

    assert jax.default_backend() == "cpu"


# TQC in the default suite; CrossQ and DroQ (each JIT-compiles its own update) in the slow one
@pytest.mark.parametrize(
    "name", ["tqc", *(pytest.param(n, marks=pytest.mark.slow) for n in ("crossq", "droq"))]
)
def test_a_trial_records_every_episode_and_repeats_exactly(name: str) -> None:
    _sbx()
    from flexhdp.baselines import run_baseline_trial

    cfg = tiny(name)
    a = run_baseline_trial(cfg, np.random.SeedSequence(5))
    b = run_baseline_trial(cfg, np.random.SeedSequence(5))
    assert a.returns.shape == (3,) and np.all(a.steps == 30)
    assert np.isfinite(a.greedy_returns[-1])
    assert set(a.trajectories) == {1, 3}
    for field in ("returns", "greedy_returns", "steps"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    c = run_baseline_trial(cfg, np.random.SeedSequence(6))
    assert not np.array_equal(a.returns, c.returns)  # the seed reaches the learner


@pytest.mark.slow
def test_one_and_two_workers_give_the_same_files(tmp_path: Path) -> None:
    _sbx()
    from baselines_helpers import assert_same_results

    from flexhdp import results
    from flexhdp.experiment import run_study

    configs = {"tqc": tiny("tqc")}
    one, two = tmp_path / "one", tmp_path / "two"
    run_study(configs, one, trials=2, root_seed=4, n_jobs=1, progress=False)
    run_study(configs, two, trials=2, root_seed=4, n_jobs=2, progress=False)
    for t in range(2):
        assert_same_results(
            results.read_trial(results.trial_path(one, "tqc", t)),
            results.read_trial(results.trial_path(two, "tqc", t)),
        )


@pytest.mark.slow
def test_held_out_starts_are_flown() -> None:
    _sbx()
    from flexhdp.baselines import run_baseline_trial

    hp = "baseline.hyperparameters"
    cfg = apply_overrides(
        load_config("crossq-random-start"),
        [
            *TINY,
            f"{hp}.learning_starts=10",
            f"{hp}.batch_size=8",
            f"{hp}.buffer_size=1000",
            f"{hp}.policy_kwargs={TINY_NETS['crossq']}",
            "evaluation.starts=3",
            "evaluation.interval=1",
        ],
    )
    r = run_baseline_trial(cfg, np.random.SeedSequence(1))
    assert r.held_out_returns.shape == (3,)
    assert np.all(np.isfinite(r.held_out_mean))


#: SBX's defaults of the keys the TQC space searches and the preset leaves unset.
TQC_STARTS = [
    "baseline.hyperparameters.learning_starts=100",
    'baseline.hyperparameters.ent_coef="auto"',
]


def test_the_campaign_spaces_fit_their_presets_and_widen_the_old_optimums_bounds() -> None:
    from flexhdp.tuning.space_files import default_space

    sac = default_space("sac-tuned")
    sac.validate_for(load_config("sac-tuned"))
    start = sac.values_in(load_config("sac-tuned"))
    assert start is not None and set(start) == set(sac.names)
    old = {p.name: p for p in default_space("sac-zoo").parameters}
    new = {p.name: p for p in sac.parameters}
    # the first campaign's optimum sat at these upper bounds: each is widened
    for name in ("learning_rate", "batch_size"):
        assert new[name].high > old[name].high == start[name]
    tqc = default_space("tqc")
    tqc.validate_for(load_config("tqc"))
    start = tqc.values_in(apply_overrides(load_config("tqc"), TQC_STARTS))
    assert start is not None and set(start) == set(tqc.names)


def test_the_tqc_campaigns_explicit_values_are_sbxs_defaults() -> None:
    _sbx()
    import inspect
    import tomllib

    import sbx

    defaults = {k: v.default for k, v in inspect.signature(sbx.TQC).parameters.items()}
    for override in TQC_STARTS:
        key, value = override.split("=", 1)
        assert defaults[key.rsplit(".", 1)[1]] == tomllib.loads(f"v = {value}")["v"]


@pytest.mark.slow
def test_an_sbx_baseline_on_a_dask_cluster_gives_the_numbers_of_a_local_run(
    tmp_path: Path,
) -> None:
    _sbx()
    from baselines_helpers import assert_dask_matches_local

    assert_dask_matches_local({"tqc": tiny("tqc")}, tmp_path)
