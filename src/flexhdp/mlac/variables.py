"""The agent's active variables as data: index masks into the task's state and action vectors.

The flexible agent (paper Section IV.A) learns over a subset of the environment's variables, and
its memories gain and lose dimensions between episodes. Which variables are active is therefore
not a branch on the phase but index arrays into the full state and action, with the constants
the step needs per active variable (action limits and spreads, the plant model's inputs, periodic
states, the saturation of the predicted increment). :class:`ActiveVariables` holds them for one
variable set; the agent builds a new one whenever the curriculum changes the set.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import fail
from flexhdp.config import AgentConfig
from flexhdp.mlac.task import TaskSpec

__all__ = [
    "ActiveVariables",
    "NextStateArrays",
    "action_bounds",
    "check_active",
    "check_inactive",
    "check_known",
    "check_variables",
    "fit_options",
    "model_states",
    "model_states_of",
    "scales",
]

_OWNER = "MLACAgent"

#: :meth:`ActiveVariables.next_state_arrays`: increment_low, increment_high, p_idx, p_len and
#: p_low, what s_hat's clip and wrap need.
NextStateArrays = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.float64],
]


def check_known(name: str, known: Sequence[str], param: str, kind: str) -> None:
    """Raise ``ValueError`` unless ``name`` is one of the environment's ``kind`` names ``known``."""
    if name not in known:
        fail(param, _OWNER, f"one of the environment's {kind}s ({', '.join(known)})", name)


def check_inactive(name: str, known: Sequence[str], active: Sequence[str], method: str) -> None:
    """Raise ``ValueError`` unless ``name`` is in ``known`` but not ``active`` (``method`` is the
    agent's add_state or add_action, whose kind of variable it names)."""
    kind = method.removeprefix("add_")
    check_known(name, known, "name", kind)
    if name in active:
        expected = f"an inactive {kind} (active: {', '.join(active)})"
        fail("name", f"{_OWNER}.{method}", expected, name)


def check_active(name: str, active: Sequence[str], method: str) -> None:
    """Raise ``ValueError`` unless ``name`` is ``active`` (``method``: remove_state or
    remove_action)."""
    if name not in active:
        expected = f"an active {method.removeprefix('remove_')} ({', '.join(active)})"
        fail("name", f"{_OWNER}.{method}", expected, name)


def check_variables(
    task: TaskSpec, config: AgentConfig, states: Sequence[str], actions: Sequence[str]
) -> None:
    """Raise ``ValueError`` if the active variables, or the scaled, periodic, bounded or
    mirrored variables of ``config``, name a variable the task lacks."""
    for name in states:
        check_known(name, task.state_names, "states", "state")
    for name in actions:
        check_known(name, task.action_names, "actions", "action")
    for name in config.scales:
        check_known(name, (*task.state_names, *task.action_names), "agent.scales", "variable")
    for name in config.periodic:
        check_known(name, task.state_names, "agent.periodic", "state")
    for name in config.model_bounds:
        check_known(name, task.state_names, "agent.model_bounds", "state")
    for name in config.model_positions or ():
        check_known(name, sorted(task.positions), "agent.model_positions", "position")
    for name in config.mirror_states or ():
        check_known(name, task.state_names, "agent.mirror_states", "state")


def scales(config: AgentConfig, names: Sequence[str]) -> NDArray[np.float64]:
    """The key scales w of ``names`` (paper Table 1); every active variable needs one."""
    missing = [n for n in names if n not in config.scales]
    if missing:
        fail(
            "agent.scales",
            _OWNER,
            f"a scale for every active variable (none for {', '.join(missing)})",
            dict(config.scales),
        )
    return np.array([config.scales[n] for n in names], dtype=np.float64)


def fit_options(config: AgentConfig) -> dict[str, Any]:
    """The local-fit settings every memory shares, as :class:`flexhdp.llr.LLR` keywords."""
    return {
        "ridge": config.ridge,
        "weighting": config.weighting,
        "extrapolation": config.extrapolation,
        "max_condition": config.max_condition,
    }


def action_bounds(task: TaskSpec, actions: Sequence[str]) -> NDArray[np.float64]:
    """The limits of ``actions``, shape (n, 2): one [low, high] row per action."""
    idx = [task.action_names.index(n) for n in actions]
    return np.stack([task.action_low[idx], task.action_high[idx]], axis=1)


def model_states(
    states: Sequence[str],
    task: TaskSpec,
    model_inputs: str,
    positions: Collection[str] | None = None,
) -> list[str]:
    """The active states that are plant-model inputs, in their order: all of them
    (``model_inputs == "states"``), the rates (``"rates"``, the incremental model of Section
    III.C), or the rates and every position whose rate is inactive (``"rates_and_unpaired"``,
    one-by-one addition: the model is not blind to a position whose rate it does not see).
    With "rates" or "rates_and_unpaired" the model also takes each active state named in
    ``positions`` (``agent.model_positions``: the attitudes a plant's forces depend on)."""
    if model_inputs == "states":
        return list(states)
    extra = positions or ()
    if model_inputs == "rates_and_unpaired":
        return [
            n
            for n in states
            if n not in task.positions or task.rate_of[n] not in states or n in extra
        ]
    return [n for n in states if n not in task.positions or n in extra]


def model_states_of(states: Sequence[str], task: TaskSpec, config: AgentConfig) -> list[str]:
    """:func:`model_states` by ``config``'s ``model_inputs`` and ``model_positions``."""
    return model_states(states, task, config.model_inputs, config.model_positions)


