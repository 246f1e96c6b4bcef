"""Configuration: presets (paper Tables 1-2), round trips, overrides and validation errors."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from flexhdp.config import (
    AgentConfig,
    CurriculumConfig,
    EnvConfig,
    ExperimentConfig,
    MemoryConfig,
    PhaseConfig,
    VariableChange,
    apply_overrides,
    config_from_dict,
    config_to_dict,
    list_presets,
    load_config,
    lookup,
)
from flexhdp.config._ranges import (
    Choice,
    Flag,
    Instance,
    Int,
    Interval,
    Items,
    Name,
    Range,
    Real,
    Table,
    Text,
    toml_key,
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
    with pytest.raises(ValueError, match=r"'model_bounds.z' parameter of \[agent\] must be a pair"):
        apply_overrides(cfg, ["agent.model_bounds.z=[0.0, -25.0]"])
    with pytest.raises(
        ValueError, match=r"'model_bounds.z' parameter of \[agent\] must be a list of 2"
    ):
        apply_overrides(cfg, ["agent.model_bounds.z=[0.0]"])
    with pytest.raises(
        ValueError, match=r"'key_space' parameter of \[curriculum.phases.0.changes.0\].*add_state"
    ):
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
        ("agent.actor.k=1.5", TypeError, r"'k' parameter of \[agent.actor\] must be an int"),
        ("trials=true", TypeError, r"'trials' parameter of the configuration must be an int"),
        ("agent.gamma=fast", ValueError, r"not a TOML literal"),
        (
            "agent.td_target=paper",
            ValueError,
            r"'td_target' parameter of \[agent\].*'model', 'real'",
        ),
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
    with pytest.raises(
        ValueError, match=r"'k' parameter of \[agent.critic\].*<= 'capacity' \(1000\)"
    ):
        apply_overrides(load_config("paper-ffa"), ["agent.critic.k=1001"])
    with pytest.raises(
        ValueError,
        match=r"'curriculum.phases.0.k.model'.*capacity \(350\) in phase 'phase-2'. Got 400",
    ):
        apply_overrides(load_config("paper-ffa"), ["curriculum.phases.0.k.model=400"])
    with pytest.raises(
        ValueError, match=r"'curriculum.phases.0.changes.1.capacity.actor'.*actor k \(25\).*Got 20"
    ):
        apply_overrides(
            load_config("paper-ffa"), ["curriculum.phases.0.changes.1.capacity.actor=20"]
        )


def test_variable_added_twice() -> None:
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][2]["variable"] = "theta"
    with pytest.raises(
        ValueError,
        match=r"'phases.0.changes.2.variable' parameter.*'phase-2' adds it twice\). Got 'theta'",
    ):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][0]["variable"] = "a1"
    with pytest.raises(ValueError, match=r"adds it twice\). Got 'a1'"):
        config_from_dict(d)


def test_other_curriculum_errors() -> None:
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][0]["op"] = "grow"
    with pytest.raises(
        ValueError, match=r"'op' parameter of \[curriculum.phases.0.changes.0\].*Got 'grow'"
    ):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][0]["method"] = "clone"  # not for actions
    with pytest.raises(ValueError, match=r"'method' parameter.*for an action. Got 'clone'"):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["changes"][0]["op"] = "remove_action"
    with pytest.raises(ValueError, match=r"must be an active action to remove.*Got 'a2'"):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"].append(dict(d["curriculum"]["phases"][0], name="again"))
    with pytest.raises(ValueError, match=r"'phases.1.start_episode'.*must be an int > 76.*Got 76"):
        config_from_dict(d)
    d = _ffa_dict()
    d["curriculum"]["phases"][0]["k"]["planner"] = 3
    with pytest.raises(
        ValueError,
        match=r"'k' parameter of \[curriculum.phases.0\].*'critic', 'model'. Got 'planner'",
    ):
        config_from_dict(d)
    d = _ffa_dict()
    del d["agent"]["gamma"]
    with pytest.raises(ValueError, match=r"'gamma' parameter of \[agent\] is required"):
        config_from_dict(d)


def test_value_errors() -> None:
    cfg = load_config("paper-sfa")
    for override, match in [
        (
            "agent.gamma=1.5",
            r"'gamma' parameter of \[agent\] must be a finite real number > 0 and <= 1",
        ),
        (
            "agent.scales.z=0.0",
            r"'scales.z' parameter of \[agent\] must be a finite real number > 0",
        ),
        ("episodes=0", r"'episodes' parameter of the configuration must be an int >= 1"),
        ("agent.model.tolerance=-1.0", r"'tolerance' parameter of \[agent.model\]"),
        (
            'curriculum.actions=["a1", "a1"]',
            r"'actions' parameter of \[curriculum\].*without repeated",
        ),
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


def test_lookup_reads_dotted_keys() -> None:
    cfg = load_config("paper-ffa")
    assert lookup(cfg, "agent.alpha_actor") == 0.150321
    assert lookup(cfg, "agent.lambda") == 0.750557
    assert lookup(cfg, "agent.actor.k") == 16
    assert lookup(cfg, "agent.scales.theta") == 2.301822
    assert lookup(cfg, "curriculum.phases.0.k.actor") == 25
    assert lookup(cfg, "curriculum.phases.0.changes.1.capacity") == {"actor": 3000, "critic": 3000}
    assert lookup(cfg, "record_episodes") == [1, 75, 150]
    assert lookup(cfg, "agent.critic_bounds.0") == -1.0e6
    assert lookup(cfg, "agent.actor") == {"k": 16, "capacity": 1000, "tolerance": 2.088474e-3}
    assert lookup(apply_overrides(cfg, ["agent.actor.k=30"]), "agent.actor.k") == 30
    unset = config_to_dict(cfg)
    del unset["curriculum"]["phases"][0]["exploration_interval"]
    assert lookup(config_from_dict(unset), "curriculum.phases.0.exploration_interval") is None


@pytest.mark.parametrize(
    ("key", "match"),
    [
        (
            "agent.alpha_actr",
            r"'agent.alpha_actr'.*Did you mean 'alpha_actor'.*Valid keys here: gamma",
        ),
        ("agent.scales.psi", r"'agent.scales' has no entry 'psi'. Valid keys here: x, z, xdot"),
        ("curriculum.phases.0.k.planner", r"'curriculum.phases.0.k.planner'.*actor, critic, model"),
        ("curriculum.phases.0.capacity.actor", r"has no entry 'actor'. Valid keys here: \(none\)"),
        ("curriculum.phases.1", r"index 1 is out of range \(the list has 1 items\)"),
        ("curriculum.phases.first", r"must be a list index"),
        ("agent.gamma.x", r"is a value, not a table"),
        ("agent..gamma", r"Malformed configuration key"),
    ],
)
def test_lookup_errors_name_the_key_and_the_valid_ones(key: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        lookup(load_config("paper-ffa"), key)


def test_lookup_refuses_what_is_not_a_config() -> None:
    with pytest.raises(TypeError, match=r"'config' parameter of lookup"):
        lookup(config_to_dict(load_config("paper-ffa")), "agent.gamma")  # type: ignore[arg-type]


def test_overrides_refuse_keys_outside_a_fixed_table() -> None:
    # The memory tables of a phase take the memory names only; the key is refused with them
    # before anything is built.
    cfg = load_config("paper-ffa")
    for key in ("curriculum.phases.0.k.actr", "curriculum.phases.0.changes.1.capacity.planner"):
        with pytest.raises(ValueError, match=rf"'{key}'.*Valid keys here: actor, critic, model"):
            apply_overrides(cfg, [f"{key}=30"])
    assert apply_overrides(cfg, ["curriculum.phases.0.capacity.model=400"]).curriculum.phases[
        0
    ].capacity == {"model": 400}


@pytest.mark.parametrize("name", ["paper-sfa", "paper-ffa", "pendulum"])
def test_presets_build_directly(name: str) -> None:
    # Every dataclass of a valid preset passes its own checks when rebuilt field by field.
    cfg = load_config(name)
    for obj in _instances(cfg):
        assert dataclasses.replace(obj) == obj


def _instances(cfg: ExperimentConfig) -> list[Any]:
    phases = list(cfg.curriculum.phases)
    changes = [ch for ph in phases for ch in ph.changes]
    agent = cfg.agent
    memories = [agent.actor, agent.critic, agent.model]
    return [cfg, cfg.env, agent, *memories, cfg.curriculum, *phases, *changes]


def _bad_value(check: Range, value: object) -> object:
    """A value of the field's type outside the declared range ``check``."""
    if isinstance(check, Int):
        return check.low - 1 if check.low is not None else check.high + 1  # type: ignore[operator]
    if isinstance(check, Real):
        if check.low is not None:
            return check.low if not check.low_inclusive else check.low - 1.0
        return check.high + 1.0 if check.high is not None else math.nan
    if isinstance(check, Choice | Name):
        return "" if isinstance(check, Name) else "bogus"
    if isinstance(check, Text | Flag):
        return 3
    if isinstance(check, Interval):
        return (1.0, 0.0)
    if isinstance(check, Instance):
        return "a table"
    if isinstance(check, Table):
        if check.keys is not None:
            return {"planner": 1}
        if check.entry is None:
            return "not a table"
        return {"x": _bad_value(check.entry, None)}
    if isinstance(check, Items):
        return () if check.non_empty else (_bad_value(check.item, None),)
    raise AssertionError(f"no bad value for {check!r}: add one")


