"""Configuration: presets (paper Tables 1-2), round trips, overrides and validation errors."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest
import tomli_w

from flexhdp.config import (
    ExperimentConfig,
    apply_overrides,
    config_from_dict,
    config_to_dict,
    list_presets,
    load_config,
)


def test_presets_listed() -> None:
    assert {"paper-sfa", "paper-ffa", "pendulum"} <= set(list_presets())


def test_common_values_table_1() -> None:
    for name in ("paper-sfa", "paper-ffa"):
        cfg = load_config(name)
        a = cfg.agent
        assert cfg.name == name
        assert (cfg.episodes, cfg.trials) == (150, 64)
        assert cfg.env.id == "flexhdp/Quadrotor2D-v0"
        assert (a.gamma, a.lambda_, a.max_age) == (0.948205, 0.750557, 45.0)
        assert a.scales == {
            "x": 2.7257602,
            "z": 2.7257602,
            "xdot": 5.0,
            "zdot": 5.0,
            "theta": 2.301822,
            "thetadot": 6.357142,
            "a1": 1.0,
            "a2": 0.760859,
        }
        assert a.critic_bounds == (-1e6, 1e6)
        assert a.initial_action_fraction == 1 / 30
        assert a.exploration_fraction == 1 / 3
        assert (a.td_target, a.hold_freezes, a.transition) == (
            "model",
            "actor_critic",
            "counterfactual",
        )


def test_sfa_values_table_2() -> None:
    cfg = load_config("paper-sfa")
    a = cfg.agent
    assert (a.actor.k, a.critic.k, a.model.k) == (21, 21, 17)
    assert (a.actor.capacity, a.critic.capacity, a.model.capacity) == (6600, 6600, 6400)
    assert (a.actor.tolerance, a.critic.tolerance, a.model.tolerance) == (7.57e-4, 7.57e-4, 1.21e-4)
    assert (a.alpha_actor, a.alpha_critic) == (0.189, 0.0307)
    assert cfg.curriculum.states == ("z", "zdot", "theta", "thetadot")
    assert cfg.curriculum.actions == ("a1", "a2")
    assert cfg.curriculum.exploration_interval == 2
    assert cfg.curriculum.phases == ()


def test_ffa_values_table_2_and_order() -> None:
    cfg = load_config("paper-ffa")
    a = cfg.agent
    assert (a.alpha_actor, a.alpha_critic) == (0.150321, 0.269687)
    assert (a.actor.k, a.critic.k, a.model.k) == (16, 20, 9)
    assert (a.actor.capacity, a.critic.capacity, a.model.capacity) == (1000, 1000, 350)
    assert (a.actor.tolerance, a.critic.tolerance, a.model.tolerance) == (
        2.088474e-3,
        2.088474e-3,
        4.976344e-7,
    )
    assert cfg.curriculum.states == ("z", "zdot") and cfg.curriculum.actions == ("a1",)
    (ph,) = cfg.curriculum.phases
    assert (ph.start_episode, ph.exploration_interval, ph.hold_episodes) == (76, 3, 3)
    assert ph.k == {"actor": 25, "critic": 30, "model": 27}
    assert [(c.op, c.variable, c.method) for c in ph.changes] == [
        ("add_action", "a2", "gauss"),
        ("add_state", "theta", "clone"),
        ("add_state", "thetadot", "clone"),
    ]
    a2, theta, thetadot = ph.changes
    assert a2.std == 1 / 30 and a2.capacity == {}
    assert (theta.std, theta.n_clones, theta.capacity) == (
        0.106011,
        3,
        {"actor": 3000, "critic": 3000},
    )
    assert (thetadot.std, thetadot.n_clones) == (0.761986, 3)
    assert thetadot.capacity == {"actor": 9500, "critic": 9500, "model": 6500}
    assert all(c.empty_model and c.purge for c in ph.changes)
    # the Table 2 spreads are applied in key units, as the original draws them
    assert (a2.key_space, theta.key_space, thetadot.key_space) == (False, True, True)


def test_paper_presets_replicate_the_original_implementation() -> None:
    # docs/fidelity.md: the paper presets replicate the original's pitch fold and its
    # state-bound saturation of the plant model; the plain env and AgentConfig keep the paper
    # text (unwrapped pitch, unsaturated model).
    bounds = {"z": (-25.0, 0.0), "xdot": (-15.0, 15.0), "zdot": (-15.0, 15.0)}
    for name in ("paper-sfa", "paper-ffa"):
        cfg = load_config(name)
        assert cfg.env.kwargs == {"pitch": "folded"}
        assert cfg.agent.model_bounds == bounds
    assert load_config("pendulum").agent.model_bounds == {}


def test_model_bounds_and_key_space_errors() -> None:
    cfg = load_config("paper-ffa")
    with pytest.raises(ValueError, match=r"'agent.model_bounds.z' parameter must be a pair"):
        apply_overrides(cfg, ["agent.model_bounds.z=[0.0, -25.0]"])
    with pytest.raises(ValueError, match=r"'agent.model_bounds.z' parameter must be a list of 2"):
        apply_overrides(cfg, ["agent.model_bounds.z=[0.0]"])
    with pytest.raises(ValueError, match=r"'key_space' applies to add_state only"):
        apply_overrides(cfg, ["curriculum.phases.0.changes.0.key_space=true"])


def test_pendulum_values() -> None:
    a = load_config("pendulum").agent
    assert (a.gamma, a.lambda_, a.alpha_actor, a.alpha_critic) == (0.97, 0.65, 0.05, 0.3)
    assert (a.actor.k, a.critic.k, a.model.k) == (25, 15, 10)
    assert (a.actor.capacity, a.critic.capacity, a.model.capacity) == (2000, 2000, 100)
    assert math.isinf(a.max_age)
    assert a.scales == {"theta": 1.0, "thetadot": 10.0, "u": 1.0}
    assert a.periodic == {"theta": 2 * math.pi}


@pytest.mark.parametrize("name", ["paper-sfa", "paper-ffa", "pendulum"])
def test_round_trip(name: str, tmp_path: Path) -> None:
    cfg = load_config(name)
    d = config_to_dict(cfg)
    assert config_from_dict(d) == cfg
    text = tomli_w.dumps(d)
    assert config_from_dict(tomllib.loads(text)) == cfg
    path = tmp_path / "mine.toml"
    path.write_text(text)
    assert load_config(path) == cfg
    # a file without a name is named after its stem
    d.pop("name")
    path.write_text(tomli_w.dumps(d))
    assert load_config(path).name == "mine"


def test_overrides() -> None:
    cfg = load_config("paper-ffa")
    new = apply_overrides(
        cfg,
        [
            "agent.alpha_actor=0.2",
            "trials=4",
            "agent.lambda=0.5",
            "agent.actor.k=30",
            "curriculum.phases.0.start_episode=10",
            "curriculum.phases.0.changes.1.std=0.2",
            "agent.scales.theta=2.0",
            "env.id=flexhdp/Quadrotor2D-v0",
            "record_episodes=[1, 2]",
            "agent.gamma=1",
        ],
    )
    assert new.agent.alpha_actor == 0.2 and new.trials == 4 and new.agent.lambda_ == 0.5
    assert new.agent.actor.k == 30
    assert new.curriculum.phases[0].start_episode == 10
    assert new.curriculum.phases[0].changes[1].std == 0.2
    assert new.agent.scales["theta"] == 2.0
    assert new.record_episodes == (1, 2)
    assert isinstance(new.agent.gamma, float)
    assert cfg.agent.alpha_actor == 0.150321  # the original is unchanged


@pytest.mark.parametrize(
    ("override", "exc", "match"),
    [
        ("agent.alpha_actr=0.2", ValueError, r"'agent.alpha_actr'.*Did you mean 'alpha_actor'"),
        ("trails=3", ValueError, r"'trails'.*Did you mean 'trials'"),
        ("agent.actor.kk=3", ValueError, r"'agent.actor.kk'.*Did you mean 'k'"),
        ("agent.actor.k=1.5", TypeError, r"'agent.actor.k' parameter must be an int"),
        ("trials=true", TypeError, r"'trials' parameter must be an int"),
        ("agent.gamma=fast", ValueError, r"not a TOML literal"),
        ("agent.td_target=paper", ValueError, r"'agent.td_target'.*'model', 'real'"),
        ("curriculum.phases.3.k.actor=3", ValueError, r"out of range"),
        ("agent.gamma", ValueError, r"key=value"),
        ("agent.gamma.x=1", ValueError, r"is a value, not a table"),
    ],
)
def test_override_errors(override: str, exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match):
        apply_overrides(load_config("paper-ffa"), [override])


def test_unknown_preset() -> None:
    with pytest.raises(ValueError, match=r"'name_or_path'.*Did you mean.*'paper-ffa'"):
        load_config("paper-fa")


def _ffa_dict() -> dict:
    return config_to_dict(load_config("paper-ffa"))


def test_k_above_capacity_names_phase_and_field() -> None:
    with pytest.raises(ValueError, match=r"'agent.critic.k'.*<= agent.critic.capacity \(1000\)"):
        apply_overrides(load_config("paper-ffa"), ["agent.critic.k=1001"])
    with pytest.raises(ValueError, match=r"Phase 'phase-2'.*'k.model' value 400.*capacity 350"):
        apply_overrides(load_config("paper-ffa"), ["curriculum.phases.0.k.model=400"])
    with pytest.raises(ValueError, match=r"Phase 'phase-2'.*change 1.*'k.actor' value 25.*20"):
        apply_overrides(
            load_config("paper-ffa"), ["curriculum.phases.0.changes.1.capacity.actor=20"]
        )


def test_variable_added_twice() -> None:
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][2]["variable"] = "theta"
    with pytest.raises(ValueError, match=r"Phase 'phase-2'.*change 2.*'theta' is added twice"):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][0]["variable"] = "a1"
    with pytest.raises(ValueError, match=r"'a1' is added twice"):
        config_from_dict(d)


def test_other_curriculum_errors() -> None:
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][0]["op"] = "grow"
    with pytest.raises(ValueError, match=r"Phase 'phase-2'.*'op' value 'grow'"):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][0]["method"] = "clone"  # not for actions
    with pytest.raises(ValueError, match=r"'method' value 'clone'"):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][0]["op"] = "remove_action"
    with pytest.raises(ValueError, match=r"'a2' cannot be removed"):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"].append(dict(d["curriculum"]["phases"][0], name="again"))
    with pytest.raises(ValueError, match=r"Phase 'again'.*'start_episode' value 76 must be > 76"):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["k"]["planner"] = 3
    with pytest.raises(ValueError, match=r"Phase 'phase-2'.*unknown memory 'planner'"):
        config_from_dict(d)
    d = _ffa_dict()
    del d["agent"]["gamma"]
    with pytest.raises(ValueError, match=r"'agent.gamma' parameter is required"):
        config_from_dict(d)


def test_value_errors() -> None:
    cfg = load_config("paper-sfa")
    for override, match in [
        ("agent.gamma=1.5", r"'agent.gamma' parameter must be a float in \(0, 1\]"),
        ("agent.scales.z=0.0", r"'agent.scales.z' parameter must be a float > 0"),
        ("episodes=0", r"'episodes' parameter must be an int >= 1"),
        ("agent.model.tolerance=-1.0", r"'agent.model.tolerance'"),
        ('curriculum.actions=["a1", "a1"]', r"'curriculum.actions'.*without repeated"),
    ]:
        with pytest.raises(ValueError, match=match):
            apply_overrides(cfg, [override])


def test_frozen() -> None:
    cfg = load_config("paper-sfa")
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.trials = 3  # type: ignore[misc]
    assert isinstance(cfg, ExperimentConfig)


def test_overrides_must_be_a_sequence_of_strings() -> None:
    cfg = load_config("paper-ffa")
    with pytest.raises(TypeError, match=r"'overrides' parameter of apply_overrides must be a seq"):
        apply_overrides(cfg, "episodes=3")
    with pytest.raises(TypeError, match=r"Got the item 3 \(int\) instead"):
        apply_overrides(cfg, ["episodes=3", 3])
    with pytest.raises(TypeError, match=r"'overrides'.*Got None"):
        apply_overrides(cfg, None)
    with pytest.raises(TypeError, match=r"'cfg' parameter of apply_overrides.*Got dict"):
        apply_overrides(config_to_dict(cfg), ["episodes=3"])
    assert apply_overrides(cfg, ("episodes=3",)).episodes == 3


@pytest.mark.parametrize("value", [None, 3, ["paper-ffa"]])
def test_load_config_refuses_what_is_neither_a_name_nor_a_path(value) -> None:
    with pytest.raises(TypeError, match=r"'name_or_path' parameter of load_config.*paper-ffa"):
        load_config(value)
