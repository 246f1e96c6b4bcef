"""run_trial, start_trial, check_config and make_from_config: clear errors for what is not a
configuration."""

from __future__ import annotations

import numpy as np
import pytest

from flexhdp.config import apply_overrides, config_to_dict, load_config
from flexhdp.envs import make_from_config
from flexhdp.mlac import Curriculum, MLACAgent, TaskSpec
from flexhdp.training import run_trial, train
from flexhdp.trial_state import check_config, start_trial


@pytest.mark.parametrize("function", [run_trial, start_trial, check_config])
def test_a_dict_is_not_a_configuration(function) -> None:
    cfg = config_to_dict(load_config("paper-ffa"))
    args = (cfg, np.random.SeedSequence(0)) if function is not check_config else (cfg,)
    with pytest.raises(TypeError, match=rf"'config' parameter of {function.__name__} must be an "):
        function(*args)
    with pytest.raises(TypeError, match=r"config_from_dict\)\. Got dict instead\."):
        function(*args)


@pytest.mark.parametrize("table", [{"id": "flexhdp/Quadrotor2D-v0"}, load_config("paper-ffa")])
def test_make_from_config_takes_an_env_table(table) -> None:
    with pytest.raises(TypeError, match=r"'env' parameter of make_from_config must be a "):
        make_from_config(table)


def test_an_unknown_env_id_names_env_id() -> None:
    cfg = apply_overrides(load_config("paper-ffa"), ['env.id="Nope-v0"'])
    with pytest.raises(ValueError, match=r"^The 'env.id' parameter .*Got 'Nope-v0' instead"):
        run_trial(cfg, np.random.SeedSequence(0))


@pytest.mark.parametrize(
    ("override", "error", "match"),
    [
        ('env.id="Nope-v0"', ValueError, r"'env.id'"),
        ("env.kwargs.bogus=1", TypeError, r"unexpected keyword argument 'bogus'"),
        ('curriculum.states=["x", "wobble"]', ValueError, r"'wobble' does not exist"),
    ],
)
def test_check_config_raises_what_a_trial_would_raise_at_its_start(override, error, match):
    with pytest.raises(error, match=match):
        check_config(apply_overrides(load_config("paper-ffa"), [override]))


def test_check_config_returns_the_task() -> None:
    task = check_config(load_config("pendulum"))
    assert task.state_names == ("theta", "thetadot") and task.dt == pytest.approx(0.03)


def test_train_checks_episodes_and_the_curriculum_task() -> None:
    cfg = load_config("pendulum")
    env = make_from_config(cfg.env)
    task = TaskSpec.from_env(env)
    rng = np.random.default_rng(0)
    cur = Curriculum(cfg.curriculum, task)
    agent = MLACAgent(task, cfg.agent, cur.states, cur.actions, rng)
    with pytest.raises(ValueError, match=r"^The 'episodes' parameter of train must be an int >= 1"):
        train(agent, env, cur, 0, rng)
    ffa = load_config("paper-ffa")
    quad = TaskSpec.from_env(make_from_config(ffa.env))
    with pytest.raises(ValueError, match=r"^The 'curriculum' parameter of train must be built for"):
        train(agent, env, Curriculum(ffa.curriculum, quad), 1, rng)
