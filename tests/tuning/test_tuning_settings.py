"""TuningSettings: one record of a tuning run's settings, checked when built."""

from __future__ import annotations

import pytest

from flexhdp.config import load_config
from flexhdp.tuning import ObjectiveSpec, TuningSettings, default_space
from flexhdp.tuning.tuner import history_settings


@pytest.mark.parametrize(
    ("field", "value", "error", "expected"),
    [
        ("evaluations", 0, ValueError, "an int >= 1"),
        ("initial", -1, ValueError, "an int >= 0"),
        ("trials", 0, ValueError, "an int >= 1"),
        ("seed", -3, ValueError, "an int >= 0"),
        ("xi", -0.1, ValueError, ">= 0"),
        ("warp", "log", ValueError, "one of"),
        ("objective", "return", TypeError, "an ObjectiveSpec"),
        ("use_start", 1, TypeError, "a bool"),
    ],
)
def test_a_bad_setting_is_named_when_the_record_is_built(field, value, error, expected) -> None:
    with pytest.raises(error, match=rf"'{field}' parameter of TuningSettings must be.*{expected}"):
        TuningSettings(**{field: value})


def test_the_history_records_what_the_objective_values_depend_on() -> None:
    config, space = load_config("paper-ffa"), default_space("paper-ffa")
    base = history_settings(config, space, TuningSettings(seed=3, trials=2))
    assert (base["seed"], base["trials"], base["initial"], base["xi"]) == (3, 2, 5, 0.01)
    assert base["start"] == space.values_in(config) and "warp" not in base
    # the budget and where the trials run are not in it: a run may be extended or moved
    elsewhere = TuningSettings(seed=3, trials=2, evaluations=99, n_jobs=1, backend="dask")
    assert history_settings(config, space, elsewhere) == base
    objective = ObjectiveSpec(window=5)
    other = history_settings(config, space, TuningSettings(seed=3, trials=2, objective=objective))
    assert other["objective"] == objective.to_dict() != base["objective"]
    assert history_settings(config, space, TuningSettings(use_start=False))["start"] is None
