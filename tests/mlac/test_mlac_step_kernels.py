"""The critic's and the actor's compiled step against the LLR's own methods.

:func:`flexhdp.mlac.learning.learn_values` and :func:`~flexhdp.mlac.learning.update_actor` run
steps 4, 6, 7, 9, 10 and 12 in one compiled call each (:mod:`flexhdp.mlac.step_kernels`). The
reference here is the same step written with the LLR's public methods (query, reset_age, add,
set_traces, update_by_traces, update, age, decay_traces) on a copy of the same memory. Both run
the same compiled kernels on the same arrays, and the step's remaining arithmetic is one IEEE
operation at a time, so the two agree exactly, sample for sample, over a few hundred steps that
include rejected insertions, the first k samples and the tolerance rule.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from flexhdp.llr import LLR, Rule, records
from flexhdp.llr.records import memory_view
from flexhdp.mlac.equations import actor_increment, policy_gradient
from flexhdp.mlac.learning import learn_values, update_actor
from flexhdp.mlac.step import StepContext

GAMMA, ALPHA_CR, ALPHA_AC, TRACE_DECAY, DT = 0.97, 0.3, 0.2, 0.6, 0.02


def _critic(n: int = 0) -> LLR:
    llr = LLR(
        2,
        1,
        k=6,
        capacity=500,
        scales=[1.0, 0.5],
        tolerance=0.4,
        traces=True,
        output_bounds=[[-50.0, 10.0]],
    )
    rng = np.random.default_rng(1)
    while len(llr) < n:
        x = rng.normal(size=2)
        llr.add(x, [-(x @ x)], rule=Rule.TOLERANCE)
    return llr


def _actor(n: int) -> LLR:
    llr = LLR(
        2,
        2,
        k=5,
        capacity=500,
        scales=[1.0, 0.5],
        tolerance=0.4,
        output_bounds=[[-1.0, 1.0], [-0.5, 0.5]],
    )
    rng = np.random.default_rng(2)
    while len(llr) < n:
        x = rng.normal(size=2)
        llr.add(x, [0.3 * x[0], -0.1 * x[1]], rule=Rule.TOLERANCE)
    return llr


def _critic_by_methods(
    llr: LLR, s: np.ndarray, s_hat: np.ndarray, target: np.ndarray | None, r: float
) -> tuple[float, np.ndarray]:
    q_cr = llr.query(s)
    llr.reset_age(q_cr.indices)
    q_next = llr.query(s_hat)
    v_next = q_next.value[0] if target is None else llr.query(target).value[0]
    delta = r + GAMMA * v_next - q_cr.value[0]
    visited = q_cr.indices
    if llr.add(s, q_cr.value, q_cr, rule=Rule.TOLERANCE):
        visited = np.append(visited, len(llr) - 1)
    llr.set_traces(visited, 1.0)
    if len(llr) >= llr.k:
        llr.update_by_traces(ALPHA_CR * delta)
    llr.age(DT)
    llr.decay_traces(TRACE_DECAY)
    return delta, q_next.jacobian[0]


def _same(a: LLR, b: LLR) -> None:
    assert len(a) == len(b)
    for field in ("inputs", "outputs", "ages", "traces"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


@pytest.mark.parametrize("with_target", [False, True])
@pytest.mark.parametrize("n", [0, 40])
def test_the_critic_step_is_the_llr_methods_in_order(n: int, with_target: bool) -> None:
    kernel, methods = _critic(n), _critic(n)
    rng = np.random.default_rng(10 + n)
    added = 0
    for t in range(300):
        if t % 100 == 0:
            kernel.clear_traces()
            methods.clear_traces()
        s = rng.normal(size=2)
        s_hat = s + rng.normal(0.0, 0.1, size=2)
        target = s_hat + rng.normal(0.0, 0.05, size=2) if with_target else None
        r = float(-(s @ s))
        before = len(kernel)
        delta, dv = learn_values(kernel, s, s_hat, target, r, GAMMA, ALPHA_CR, TRACE_DECAY, DT)
        added += len(kernel) - before
        expected_delta, expected_dv = _critic_by_methods(methods, s, s_hat, target, r)
        assert delta == expected_delta
        np.testing.assert_array_equal(dv, expected_dv)
        _same(kernel, methods)
    # the steps exercised both outcomes of the tolerance rule
    assert 0 < added < 300


def _context(actor: LLR, s: np.ndarray) -> StepContext:
    q = actor.query(s)
    return StepContext(s, q.value, s, q.value, q, None)  # type: ignore[arg-type]


@pytest.mark.parametrize("bound", [np.inf, 0.01])
def test_the_actor_step_is_the_llr_methods_in_order(bound: float) -> None:
    kernel, methods = _actor(30), _actor(30)
    rng = np.random.default_rng(20)
    limit = np.full(2, bound)
    for t in range(300):
        s = rng.normal(size=2)
        g_reward, g_value, g_model = rng.normal(size=2), rng.normal(size=3), rng.normal(size=(3, 2))
        dt = DT if t % 2 else 0.0  # the imagined steps do not age the actor
        update_actor(
            kernel, _context(kernel, s), g_reward, GAMMA, g_value, g_model, ALPHA_AC, limit, dt
        )
        q = methods.query(s)
        g = policy_gradient(g_reward, GAMMA, g_value, g_model)
        increment = actor_increment(ALPHA_AC, g, limit)
        methods.update(q.indices, increment)
        methods.add(s, q.value + increment, q, rule=Rule.TOLERANCE)
        if dt:
            methods.age(dt)
        _same(kernel, methods)
    assert len(kernel) > 30


def _snapshot(llr: LLR) -> tuple[Any, ...]:
    return (len(llr), llr.outputs.copy(), llr.ages.copy(), llr.traces.copy())


@pytest.mark.parametrize(
    ("where", "param"),
    [("s", "'s_t'"), ("s_hat", '"s_hat\'"'), ("target", "'TD target'")],
)
def test_a_non_finite_state_changes_nothing_and_is_named(where: str, param: str) -> None:
    critic = _critic(40)
    before = _snapshot(critic)
    arrays = {"s": np.zeros(2), "s_hat": np.zeros(2), "target": np.zeros(2)}
    arrays[where] = np.array([np.nan, 0.0])
    with pytest.raises(ValueError, match=rf"{param} parameter of MLACAgent.learn must be finite"):
        learn_values(
            critic,
            arrays["s"],
            arrays["s_hat"],
            arrays["target"],
            -1.0,
            GAMMA,
            ALPHA_CR,
            TRACE_DECAY,
            DT,
        )
    after = _snapshot(critic)
    assert after[0] == before[0]
    for a, b in zip(after[1:], before[1:], strict=True):
        np.testing.assert_array_equal(a, b)


def _unbounded_update(actor: LLR, ctx: StepContext, g_reward: np.ndarray) -> None:
    # the actor's step with only the reward's gradient term and no step limit
    update_actor(
        actor, ctx, g_reward, GAMMA, np.zeros(3), np.zeros((3, 2)), ALPHA_AC, np.full(2, np.inf), DT
    )


def test_a_non_finite_gradient_changes_nothing() -> None:
    actor = _actor(30)
    s = np.array([0.1, 0.2])
    ctx = _context(actor, s)
    before = _snapshot(actor)
    with pytest.raises(ValueError, match=r"'update' parameter of MLACAgent.learn must be finite"):
        _unbounded_update(actor, ctx, np.array([np.nan, 0.0]))
    assert len(actor) == before[0]
    np.testing.assert_array_equal(actor.outputs, before[1])
    np.testing.assert_array_equal(actor.ages, before[2])


def test_a_context_from_before_the_memory_changed_is_refused() -> None:
    actor = _actor(30)
    ctx = _context(actor, np.array([0.1, 0.2]))
    actor.purge(np.random.default_rng(0), max_age=0.0)  # every sample goes
    with pytest.raises(ValueError, match=r"'step' parameter of MLACAgent.learn"):
        _unbounded_update(actor, ctx, np.zeros(2))
    assert len(actor) == 0


def test_every_slot_of_the_memory_view_holds_its_field() -> None:
    fields = {
        "samples": "VIEW_SAMPLES",
        "index": "VIEW_INDEX",
        "count": "VIEW_COUNT",
        "fmap": "VIEW_MAP",
        "fit": "VIEW_FIT",
        "insert": "VIEW_INSERT",
        "bounds": "VIEW_BOUNDS",
        "traces": "VIEW_TRACES",
        "is_live": "VIEW_IS_LIVE",
        "live": "VIEW_LIVE",
        "n_live": "VIEW_N_LIVE",
    }
    marks = {name: object() for name in fields}
    view = memory_view(**marks)  # type: ignore[arg-type]
    assert len(view) == len(fields)
    for name, slot in fields.items():
        assert view[getattr(records, slot)] is marks[name], name


def test_the_kernel_view_is_the_memory_itself() -> None:
    critic = _critic(40)
    view = critic.kernel_view()
    mem = critic._mem
    assert view[records.VIEW_COUNT] == len(critic) == 40
    assert view[records.VIEW_SAMPLES][records.ARR_Y] is mem.y
    assert view[records.VIEW_TRACES] is mem.traces
    assert view[records.VIEW_FIT] is critic._fit_settings
    # a free slot at the count, so that the kernel may write the new sample there
    assert mem.ages.shape[0] > len(critic)
