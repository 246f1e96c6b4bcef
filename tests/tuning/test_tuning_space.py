"""Search spaces: schema, coordinates, default spaces and bad input (before any training)."""

from __future__ import annotations

import math

import pytest

from flexhdp.config import apply_overrides, config_to_dict, load_config
from flexhdp.tuning import Parameter, SearchSpace, default_space, list_default_spaces, load_space


def _space_file(tmp_path, body: str):
    path = tmp_path / "space.toml"
    path.write_text(body, encoding="utf-8")
    return path


def test_default_spaces_exist_for_both_paper_presets_and_contain_table_2():
    assert {"paper-sfa", "paper-ffa"} <= set(list_default_spaces())
    for preset in list_default_spaces():
        space = default_space(preset)
        config = load_config(preset)
        if config.is_baseline:
            continue  # the baselines' spaces start at explicit SB3 defaults: tests/baselines/
        space.validate_for(config)
        start = space.values_in(config)
        # The preset's own (tabulated) values lie inside its default space.
        assert start is not None, preset
        assert start["alpha_actor"] == config.agent.alpha_actor


def test_shared_parameters_have_the_same_candidate_set_for_both_agents():
    sfa, ffa = default_space("paper-sfa"), default_space("paper-ffa")
    for name in ("alpha_actor", "alpha_critic", "tolerance_actor_critic", "tolerance_model"):
        assert sfa[name].to_dict() == ffa[name].to_dict()
    assert (sfa["k_actor"].low, sfa["k_actor"].high) == (
        ffa["k_actor_2"].low,
        ffa["k_actor_2"].high,
    )


def test_ffa_space_reaches_every_phase_two_value():
    space, config = default_space("paper-ffa"), load_config("paper-ffa")
    params = space.values_in(config)
    params.update(k_actor_2=11, capacity_actor_critic_2=4000, std_thetadot=0.5)
    tuned = config_to_dict(space.apply(config, params))
    phase = tuned["curriculum"]["phases"][0]
    assert phase["k"]["actor"] == 11
    assert phase["changes"][2]["capacity"] == {"actor": 4000, "critic": 4000, "model": 6500}
    assert phase["changes"][2]["std"] == 0.5


def test_toml_round_trip_and_single_key_name_default(tmp_path):
    path = _space_file(
        tmp_path,
        """
description = "two"
[[parameter]]
key = "agent.alpha_actor"
low = 1e-3
high = 1
log = true
[[parameter]]
name = "k_ac"
keys = ["agent.actor.k", "agent.critic.k"]
type = "int"
low = 5
high = 40
""",
    )
    space = load_space(path)
    assert space.names == ("agent.alpha_actor", "k_ac")
    assert space["agent.alpha_actor"].high == 1.0 and isinstance(
        space["agent.alpha_actor"].high, float
    )
    assert SearchSpace.from_dict(space.to_dict()) == space
    assert space.overrides({"agent.alpha_actor": 0.5, "k_ac": 7}) == [
        "agent.alpha_actor=0.5",
        "agent.actor.k=7",
        "agent.critic.k=7",
    ]


def test_coordinates_log_scale_and_integer_rounding():
    lr = Parameter("lr", ("agent.alpha_actor",), 1e-3, 1.0, log=True)
    assert lr.bounds == (-3.0, 0.0)
    assert lr.to_value(-1.0) == pytest.approx(0.1)
    assert lr.to_value(0.0) == 1.0  # clipped exactly onto the bound
    cap = Parameter("cap", ("agent.actor.capacity",), 100, 10000, "int", log=True)
    value = cap.to_value(math.log10(1234.4))
    assert value == 1234 and isinstance(value, int)
    assert cap.to_value(5.0) == 10000
    k = Parameter("k", ("agent.actor.k",), 5, 40, "int")
    assert k.is_library_int and not cap.is_library_int
    assert k.to_value(7.6) == 8


def test_default_space_by_name_through_load_space():
    assert load_space("paper-sfa") == default_space("paper-sfa")
    # given by name: the message lists the names there are, not "give one with --space"
    with pytest.raises(FileNotFoundError, match="Got 'nope' instead, which is neither") as exc:
        load_space("nope")
    assert "paper-sfa" in str(exc.value) and "give one with --space" not in str(exc.value)


