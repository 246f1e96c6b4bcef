"""The shipped presets: the paper's Tables 1-2, the original implementation, the pendulum and
the 3D curricula."""

from __future__ import annotations

import math

import pytest

from flexhdp.config import list_presets, load_config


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


def test_pendulum_values() -> None:
    a = load_config("pendulum").agent
    assert (a.gamma, a.lambda_, a.alpha_actor, a.alpha_critic) == (0.97, 0.65, 0.05, 0.3)
    assert (a.actor.k, a.critic.k, a.model.k) == (25, 15, 10)
    assert (a.actor.capacity, a.critic.capacity, a.model.capacity) == (2000, 2000, 100)
    assert math.isinf(a.max_age)
    assert a.scales == {"theta": 1.0, "thetadot": 10.0, "u": 1.0}
    assert a.periodic == {"theta": 2 * math.pi}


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
