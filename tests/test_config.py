"""Configuration: round trips, overrides, lookups and validation errors (the presets' values are
in test_presets.py)."""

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


def _bad_int(check: Int) -> object:
    return check.low - 1 if check.low is not None else check.high + 1  # type: ignore[operator]


def _bad_real(check: Real) -> object:
    if check.low is not None:
        return check.low if not check.low_inclusive else check.low - 1.0
    return check.high + 1.0 if check.high is not None else math.nan


def _bad_table(check: Table) -> object:
    if check.keys is not None:
        return {"planner": 1}
    if check.entry is None:
        return "not a table"
    return {"x": _bad_value(check.entry, None)}


#: For each kind of declared range, a value of the field's type outside it.
_BAD_VALUES: dict[type, Any] = {
    Int: _bad_int,
    Real: _bad_real,
    Name: lambda check: "",
    Choice: lambda check: "bogus",
    Text: lambda check: 3,
    Flag: lambda check: 3,
    Interval: lambda check: (1.0, 0.0),
    Instance: lambda check: "a table",
    Table: _bad_table,
    Items: lambda check: () if check.non_empty else (_bad_value(check.item, None),),
}


def _bad_value(check: Range, value: object) -> object:
    """A value of the field's type outside the declared range ``check``."""
    for kind, bad in _BAD_VALUES.items():
        if isinstance(check, kind):
            return bad(check)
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
