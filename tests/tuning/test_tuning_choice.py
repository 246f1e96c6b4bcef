"""'choice' parameters: a named setting searched as a categorical (the robustness switches)."""

from __future__ import annotations

import pytest

from flexhdp.config import load_config
from flexhdp.tuning import Parameter, SearchSpace, load_space, tune_function
from flexhdp.tuning.optimiser import (
    optimiser_random_state,
    propose_expected_improvement,
    propose_random,
)

SWITCH = """
[[parameter]]
key = "agent.extrapolation"
type = "choice"
choices = ["linear", "nearest"]
"""


def _space_file(tmp_path, body: str):
    path = tmp_path / "space.toml"
    path.write_text(body, encoding="utf-8")
    return path


def _switch(*choices: str, name: str = "s", key: str = "agent.extrapolation") -> Parameter:
    return Parameter(name, (key,), 0, len(choices) - 1, "choice", choices=choices)


def test_toml_round_trip_coordinates_and_literal(tmp_path):
    space = load_space(_space_file(tmp_path, SWITCH))
    (p,) = space.parameters
    assert p.is_choice and p.choices == ("linear", "nearest") and (p.low, p.high) == (0, 1)
    assert SearchSpace.from_dict(space.to_dict()) == space
    assert "low" not in space.to_dict()["parameter"][0]
    # The coordinate is the index; rounding and clipping map any coordinate to a setting.
    assert p.to_coordinate("nearest") == 1.0
    assert [p.to_value(u) for u in (-3.0, 0.4, 0.6, 7.0)] == [
        "linear",
        "linear",
        "nearest",
        "nearest",
    ]
    assert p.literal("nearest") == '"nearest"'
    assert p.check_value("linear") == "linear"
    with pytest.raises(ValueError, match=r"'agent.extrapolation'.*one of \['linear', 'nearest'\]"):
        p.check_value("cubic")


def test_applied_to_a_config_and_read_back_from_it():
    config = load_config("paper-ffa")
    space = SearchSpace((_switch("linear", "nearest"),))
    space.validate_for(config)
    assert space.values_in(config) == {"s": "linear"}
    tuned = space.apply(config, {"s": "nearest"})
    assert tuned.agent.extrapolation == "nearest"
    assert space.values_in(tuned) == {"s": "nearest"}


def test_validation_names_the_parameter_for_a_bad_setting_or_key():
    config = load_config("paper-ffa")
    with pytest.raises(ValueError, match=r"'agent.extrapolation' of search-space parameter 's'"):
        SearchSpace((_switch("linear", "cubic"),)).validate_for(config)
    with pytest.raises(TypeError, match=r"'type' parameter of .* 's' must be 'float'"):
        SearchSpace((_switch("a", "b", key="agent.alpha_actor"),)).validate_for(config)
    # A numeric parameter on a switch's key says what the key holds.
    with pytest.raises(TypeError, match=r"'type' parameter of .* 'x' must be 'choice'"):
        SearchSpace((Parameter("x", ("agent.extrapolation",), 0.0, 1.0),)).validate_for(config)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ('type="choice"\nchoices=["linear"]', r"'choices'.*at least two distinct"),
        ('type="choice"\nchoices=["a", "a"]', r"'choices'.*at least two distinct"),
        ('type="choice"\nchoices=["a", 3]', r"'choices'.*at least two distinct"),
        ('type="choice"\nchoices="linear"', r"must give its settings as 'choices', a list"),
        ('type="choice"', r"must give its settings as 'choices'"),
        ('type="choice"\nchoices=["a", "b"]\nlow=0\nhigh=1', r"takes 'choices', not 'low'"),
        ('type="choice"\nchoices=["a", "b"]\nlog=true', r"takes 'choices', not 'log'"),
        ('low=0.0\nhigh=1.0\nchoices=["a", "b"]', r"takes 'choices' only with type = 'choice'"),
    ],
)
def test_bad_choice_tables_fail_with_the_parameter_named(tmp_path, body, match):
    path = _space_file(tmp_path, '[[parameter]]\nkey = "agent.extrapolation"\n' + body + "\n")
    with pytest.raises((ValueError, TypeError), match=match):
        load_space(path)


def test_a_choice_must_span_exactly_its_indices():
    with pytest.raises(ValueError, match=r"index bounds \(0, 1\)"):
        Parameter("s", ("k",), 0, 2, "choice", choices=("a", "b"))
    with pytest.raises(ValueError, match=r"no choices unless type = 'choice'"):
        Parameter("s", ("k",), 0.0, 1.0, choices=("a", "b"))


def test_random_proposals_reach_every_setting_of_a_three_way_choice():
    space = SearchSpace((_switch("a", "b", "c"), Parameter("x", ("x",), 0.0, 1.0)))
    drawn = {propose_random(space, optimiser_random_state(3, i))["s"] for i in range(30)}
    assert drawn == {"a", "b", "c"}


def test_a_repeated_proposal_is_replaced_on_a_choice_only_space():
    space = SearchSpace((_switch("a", "b", "c"),))
    observed = [{"s": "a"}, {"s": "b"}]
    seen = {
        propose_expected_improvement(space, observed, [-1.0, 0.0], optimiser_random_state(0, i))[
            "s"
        ]
        for i in range(6)
    }
    assert "c" in seen


@pytest.mark.slow  # 45 proposals with Gaussian-process fits: 15-40 s
def test_expected_improvement_finds_the_better_setting(tmp_path):
    """The objective is 1 higher on setting 'b' of three, plus a smooth term in x.

    After 5 random evaluations, expected improvement should spend most of the next 10 on 'b'.
    The proposals run through a Gaussian-process fit whose last bits differ across CPUs, so the
    count is asserted over 3 seeds with a margin. Measured (seeds 1000-1019, 20 runs): 'b' in
    7 of the 10 in 2 runs, 8 in 6, 9 in 6, 10 in 6 (mean 8.8). The 3 runs' total has mean 26
    and standard deviation about 1.7; the assertion, at least 18 of 30, is 5 deviations below.
    Random search totals Binomial(30, 1/3), mean 10, and reaches 18 with probability 0.003, so
    the test shows that the process has learnt which setting is better, with no order among
    the settings. Any 'b' beats any other setting, so the best is 'b' once one 'b' is tried.
    """

    def objective(params):
        return (1.0 if params["s"] == "b" else 0.0) - (params["x"] - 0.3) ** 2

    space = SearchSpace((_switch("a", "b", "c"), Parameter("x", ("x",), 0.0, 1.0)))
    total = 0
    for seed in range(3):
        result = tune_function(
            objective, space, tmp_path / str(seed), evaluations=15, initial=5, seed=seed
        )
        total += [r.params["s"] for r in result.records[5:]].count("b")
        assert result.best.params["s"] == "b"
    assert total >= 18
