"""The presets with start distributions: each is its base preset on another task."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexhdp.config import config_to_dict, list_presets, load_config
from flexhdp.held_out import held_out_starts

#: Each task's env, its training start distribution and the presets on it, with their bases.
TASKS = {
    "random-start": ("flexhdp/Quadrotor2D-v0", [0.5, 0.5, 0.2, 0.2, 0.3, 1.0]),
    "wide-start": ("flexhdp/Quadrotor2D-v0", [1.0, 1.0, 0.5, 0.5, 0.5, 2.0]),
    "3d-random-start": (
        "flexhdp/Quadrotor3D-v0",
        [0.5, 0.5, 0.5, 0.2, 0.2, 0.2, 0.3, 0.3, 0.05, 1.0, 1.0, 0.1],
    ),
    "pendulum-any-angle": ("flexhdp/MotorPendulum-v0", [math.pi, 0.0]),
}
BASELINES = ("sac-tuned", "td3-tuned", "ppo-tuned")
PRESETS = {
    **{
        f"{b}-{t}": (b, t)
        for t in ("random-start", "wide-start")
        for b in (*("paper-ffa", "paper-sfa", "flexhdp-ffa", "flexhdp-sfa"), *BASELINES)
    },
    "ffa-3d-random-start": ("ffa-3d", "3d-random-start"),
    "sfa-3d-random-start": ("sfa-3d", "3d-random-start"),
    **{f"{b}-3d-random-start": (b, "3d-random-start") for b in BASELINES},
    "pendulum-any-angle": ("pendulum", "pendulum-any-angle"),
    "flexhdp-pendulum-any-angle": ("flexhdp-pendulum", "pendulum-any-angle"),
    **{f"{b}-pendulum-any-angle": (b, "pendulum-any-angle") for b in BASELINES},
}
#: The keys a task preset changes; the baselines moved to another task also take its budget.
CHANGED = {"name", "description", "env", "evaluation"}


def assert_the_rest_is_the_base(cfg, base, d: dict, b: dict) -> None:
    """What the test has not popped from the two configurations' dicts is the same, bar the
    name and description, and both fly the same held-out starts."""
    for key in ("name", "description"):
        d.pop(key), b.pop(key)
    assert d == b
    np.testing.assert_array_equal(held_out_starts(cfg), held_out_starts(base))


def test_every_task_preset_is_listed() -> None:
    assert set(PRESETS) <= set(list_presets())


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_a_task_preset_is_its_base_on_the_task(name: str) -> None:
    base_name, task = PRESETS[name]
    env_id, spread = TASKS[task]
    cfg, base = load_config(name), load_config(base_name)
    d, b = config_to_dict(cfg), config_to_dict(base)
    moved = cfg.is_baseline and env_id != base.env.id
    budget = {"episodes", "record_episodes"} if moved else set()
    assert {k: v for k, v in d.items() if k not in CHANGED | budget} == {
        k: v for k, v in b.items() if k not in CHANGED | budget
    }
    if moved:  # the MLAC agents' budget on that task
        assert cfg.episodes == (600 if "pendulum" in task else 300)
    assert cfg.name == name and cfg.env.id == env_id
    kwargs = cfg.env.kwargs
    assert kwargs["random_start"] is True
    if "pendulum" not in task:
        assert list(kwargs["start_std"]) == spread
        assert kwargs.get("pitch") == ("folded" if "3d" not in task else None)
    ev = cfg.evaluation
    assert ev is not None and ev.starts == 32 and list(ev.spread) == spread
    assert ev.distribution == ("uniform" if "pendulum" in task else "normal")


def test_the_presets_of_one_task_fly_the_same_held_out_starts() -> None:
    by_task: dict[str, list[np.ndarray]] = {}
    for name, (_, task) in PRESETS.items():
        by_task.setdefault(task, []).append(held_out_starts(load_config(name)))
    for task, starts in by_task.items():
        for s in starts[1:]:
            np.testing.assert_array_equal(s, starts[0], err_msg=task)
    angles = by_task["pendulum-any-angle"][0][:, 0]
    # any angle: the draws cover the circle, both sides of upright and of hanging down
    assert angles.min() < -3.0 * math.pi / 2 and angles.max() > -math.pi / 2


def test_the_any_start_preset_is_the_random_start_one_with_the_tuned_levers() -> None:
    # flexhdp-ffa-any-start is flexhdp-ffa-random-start with the held-out campaign's best point
    # (docs/generalisation.md): exploration at every step, imagined transitions, and five tuned
    # values; and the 3-step look-ahead measured on that point; all else the same, the same
    # held-out starts
    cfg, base = load_config("flexhdp-ffa-any-start"), load_config("flexhdp-ffa-random-start")
    d, b = config_to_dict(cfg), config_to_dict(base)
    tuned = {
        "alpha_actor": 0.0624788150598766,
        "alpha_critic": 0.1249681528242394,
        "actor_step_limit": 0.02038834799494601,
        "exploration_fraction": 0.8328104769692835,
    }
    for key, value in tuned.items():
        assert d["agent"].pop(key) == value, key
        b["agent"].pop(key)
    assert d["agent"].pop("lookahead") == 3
    assert "lookahead" not in b["agent"]
    imagination = d["agent"].pop("imagination")
    assert (imagination["per_step"], imagination["spread"]) == (4, 0.05554039315941101)
    assert "imagination" not in b["agent"]
    assert d["curriculum"].pop("exploration_interval") == 1
    assert b["curriculum"].pop("exploration_interval") == 2
    assert [p.pop("exploration_interval") for p in d["curriculum"]["phases"]] == [1]
    assert [p.pop("exploration_interval") for p in b["curriculum"]["phases"]] == [3]
    assert_the_rest_is_the_base(cfg, base, d, b)


def test_the_3d_any_start_preset_is_the_random_start_one_with_the_measured_levers() -> None:
    # ffa-3d-any-start: the 2D lever's exploration, the 5-step look-ahead and the annealing to
    # 0.3 on ffa-3d-random-start, all else the same
    cfg, base = load_config("ffa-3d-any-start"), load_config("ffa-3d-random-start")
    d, b = config_to_dict(cfg), config_to_dict(base)
    assert d["agent"].pop("lookahead") == 5
    assert d["agent"].pop("learning_final_scale") == 0.3
    assert "lookahead" not in b["agent"] and "learning_final_scale" not in b["agent"]
    assert d["agent"].pop("exploration_fraction") == 0.5
    assert b["agent"].pop("exploration_fraction") == pytest.approx(1 / 3)
    assert d["curriculum"].pop("exploration_interval") == 1
    assert b["curriculum"].pop("exploration_interval") == 2
    assert [p.pop("exploration_interval") for p in d["curriculum"]["phases"]] == [1, 1, 1]
    assert [p.pop("exploration_interval") for p in b["curriculum"]["phases"]] == [3, 3, 3]
    assert_the_rest_is_the_base(cfg, base, d, b)


def test_the_annealed_preset_is_the_any_start_one_over_twice_the_episodes() -> None:
    # flexhdp-ffa-any-start-annealed: flexhdp-ffa-any-start over 300 episodes with the learning
    # annealed to 0.3, all else the same, the same held-out starts
    cfg, base = load_config("flexhdp-ffa-any-start-annealed"), load_config("flexhdp-ffa-any-start")
    d, b = config_to_dict(cfg), config_to_dict(base)
    assert (d.pop("episodes"), b.pop("episodes")) == (300, 150)
    assert (d.pop("record_episodes"), b.pop("record_episodes")) == ([1, 150, 300], [1, 75, 150])
    assert d["agent"].pop("learning_final_scale") == 0.3
    assert "learning_final_scale" not in b["agent"]
    assert_the_rest_is_the_base(cfg, base, d, b)


def test_the_pendulum_any_start_preset_is_the_any_angle_one_with_the_measured_levers() -> None:
    # flexhdp-pendulum-any-start: sigma = the voltage limit at every step and the angular rate's
    # key scale 3 on flexhdp-pendulum-any-angle, over 64 trials; all else the same
    cfg, base = load_config("flexhdp-pendulum-any-start"), load_config("flexhdp-pendulum-any-angle")
    d, b = config_to_dict(cfg), config_to_dict(base)
    assert (d.pop("trials"), b.pop("trials")) == (64, 16)
    assert d["agent"].pop("exploration_fraction") == 1.0
    assert b["agent"].pop("exploration_fraction") == pytest.approx(1 / 3)
    assert d["agent"]["scales"].pop("thetadot") == 3.0
    assert b["agent"]["scales"].pop("thetadot") == 10.0
    assert d["curriculum"].pop("exploration_interval") == 1
    assert b["curriculum"].pop("exploration_interval") == 3
    assert_the_rest_is_the_base(cfg, base, d, b)


def test_the_mirrored_pendulum_preset_is_the_any_start_one_with_the_mirror() -> None:
    # flexhdp-pendulum-mirrored: flexhdp-pendulum-any-start learning also at the mirrored
    # state (theta, thetadot) -> (-theta, -thetadot); all else the same
    cfg, base = load_config("flexhdp-pendulum-mirrored"), load_config("flexhdp-pendulum-any-start")
    d, b = config_to_dict(cfg), config_to_dict(base)
    assert d["agent"].pop("mirror_states") == ["theta", "thetadot"]
    assert "mirror_states" not in b["agent"]
    assert_the_rest_is_the_base(cfg, base, d, b)
