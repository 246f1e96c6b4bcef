"""Fixtures of the study tests."""

from __future__ import annotations

import pytest
from study_helpers import tiny_configs

from flexhdp.config import ExperimentConfig


@pytest.fixture
def configs() -> dict[str, ExperimentConfig]:
    """Tiny paper-sfa and paper-ffa configurations."""
    return tiny_configs()