@dataclass(frozen=True, eq=False, slots=True)
class ActiveVariables:
    """Index masks and per-variable constants of one active variable set.

    Built by :meth:`of`; every array is an index into, or a constant over, the active variables
    in the order the memories use.
    """

    states: tuple[str, ...]
    actions: tuple[str, ...]
    #: Indices of the active states / actions / plant-model input states in the full vectors.
    s_idx: NDArray[np.int64]
    a_idx: NDArray[np.int64]
    m_idx: NDArray[np.int64]
    #: Number of plant-model input states (the action inputs follow them).
    n_model_states: int
    #: Active action limits, their centre and half range, and the spread of the random initial
    #: action (a fraction of the half range; the exploration's fraction may change by phase).
    a_low: NDArray[np.float64]
    a_high: NDArray[np.float64]
    a_center: NDArray[np.float64]
    a_half: NDArray[np.float64]
    sigma_init: NDArray[np.float64]
    #: The full action vector with every action 0 (inactive actions are sent as 0).
    zero_action: NDArray[np.float64]
    #: A plant-model input of the right length, copied per query.
    x_template: NDArray[np.float64]
    #: Positions among the active states of the periodic ones, their periods and lower ends.
    p_idx: NDArray[np.int64]
    p_len: NDArray[np.float64]
    p_low: NDArray[np.float64]
    #: Whether any active state's predicted increment is saturated, and to what.
    bounded: bool
    increment_low: NDArray[np.float64]
    increment_high: NDArray[np.float64]
    #: The bound of the actor step per action (``actor_step_limit`` times the half range), inf
    #: where it is unbounded (eq. 12 as the paper writes it).
    step_bound: NDArray[np.float64]

    @classmethod
    def of(
        cls, task: TaskSpec, config: AgentConfig, states: Sequence[str], actions: Sequence[str]
    ) -> ActiveVariables:
        """The masks of ``states`` and ``actions`` (names of ``task``'s variables)."""
        s_idx = np.array([task.state_names.index(n) for n in states], dtype=np.int64)
        a_idx = np.array([task.action_names.index(n) for n in actions], dtype=np.int64)
        m_names = model_states_of(states, task, config)
        m_idx = np.array([task.state_names.index(n) for n in m_names], dtype=np.int64)
        low = task.action_low[a_idx]
        high = task.action_high[a_idx]
        half = 0.5 * (high - low)
        periodic = config.periodic
        p_idx = np.array([i for i, n in enumerate(states) if n in periodic], dtype=np.int64)
        bounds = config.model_bounds
        unbounded = (-np.inf, np.inf)
        return cls(
            states=tuple(states),
            actions=tuple(actions),
            s_idx=s_idx,
            a_idx=a_idx,
            m_idx=m_idx,
            n_model_states=int(m_idx.shape[0]),
            a_low=low,
            a_high=high,
            a_center=0.5 * (low + high),
            a_half=half,
            sigma_init=config.initial_action_fraction * half,
            zero_action=np.zeros(len(task.action_names)),
            x_template=np.empty(m_idx.shape[0] + a_idx.shape[0]),
            p_idx=p_idx,
            p_len=np.array([periodic[states[i]] for i in p_idx]),
            p_low=np.array([-0.5 * periodic[states[i]] for i in p_idx]),
            bounded=any(n in bounds for n in states),
            increment_low=np.array([bounds.get(n, unbounded)[0] for n in states]),
            increment_high=np.array([bounds.get(n, unbounded)[1] for n in states]),
            step_bound=(
                config.actor_step_limit * half
                if config.actor_step_limit < np.inf
                else np.full(half.shape[0], np.inf)
            ),
        )

    def full_action(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        """The full action vector with the active actions ``a`` and every other action 0."""
        a_full = self.zero_action.copy()
        a_full[self.a_idx] = a
        return a_full

    def model_input(self, s_t: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        """The plant model's input: the model input states of the full ``s_t``, then ``a``."""
        x = self.x_template.copy()
        n_m = self.n_model_states
        x[:n_m] = s_t[self.m_idx]
        x[n_m:] = a
        return x

    def wrap(self, d: NDArray[np.float64]) -> NDArray[np.float64]:
        """Periodic entries of ``d`` (active states or their differences) wrapped in place to
        [-period/2, period/2), the range the environment reports."""
        if self.p_idx.shape[0]:
            i = self.p_idx
            d[i] = np.mod(d[i] - self.p_low, self.p_len) + self.p_low
        return d

    def next_state_arrays(self) -> NextStateArrays:
        """What a compiled :meth:`next_state` takes
        (:func:`~flexhdp.mlac.step_kernels.next_state_kernel`): the increment's bounds (+-inf where
        unbounded), then the periodic states' positions, periods and lower ends."""
        return (self.increment_low, self.increment_high, self.p_idx, self.p_len, self.p_low)

    def next_state(
        self, s: NDArray[np.float64], increment: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """s_hat' = s + the predicted ``increment``, the increment saturated to
        ``config.model_bounds`` (the original's state-bound quirk), the result wrapped."""
        if self.bounded:
            # np.minimum/np.maximum: np.clip costs several microseconds on tiny arrays
            increment = np.maximum(np.minimum(increment, self.increment_high), self.increment_low)
        return self.wrap(s + increment)