_BASE = load_config("paper-ffa")
_CONFIGS = {
    MemoryConfig: _BASE.agent.actor,
    EnvConfig: _BASE.env,
    AgentConfig: _BASE.agent,
    VariableChange: _BASE.curriculum.phases[0].changes[1],
    PhaseConfig: _BASE.curriculum.phases[0],
    CurriculumConfig: _BASE.curriculum,
    ExperimentConfig: _BASE,
}
_RANGED = [
    pytest.param(cls, f, id=f"{cls.__name__}.{f.name}")
    for cls in _CONFIGS
    for f in dataclasses.fields(cls)
    if "range" in f.metadata
]


def test_every_field_declares_a_range() -> None:
    assert len(_RANGED) == sum(len(dataclasses.fields(cls)) for cls in _CONFIGS)


@pytest.mark.parametrize(("cls", "f"), _RANGED)
def test_dataclasses_refuse_values_outside_their_ranges(cls: type, f: dataclasses.Field) -> None:
    bad = _bad_value(f.metadata["range"], getattr(_CONFIGS[cls], f.name))
    with pytest.raises((ValueError, TypeError), match=rf"'{toml_key(f)}\b.*of {cls.__name__} must"):
        dataclasses.replace(_CONFIGS[cls], **{f.name: bad})


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: AgentConfig(**{**_fields(_BASE.agent), "gamma": 7.0}), r"'gamma'.*AgentConfig"),
        (lambda: MemoryConfig(k=-3, capacity=10, tolerance=0.0), r"'k' parameter of MemoryConfig"),
        (lambda: MemoryConfig(k=30, capacity=10, tolerance=0.0), r"<= 'capacity' \(10\)"),
        (
            lambda: VariableChange(op="add_action", variable="a2", method="clone"),
            r"'method'.*'gauss', 'zero' for an action",
        ),
        (
            lambda: VariableChange(op="add_action", variable="a2", key_space=True),
            r"'key_space' parameter of VariableChange",
        ),
        (
            lambda: CurriculumConfig(
                states=("z",),
                actions=("a1",),
                phases=(PhaseConfig("p", 3, changes=(VariableChange("remove_state", "z"),)),),
            ),
            r"'phases.0.changes' parameter of CurriculumConfig.*keep one state",
        ),
        (
            lambda: dataclasses.replace(
                _BASE, agent=dataclasses.replace(_BASE.agent, model=MemoryConfig(9, 20, 0.0))
            ),
            r"'curriculum.phases.0.k.model' parameter of ExperimentConfig.*capacity \(20\)",
        ),
    ],
)
def test_cross_field_rules_when_built_directly(build, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        build()


def _fields(obj: object) -> dict:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}  # type: ignore[arg-type]


