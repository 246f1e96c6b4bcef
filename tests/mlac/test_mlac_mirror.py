"""Learning from the plant's mirror image (``agent.mirror_states``, flexhdp.mlac.mirror).

The agent of the hand-worked step (test_mlac_agent: the double integrator, whose dynamics and
reward are the same under (p, v, u) -> (-p, -v, -u)), learning one real step with and without
the mirror, so that what the mirror adds is seen sample by sample against an imagined step at
the reflected state taken by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _mlac_helpers import double_integrator, make_task, memory_arrays
from test_mlac_agent import S_T, filled_agent

from flexhdp.config import apply_overrides, config_from_dict, config_to_dict, load_config
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.imagination import imagined_step
from flexhdp.mlac.settings import EpisodeSettings
from flexhdp.training import run_trial

MIRROR = ("p", "v")


def _step(agent: MLACAgent, s_t: np.ndarray = S_T) -> None:
    ctx = agent.act(s_t)
    agent.learn(ctx, ctx.action, double_integrator(s_t, ctx.action))


def _assert_same(a: MLACAgent, b: MLACAgent) -> None:
    left, right = memory_arrays(a), memory_arrays(b)
    assert left.keys() == right.keys()
    for key, value in left.items():
        np.testing.assert_array_equal(right[key], value, err_msg=key)


def test_left_out_or_empty_is_no_mirror_and_leaves_the_dict_form_alone() -> None:
    assert filled_agent()._mirror is None
    assert filled_agent(mirror_states=())._mirror is None
    assert "mirror_states" not in config_to_dict(load_config("flexhdp-pendulum-any-start"))["agent"]


def test_the_mirror_is_one_imagined_step_at_the_reflected_state() -> None:
    mirrored, by_hand = filled_agent(mirror_states=MIRROR), filled_agent()
    _step(mirrored)
    _step(by_hand)
    # p and v negated; w, which the reflection leaves alone, keeps s_t's value
    s_full = np.array([-S_T[0], -S_T[1], S_T[2]])
    v = by_hand._vars
    imagined_step(by_hand, v, s_full, s_full[v.s_idx], True, True)
    _assert_same(by_hand, mirrored)
    # and it did learn: the critic gained the reflected state's sample
    plain = filled_agent()
    _step(plain)
    assert len(mirrored.critic) == len(plain.critic) + 1
    assert np.any(np.all(np.isclose(mirrored.critic.inputs, s_full[:2]), axis=1))


def test_the_reflected_state_wraps_a_periodic_state() -> None:
    agent = filled_agent(mirror_states=MIRROR, periodic={"p": 2.0 * math.pi})
    assert agent._mirror is not None
    for p, expected in ((-math.pi, -math.pi), (2.8, -2.8), (-3.0, 3.0)):
        ctx = agent.act(np.array([p, 0.5, 0.7]))
        s_full, s = agent._mirror.state(ctx)
        np.testing.assert_array_equal(s_full, [expected, -0.5, 0.7])
        np.testing.assert_array_equal(s, [expected, -0.5])
        assert ctx.state[0] == p  # the step's own state is not touched


def test_nothing_is_mirrored_while_a_hold_freezes_actor_and_critic() -> None:
    mirrored, plain = filled_agent(mirror_states=MIRROR), filled_agent()
    for agent in (mirrored, plain):
        agent.begin_episode(EpisodeSettings(2, 0.3, hold=True))
        _step(agent)
    _assert_same(plain, mirrored)


def test_nothing_is_mirrored_before_the_memories_hold_k_samples() -> None:
    task = make_task()
    mirrored = MLACAgent(
        task, filled_agent(mirror_states=MIRROR).config, ["p", "v"], ["u"], np.random.default_rng(0)
    )
    plain = MLACAgent(task, filled_agent().config, ["p", "v"], ["u"], np.random.default_rng(0))
    for agent in (mirrored, plain):
        _step(agent)
    _assert_same(plain, mirrored)


@pytest.mark.parametrize(
    ("value", "message"),
    [('["theta", "theta"]', "without repeated names"), ('"theta"', "mirror_states")],
)
def test_bad_mirror_states_are_refused_when_read(value: str, message: str) -> None:
    with pytest.raises((TypeError, ValueError), match=message):
        apply_overrides(load_config("flexhdp-pendulum-any-start"), [f"agent.mirror_states={value}"])


def test_a_mirror_state_the_task_lacks_is_refused_before_any_step() -> None:
    config = apply_overrides(
        load_config("flexhdp-pendulum-any-start"), ['agent.mirror_states=["theta", "phi"]']
    )
    with pytest.raises(ValueError, match=r"agent\.mirror_states(.|\n)*'phi'"):
        run_trial(config, np.random.SeedSequence(0))


def test_a_pendulum_trial_learns_from_the_mirror() -> None:
    base = apply_overrides(load_config("flexhdp-pendulum-any-start"), ["episodes=4"])
    mirrored = apply_overrides(base, ['agent.mirror_states=["theta", "thetadot"]'])
    a = run_trial(base, np.random.SeedSequence(5))
    b = run_trial(mirrored, np.random.SeedSequence(5))
    assert b.memory_sizes["critic"][-1] > a.memory_sizes["critic"][-1]
    assert not np.array_equal(a.returns, b.returns)


def test_mirror_states_round_trip_through_the_dict_form() -> None:
    cfg = apply_overrides(
        load_config("flexhdp-pendulum-any-start"), ['agent.mirror_states=["theta", "thetadot"]']
    )
    d = config_to_dict(cfg)
    assert d["agent"]["mirror_states"] == ["theta", "thetadot"]
    assert config_from_dict(d) == cfg


def test_nothing_is_mirrored_while_no_active_state_is_reflected() -> None:
    """A reflection of inactive states only leaves the active state as it is: no second update
    from s_t. Once a reflected state is active, the mirror learns."""
    only_w, plain = filled_agent(mirror_states=("w",)), filled_agent()
    for agent in (only_w, plain):
        _step(agent)
    _assert_same(plain, only_w)
    one_of_two = filled_agent(mirror_states=("v", "w"))
    _step(one_of_two)
    assert len(one_of_two.critic) == len(plain.critic) + 1
