"""The shared parameter checks: what each accepts, what it returns, and the message it raises."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexhdp import _validation as v

OWNER = "Thing"


def _message(param: str, expected: str, got: str) -> str:
    return f"The '{param}' parameter of {OWNER} must be {expected}. Got {got} instead."


@pytest.mark.parametrize(
    ("value", "kwargs", "exc", "expected"),
    [
        (0, {"low": 1}, ValueError, "an int >= 1"),
        (11, {"low": 1, "high": 10}, ValueError, "an int >= 1 and <= 10"),
        (True, {"low": 0}, TypeError, "an int >= 0"),
        (1.0, {}, TypeError, "an int"),
    ],
)
def test_check_int_rejects(value: object, kwargs: dict, exc: type, expected: str) -> None:
    with pytest.raises(exc) as info:
        v.check_int(value, "k", OWNER, **kwargs)
    assert str(info.value) == _message("k", expected, repr(value))


def test_check_int_returns_python_ints() -> None:
    out = v.check_int(np.int64(3), "k", OWNER, low=1, high=3)
    assert out == 3 and type(out) is int


@pytest.mark.parametrize(
    ("value", "kwargs", "exc", "expected"),
    [
        (math.nan, {}, ValueError, "a finite real number"),
        (math.inf, {}, ValueError, "a finite real number"),
        (math.nan, {"allow_inf": True}, ValueError, "a real number (not NaN)"),
        (0.0, {"low": 0.0, "low_inclusive": False}, ValueError, "a finite real number > 0"),
        (-0.5, {"low": 0.0}, ValueError, "a finite real number >= 0"),
        (1.0, {"high": 1.0, "high_inclusive": False}, ValueError, "a finite real number < 1"),
        (2.0, {"low": 0.0, "high": 1.0}, ValueError, "a finite real number >= 0 and <= 1"),
        (True, {}, TypeError, "a finite real number"),
        ("0.1", {}, TypeError, "a finite real number"),
    ],
)
def test_check_real_rejects(value: object, kwargs: dict, exc: type, expected: str) -> None:
    with pytest.raises(exc) as info:
        v.check_real(value, "dt", OWNER, **kwargs)
    assert str(info.value) == _message("dt", expected, repr(value))


@pytest.mark.parametrize(
    ("value", "kwargs"),
    [
        (0.0, {"low": 0.0}),
        (1.0, {"high": 1.0}),
        (math.inf, {"allow_inf": True, "low": 0.0}),
        (np.float32(0.5), {"low": 0.0, "high": 1.0}),
        (3, {}),
    ],
)
def test_check_real_accepts_the_bounds(value: object, kwargs: dict) -> None:
    out = v.check_real(value, "dt", OWNER, **kwargs)
    assert type(out) is float and out == float(value)  # type: ignore[arg-type]


def test_choice_bool_name_instance_generator() -> None:
    assert v.check_choice("a", "mode", OWNER, ("a", "b")) == "a"
    with pytest.raises(ValueError, match=r"must be one of 'a', 'b'\. Got 'c' instead"):
        v.check_choice("c", "mode", OWNER, ("a", "b"))
    assert v.check_bool(np.bool_(True), "flag", OWNER) is True
    with pytest.raises(TypeError, match=r"'flag' parameter of Thing must be a bool\. Got 1"):
        v.check_bool(1, "flag", OWNER)
    with pytest.raises(TypeError, match=r"a non-empty str\. Got '' instead"):
        v.check_name("", "name", OWNER)
    with pytest.raises(TypeError, match=r"must be an int or float\. Got 'x' instead"):
        v.check_instance("x", "n", OWNER, (int, float))
    rng = np.random.default_rng(0)
    assert v.check_generator(rng, "rng", OWNER) is rng
    with pytest.raises(TypeError, match=r"a numpy\.random\.Generator\. Got RandomState"):
        v.check_generator(np.random.RandomState(0), "rng", OWNER)


def test_check_array() -> None:
    out = v.check_array([[1.0, 2.0]], "x", OWNER, (-1, 2))
    assert out.dtype == np.float64 and out.shape == (1, 2)
    with pytest.raises(ValueError, match=r"shape \(n, 3\)\. Got shape \(1, 2\) instead"):
        v.check_array([[1.0, 2.0]], "x", OWNER, (-1, 3))
    with pytest.raises(ValueError, match="with finite entries"):
        v.check_array([1.0, math.inf], "x", OWNER, (2,))
    assert v.check_array([1.0, math.inf], "x", OWNER, (2,), allow_inf=True)[1] == math.inf
    with pytest.raises(ValueError, match="with entries >= 0"):
        v.check_array([1.0, -1.0], "x", OWNER, (2,), nonnegative=True)
    with pytest.raises(ValueError, match=r"Got an array of shape \(20,\) instead"):
        v.check_array(np.full(20, math.nan), "x", OWNER, (20,))


def test_check_vector_copies_and_refuses_empty() -> None:
    given = np.ones(3)
    out = v.check_vector(given, "w", OWNER, size=3)
    out[0] = 5.0
    assert given[0] == 1.0
    with pytest.raises(ValueError, match="non-empty"):
        v.check_vector([], "w", OWNER)


def test_reject_unknown_lists_the_valid_keywords() -> None:
    v.reject_unknown({"a": 1}, "make", ("a", "b"))
    with pytest.raises(
        TypeError, match=r"unexpected keyword argument 'c'\. Valid arguments are: a, b"
    ):
        v.reject_unknown({"c": 1}, "make", ("b", "a"))