def test_file_errors_name_the_file_and_the_table(tmp_path: Path) -> None:
    d = config_to_dict(load_config("paper-ffa"))
    d["agent"]["actor"]["tolerance"] = -1.0
    path = tmp_path / "mine.toml"
    path.write_text(tomli_w.dumps(d))
    with pytest.raises(
        ValueError, match=r"'tolerance' parameter of \[agent.actor\] of .*mine.toml"
    ):
        load_config(path)
    d["agent"]["actor"]["tolerance"] = 0.0
    d["agent"]["alpha"] = 1.0
    path.write_text(tomli_w.dumps(d))
    with pytest.raises(ValueError, match=r"Unknown configuration key 'agent.alpha' in .*mine.toml"):
        load_config(path)


def test_original_sfa_is_the_x0_of_the_original_tuning_script() -> None:
    """scripts/skopt_static_model.py's x0: memories 82/55 (x100), exploration 3 (+1 from 76),
    k 20/32/12, tolerances 1.8336910594205316e-05 and 1.6651259798120438e-06, alpha_a
    0.8019620350814548 and alpha_c 0.035751093142586697; the rest is paper-sfa's."""
    cfg, paper = load_config("original-sfa"), load_config("paper-sfa")
    ag = cfg.agent
    assert (ag.actor.capacity, ag.critic.capacity, ag.model.capacity) == (8200, 8200, 5500)
    assert (ag.actor.k, ag.critic.k, ag.model.k) == (20, 32, 12)
    assert ag.actor.tolerance == ag.critic.tolerance == 1.8336910594205316e-05
    assert ag.model.tolerance == 1.6651259798120438e-06
    assert (ag.alpha_actor, ag.alpha_critic) == (0.8019620350814548, 0.035751093142586697)
    assert (ag.gamma, ag.lambda_) == (0.9482052385222811, 0.7505569299945841)
    assert cfg.curriculum.exploration_interval == 3
    (phase,) = cfg.curriculum.phases
    assert (phase.start_episode, phase.exploration_interval, phase.changes) == (76, 4, ())
    assert cfg.curriculum.states == paper.curriculum.states
    assert cfg.curriculum.actions == paper.curriculum.actions
    for key in ("scales", "model_bounds", "model_inputs", "transition", "td_target", "max_age"):
        assert getattr(ag, key) == getattr(paper.agent, key), key
    assert cfg.env == paper.env