@pytest.mark.parametrize(
    ("body", "error", "match"),
    [
        # empty and inverted bounds
        (
            'key="agent.alpha_actor"\nlow=0.5\nhigh=0.5',
            ValueError,
            r"'high' parameter of search-space parameter 'agent.alpha_actor' must be greater "
            r"than its 'low' bound 0.5",
        ),
        (
            'key="agent.alpha_actor"\nlow=0.9\nhigh=0.1',
            ValueError,
            r"greater than its 'low' bound 0.9. Got 0.1",
        ),
        # wrong bound types
        (
            'name="k"\nkey="agent.actor.k"\ntype="int"\nlow=5.5\nhigh=9',
            TypeError,
            r"'low' parameter of search-space parameter 'k' must be an int. Got 5.5",
        ),
        (
            'key="agent.alpha_actor"\nlow="small"\nhigh=1.0',
            TypeError,
            r"'low' parameter .* real number.*'small'",
        ),
        ('key="agent.alpha_actor"\nlow=0.1\nhigh=1.0\ntype="real"', ValueError, r"'type'.*'real'"),
        # log scale with non-positive bounds
        (
            'name="lr"\nkey="agent.alpha_actor"\nlow=0.0\nhigh=1.0\nlog=true',
            ValueError,
            r"'low' parameter of search-space parameter 'lr' must be > 0 on a log scale",
        ),
        # schema mistakes
        ('key="agent.alpha_actor"\nlow=0.1\nhihg=1.0', ValueError, r"did you mean 'high'"),
        (
            'keys=["agent.actor.k","agent.critic.k"]\ntype="int"\nlow=1\nhigh=9',
            ValueError,
            r"must therefore have a 'name'",
        ),
        ("low=0.1\nhigh=1.0", ValueError, r"'key' or 'keys'"),
    ],
)
def test_bad_parameter_tables_fail_with_the_parameter_named(tmp_path, body, error, match):
    path = _space_file(tmp_path, "[[parameter]]\n" + body + "\n")
    with pytest.raises(error, match=match):
        load_space(path)


def test_duplicate_names_and_keys_are_rejected():
    p = Parameter("a", ("agent.alpha_actor",), 0.1, 1.0)
    with pytest.raises(ValueError, match="name of search-space parameter 'a' must be unique"):
        SearchSpace((p, Parameter("a", ("agent.alpha_critic",), 0.1, 1.0)))
    with pytest.raises(
        ValueError, match=r"key 'agent\.alpha_actor' .* already set by parameter 'a'"
    ):
        SearchSpace((p, Parameter("b", ("agent.alpha_actor",), 0.1, 1.0)))
    with pytest.raises(ValueError, match="at least one"):
        SearchSpace.from_dict({"parameter": []})


def test_space_files_name_unknown_fields_and_bad_toml(tmp_path):
    table = '[[parameter]]\nkey = "agent.alpha_actor"\nlow = 0.1\nhigh = 1.0\n'
    typo = _space_file(tmp_path, 'descripton = "lr"\n' + table)
    with pytest.raises(
        ValueError, match=r"unknown field\(s\) 'descripton' \(did you mean 'description'"
    ):
        load_space(typo)
    broken = _space_file(tmp_path, table + "log = \n")
    with pytest.raises(ValueError, match=r"search space 'space.toml' is not valid TOML"):
        load_space(broken)


def test_validation_against_the_config_names_parameter_and_key():
    config = load_config("paper-sfa")
    unknown = SearchSpace((Parameter("lr", ("agent.alpha_actr",), 0.1, 1.0),))
    with pytest.raises(
        ValueError, match=r"'agent.alpha_actr' of search-space parameter 'lr'.*alpha_actor"
    ):
        unknown.validate_for(config)
    int_for_float = SearchSpace((Parameter("lr", ("agent.alpha_actor",), 1, 5, "int"),))
    with pytest.raises(TypeError, match=r"'type' parameter of .* 'lr' must be 'float'.*Got 'int'"):
        int_for_float.validate_for(config)
    float_for_int = SearchSpace((Parameter("k", ("agent.actor.k",), 5.0, 30.0),))
    with pytest.raises(TypeError, match=r"'type' parameter of .* 'k' must be 'int'.*Got 'float'"):
        float_for_int.validate_for(config)
    # A bound the config's own validation rejects (k larger than the memory's capacity).
    too_big = SearchSpace((Parameter("k", ("agent.model.k",), 5, 99999, "int"),))
    with pytest.raises(ValueError, match=r"'k' cannot be set to 99999"):
        too_big.validate_for(config)
    # The SFA has no curriculum phases: FFA phase keys do not exist in it.
    with pytest.raises(ValueError, match=r"k_actor_2"):
        default_space("paper-ffa").validate_for(config)


def test_values_in_is_none_when_the_config_lies_outside_the_space():
    space = default_space("paper-sfa")
    config = apply_overrides(load_config("paper-sfa"), ["agent.actor.capacity=5000"])
    assert space.values_in(config) is None  # tied actor/critic capacities differ
    with pytest.raises(
        ValueError,
        match=r"'k_actor' parameter of the search space must be an int in \[10, 30\]\. Got 3",
    ):
        space.check_params({**space.values_in(load_config("paper-sfa")), "k_actor": 3})
