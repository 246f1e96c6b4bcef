"""flexhdp.experiment.check_run: the one function of every check before a run trains or writes."""

from __future__ import annotations

import math

import pytest
from study_helpers import tiny_configs

from flexhdp.config import apply_overrides
from flexhdp.experiment import check_run, run_study
from flexhdp.experiment import parallel as _parallel


def test_it_returns_each_agents_control_step():
    dts = check_run(tiny_configs(), owner="run_study")
    assert set(dts) == {"paper-sfa", "paper-ffa"} and all(
        math.isclose(d, 0.02) for d in dts.values()
    )


@pytest.mark.parametrize(
    ("value", "exc"), [(float("nan"), ValueError), (float("inf"), ValueError), (True, ValueError)]
)
def test_thresholds_must_be_finite_returns(value, exc):
    with pytest.raises(exc, match=r"The 'threshold' parameter of report must be a finite real"):
        check_run(thresholds=[-300.0, value], owner="report")
    assert check_run(thresholds=[-300, -1000.5], owner="report") == {}


def test_an_objective_state_the_env_lacks_is_named():
    configs = {"paper-sfa": tiny_configs()["paper-sfa"]}
    assert check_run(configs, owner="tune", states=("z", "theta"))
    with pytest.raises(ValueError, match=r"'state' parameter .* must be one of .*'wobble'"):
        check_run(configs, owner="tune", states=("wobble",))


def test_agent_names_and_configs_are_checked_with_the_owner_named():
    with pytest.raises(ValueError, match=r"'configs' parameter of tune .* agent names"):
        check_run({"bad name": tiny_configs()["paper-sfa"]}, owner="tune")
    with pytest.raises(TypeError, match=r"'configs' parameter of tune"):
        check_run({"a": object()}, owner="tune")  # type: ignore[dict-item]
    bad = apply_overrides(tiny_configs()["paper-ffa"], ["env.kwargs.bogus=1"])
    with pytest.raises(TypeError, match=r"Agent 'x': .*'bogus'"):
        check_run({"x": bad}, owner="tune")


def test_an_unreachable_scheduler_is_found_before_anything_is_written(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(_parallel, "SCHEDULER_TIMEOUT_S", 1)
    out = tmp_path / "out"
    with pytest.raises(ConnectionError, match=r"tcp://127\.0\.0\.1:1"):
        run_study(
            tiny_configs(),
            out,
            trials=1,
            root_seed=0,
            backend="dask",
            scheduler="tcp://127.0.0.1:1",
        )
    assert not out.exists()