@pytest.mark.parametrize("name", ["ffa-3d", "ffa-3d-slow", "ffa-3d-calm"])
def test_the_3d_presets_end_with_the_same_variables(name: str) -> None:
    """A 3D FFA grows into exactly sfa-3d's variables (in memory order) over the same episodes."""
    ffa, sfa = load_config(name), load_config("sfa-3d")
    assert ffa.curriculum is not None and sfa.curriculum is not None
    states, actions = list(ffa.curriculum.states), list(ffa.curriculum.actions)
    for phase in ffa.curriculum.phases:
        for change in phase.changes:
            (states if change.is_state else actions).append(change.variable)
    assert (tuple(states), tuple(actions)) == (sfa.curriculum.states, sfa.curriculum.actions)
    assert ffa.episodes == sfa.episodes and ffa.env == sfa.env
    assert [(p.name, p.start_episode) for p in ffa.curriculum.phases] == [
        ("pitch", 76),
        ("roll", 151),
        ("yaw-rate", 226),
    ]


#: The agent settings the 3D presets take from their robust 2D counterparts.
ROBUST_KEYS = (
    "gamma",
    "lambda_",
    "alpha_critic",
    "max_age",
    "ridge",
    "max_condition",
    "actor_step_limit",
    "extrapolation",
    "weighting",
    "exploration_fraction",
    "initial_action_fraction",
    "transition",
    "td_target",
    "update_order",
    "model_inputs",
    "hold_freezes",
)


@pytest.mark.parametrize(
    ("name", "robust", "alpha_actor"),
    [
        ("ffa-3d", "flexhdp-ffa", None),
        ("ffa-3d-slow", "flexhdp-ffa", 0.3),
        ("ffa-3d-calm", "flexhdp-ffa", None),
        ("sfa-3d", "flexhdp-sfa", None),
    ],
)
def test_the_3d_presets_are_the_robust_agents(name: str, robust: str, alpha_actor) -> None:
    """The 3D agents are flexhdp-ffa's and flexhdp-sfa's (docs/environments.md); only the
    diagnostic ffa-3d-slow changes the actor's rate. Their first memories are the robust
    presets' too."""
    cfg, base = load_config(name), load_config(robust)
    assert cfg.agent is not None and base.agent is not None
    for key in ROBUST_KEYS:
        assert getattr(cfg.agent, key) == getattr(base.agent, key), key
    assert cfg.agent.alpha_actor == (base.agent.alpha_actor if alpha_actor is None else alpha_actor)
    for memory in ("actor", "critic", "model"):
        assert cfg.agent.memory(memory) == base.agent.memory(memory), memory
    # the 2D variables keep their scales; the new ones take their longitudinal twins'
    for variable, scale in base.agent.scales.items():
        assert cfg.agent.scales[variable] == scale, variable
