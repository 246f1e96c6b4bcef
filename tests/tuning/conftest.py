"""Fixtures of the tuning tests."""

from __future__ import annotations

import pytest
from tuning_helpers import TINY_FFA, TINY_SFA

from flexhdp.config import apply_overrides, load_config
from flexhdp.tuning import Parameter, SearchSpace


@pytest.fixture
def synthetic_space() -> SearchSpace:
    """x1 float, x2 int, x3 float on a log scale."""
    return SearchSpace(
        (
            Parameter("x1", ("x1",), -5.0, 10.0),
            Parameter("x2", ("x2",), 0, 15, "int"),
            Parameter("x3", ("x3",), 1e-5, 1e-1, log=True),
        )
    )


@pytest.fixture
def tiny_ffa():
    return apply_overrides(load_config("paper-ffa"), TINY_FFA)


@pytest.fixture
def tiny_sfa():
    return apply_overrides(load_config("paper-sfa"), TINY_SFA)
