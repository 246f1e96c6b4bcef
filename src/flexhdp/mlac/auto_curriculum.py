"""The automatic curriculum: the agent picks its own variables from a pool (paper Section VII).

Configured by ``[curriculum.auto]`` (:class:`flexhdp.config.AutoCurriculumConfig`) and the
starting variables of ``[curriculum]``, with no phases. Between episodes it:

1. **detects a stall** (:func:`flexhdp.mlac.stall.stall_test`): after ``warmup`` episodes with the
   current variables, Kendall's trend test on the last ``window`` returns;
2. **ranks the candidates**: each action, each state unit (a position with its rate where the
   plant model needs rates) and each action with a state unit, by the TD error's correlation with
   their variables (:mod:`flexhdp.mlac.relevance`), then larger candidates first (an action with
   what it acts on, before an action or an observation alone), then pool order;
3. **assesses them**:
   - ``"try"``: the agent at the stall is kept aside, and copies of it (``copy.deepcopy``: bit for
     bit the agent, its generator included) are each trained for ``try_episodes``: first the
     control, unchanged, then the best-ranked candidates not yet rejected, one at a time, each
     added to its copy, up to ``max_tries``. A try's score is the mean return of its last
     ``score_episodes``. The first candidate whose score beats the control's by more than
     ``margin`` times |control| goes on (forward selection); if none does, the control goes on
     and the candidates are rejected for good. Comparing with the control, not with the
     returns before the stall, credits a candidate only with what it adds to the learning that
     goes on anyway. The episodes of every try are episodes of the trial: they count in its
     budget and curves;
   - ``"td_correlation"``: the most relevant candidate is added for good, if its relevance is at
     least ``min_relevance``;
4. **forgets** (``forget = true``, with ``"try"``): at a stall, removing each unit the curriculum
   added is tried too; a removal that costs at most ``margin`` goes on before any addition.

An addition is applied as a phase (:func:`flexhdp.mlac.curriculum.apply_phase`), with the
table's ``k``, ``capacity``, exploration interval and hold episodes. Every decision goes into
:attr:`AutoCurriculum.decisions` as a :class:`~flexhdp.mlac.decision.Decision` (the trial's
``decisions.csv`` rows).
"""

from __future__ import annotations

import copy
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from flexhdp.config import AutoCurriculumConfig, CurriculumConfig, PhaseConfig, VariableChange
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.curriculum import apply_phase, check_names
from flexhdp.mlac.curriculum_protocol import EpisodePlan
from flexhdp.mlac.decision import Decision, active_label
from flexhdp.mlac.relevance import candidate_relevance, td_relevance
from flexhdp.mlac.settings import EpisodeSettings
from flexhdp.mlac.stall import stall_test
from flexhdp.mlac.task import TaskSpec

__all__ = ["AutoCurriculum"]


@dataclass(frozen=True)
class _Candidate:
    """A set of variables added (``add``) or removed together."""

    variables: tuple[str, ...]
    add: bool = True
    relevance: float = field(default=0.0, compare=False)

    @property
    def label(self) -> str:
        sign = "+" if self.add else "-"
        return "".join(sign + v for v in self.variables) or "control"


_CONTROL = _Candidate(())
"""The no-change try: the agent as it is, trained for as long as each candidate."""


@dataclass
class _Lineage:
    """What the agent in use carries besides itself; copied with it for a try, restored with it
    on a revert."""

    agent: MLACAgent
    exploration_interval: int
    returns: list[float] = field(default_factory=list)
    added: list[tuple[str, ...]] = field(default_factory=list)
    phase: int = 1
    since_change: int = 0

    def copy(self) -> _Lineage:
        # the task, its reward and the configuration are immutable: shared, not copied
        task, config = self.agent.task, self.agent.config
        memo = {id(task): task, id(task.reward_function): task.reward_function, id(config): config}
        return replace(
            self,
            agent=copy.deepcopy(self.agent, memo),
            returns=list(self.returns),
            added=list(self.added),
        )


class AutoCurriculum:
    """A curriculum that changes the agent's variables itself (module docstring); a
    :class:`~flexhdp.mlac.curriculum_protocol.CurriculumProtocol`.

    Parameters
    ----------
    config : CurriculumConfig
        With ``auto`` set and no phases; ``states`` and ``actions`` are the starting set.
    task : TaskSpec
        The task; every pool variable must exist and be inactive at the start.
    model_inputs : str
        ``agent.model_inputs``: with "rates" a position joins its rate in one unit.

    Raises
    ------
    ValueError
        If a pool variable does not exist in the environment or is active at the start.
    """

    records_steps = True

    def __init__(
        self, config: CurriculumConfig, task: TaskSpec, *, model_inputs: str = "rates"
    ) -> None:
        auto = config.auto
        if auto is None:
            raise ValueError("AutoCurriculum needs [curriculum.auto] (config.auto is None).")
        known = (*task.state_names, *task.action_names)
        check_names("The pool (curriculum.auto.pool)", list(auto.pool), known, "variable")
        check_names(
            "The initial phase (curriculum.states)", list(config.states), task.state_names, "state"
        )
        check_names(
            "The initial phase (curriculum.actions)",
            list(config.actions),
            task.action_names,
            "action",
        )
        for name in auto.pool:
            if name in config.states or name in config.actions:
                raise ValueError(
                    f"The pool (curriculum.auto.pool) holds {name!r}, which is active from the "
                    "start (curriculum.states / curriculum.actions); the pool lists candidates."
                )
        self.config = config
        self.auto: AutoCurriculumConfig = auto
        self.task = task
        self._pairs = model_inputs == "rates"
        self._j0 = config.exploration_interval
        self._lineage: _Lineage | None = None
        self._steps: deque[tuple[NDArray[np.float64], NDArray[np.float64]]] = deque(
            maxlen=auto.window
        )
        self._rejected: set[_Candidate] = set()
        self._stalled: dict[str, float] | None = None
        self._exhausted = False
        # a round of tries: the copy taken at the stall, the queue, the try in progress and the
        # (candidate, score, lineage) of each finished try, the control first
        self._snapshot: _Lineage | None = None
        self._queue: list[_Candidate] = []
        self._round: list[tuple[_Candidate, float, _Lineage]] = []
        self._trying: _Candidate | None = None
        self._try_left = 0
        self._try_returns: list[float] = []
        self._hold_until = 0
        self._decisions: list[Decision] = []

    # -- what the training loop reads ---------------------------------------------------------
    @property
    def states(self) -> tuple[str, ...]:
        """Active states in the first episode."""
        return self.config.states

    @property
    def actions(self) -> tuple[str, ...]:
        """Active actions in the first episode."""
        return self.config.actions

    @property
    def decisions(self) -> tuple[Decision, ...]:
        """Every decision so far."""
        return tuple(self._decisions)

    def phase_number(self, episode: int) -> int:
        """1 + the changes kept by the variable set in use (a try counts as one)."""
        return 1 if self._lineage is None else self._lineage.phase

    def exploration_interval(self, episode: int) -> int:
        """Exploration interval j of the variable set in use."""
        return self._j0 if self._lineage is None else self._lineage.exploration_interval

    def holds(self, episode: int) -> bool:
        """Whether the policy is held: the first ``hold_episodes`` of an addition."""
        return episode < self._hold_until

    # -- the decisions ------------------------------------------------------------------------
    def begin_episode(
        self, agent: MLACAgent, episode: int, rng: np.random.Generator, remaining: int
    ) -> EpisodePlan:
        """Act on the evidence so far before ``episode``; the plan names the agent to train.

        ``remaining`` is the number of episodes left, this one included: a try that could not
        finish is not started.
        """
        if self._lineage is None:
            self._lineage = _Lineage(agent, self._j0)
            self._log(episode, "start")
        if self._trying is not None and self._try_left == 0:
            self._finish_try(episode)
            if not self._decide(episode, final=not self._queue):
                if remaining >= self.auto.try_episodes:
                    self._start_try(episode, rng)
                else:
                    self._decide(episode, final=True)
        elif self._stalled is not None:
            evidence, self._stalled = self._stalled, None
            self._on_stall(episode, rng, remaining, evidence)
        agent = self._lineage.agent
        # the exploration fraction stays the agent's own
        settings = EpisodeSettings.of(
            agent.config,
            exploration_interval=self.exploration_interval(episode),
            hold=self.holds(episode),
            episode=episode,
            episodes=episode + remaining - 1,
        )
        return EpisodePlan(agent, settings, self.phase_number(episode))

    def end_episode(
        self,
        episode: int,
        episode_return: float,
        td_errors: NDArray[np.float64],
        states: NDArray[np.float64],
    ) -> None:
        """Record the episode's return and its steps' TD errors and (full) states."""
        lineage = self._lineage
        assert lineage is not None  # begin_episode ran
        lineage.returns.append(float(episode_return))
        lineage.since_change += 1
        self._steps.append((np.asarray(td_errors), np.asarray(states)))
        if self._trying is not None:
            self._try_returns.append(float(episode_return))
            self._try_left -= 1
            return
        a = self.auto
        if self._exhausted or lineage.since_change < max(a.warmup, a.window):
            return
        test = stall_test(lineage.returns[-a.window :], a.alpha)
        if test.stalled:
            self._stalled = {"tau": test.tau, "p_value": test.p_value}

    def _on_stall(
        self, episode: int, rng: np.random.Generator, remaining: int, evidence: dict[str, float]
    ) -> None:
        lineage = self._lineage
        assert lineage is not None
        a = self.auto
        baseline = float(np.mean(lineage.returns[-a.score_episodes :]))
        self._log(episode, "stall", None, baseline=baseline, **evidence)
        ranked = self._ranked()
        lineage.since_change = 0  # the next test waits a warmup, whatever is decided
        if a.assessment == "td_correlation":
            best = ranked[0] if ranked else None
            if best is None or best.relevance < a.min_relevance:
                self._log(episode, "none", baseline=baseline)
                self._exhausted = best is None
                return
            self._apply(lineage, best, episode, rng)
            self._log(episode, "add", best)
            return
        removals = [_Candidate(u, add=False) for u in lineage.added] if a.forget else []
        candidates = [*(c for c in removals if c not in self._rejected), *ranked[: a.max_tries]]
        # as many as the episodes left can try, after the control
        candidates = candidates[: max(remaining // a.try_episodes - 1, 0)]
        if not candidates:
            self._log(episode, "none", baseline=baseline)
            self._exhausted = True
            return
        # the control first: the agent as it is, trained for as long as each candidate
        self._queue = [_CONTROL, *candidates]
        self._snapshot, self._round = lineage, []
        self._start_try(episode, rng)

    def _start_try(self, episode: int, rng: np.random.Generator) -> None:
        assert self._snapshot is not None
        candidate = self._queue.pop(0)
        trial = self._snapshot.copy()
        if candidate != _CONTROL:
            self._apply(trial, candidate, episode, rng)
        else:
            self._hold_until = episode
        self._lineage, self._trying = trial, candidate
        self._try_left, self._try_returns = self.auto.try_episodes, []
        self._log(episode, "try", candidate)

    def _finish_try(self, episode: int) -> None:
        candidate, lineage = self._trying, self._lineage
        assert candidate is not None and lineage is not None
        score = float(np.mean(self._try_returns[-self.auto.score_episodes :]))
        control = self._round[0][1] if self._round else score
        self._log(episode, "tried", candidate, score=score, baseline=control)
        self._round.append((candidate, score, lineage))
        self._trying = None

    def _decide(self, episode: int, *, final: bool) -> bool:
        """After a try: keep the candidate just tried if a removal costs at most ``margin`` or an
        addition gains more than ``margin`` over the control; at the end of the round (``final``)
        go on with the control. Returns whether the round is over."""
        (_, control, kept), *tried = self._round
        if tried:
            candidate, score, lineage = tried[-1]
            slack = self.auto.margin * abs(control)
            if score > control + slack or (not candidate.add and score >= control - slack):
                self._lineage, self._snapshot, self._round = lineage, None, []
                self._log(episode, "keep", candidate, score=score, baseline=control)
                return True
        if not final:
            return False
        # the candidates of a round the control wins are not tried again
        self._rejected.update(c for c, _, _ in tried)
        self._lineage, self._snapshot, self._round = kept, None, []
        self._hold_until = episode
        self._log(episode, "revert", score=control, baseline=control)
        return True

    # -- candidates ---------------------------------------------------------------------------
    def _ranked(self) -> list[_Candidate]:
        """The additions not yet rejected, most relevant first, then larger, then pool order."""
        lineage = self._lineage
        assert lineage is not None
        agent = lineage.agent
        relevance = self._relevance()
        order = {name: i for i, name in enumerate(self.auto.pool)}
        out = []
        for variables in self._additions(agent.states, agent.actions):
            c = _Candidate(variables, relevance=candidate_relevance(relevance, variables))
            if _Candidate(variables) not in self._rejected:
                out.append(c)
        out.sort(key=lambda c: (-c.relevance, -len(c.variables), [order[v] for v in c.variables]))
        return out

    def _additions(self, states: Sequence[str], actions: Sequence[str]) -> list[tuple[str, ...]]:
        """Every action, state unit, and action with a state unit, from the inactive pool."""
        pool = [v for v in self.auto.pool if v not in states and v not in actions]
        new_actions = [(v,) for v in pool if v in self.task.action_names]
        units: list[tuple[str, ...]] = []
        for v in pool:
            if v not in self.task.state_names:
                continue
            rate = self.task.rate_of.get(v)
            if rate is None or not self._pairs or rate in states:  # a rate, or a state without one
                units.append((v,))
            elif rate in pool:
                units.append((v, rate))
        return [*units, *new_actions, *((a[0], *u) for a in new_actions for u in units)]

    def _relevance(self) -> dict[str, float]:
        if not self._steps:
            return {}
        deltas = np.concatenate([d for d, _ in self._steps])
        states = np.concatenate([s for _, s in self._steps])
        names = self.task.state_names
        values = {v: states[:, names.index(v)] for v in self.auto.pool if v in names}
        return td_relevance(deltas, values)

    def _apply(
        self, lineage: _Lineage, candidate: _Candidate, episode: int, rng: np.random.Generator
    ) -> None:
        """Add or remove ``candidate`` as a phase beginning with ``episode``."""
        a = self.auto
        changes = []
        for name in _in_order(candidate.variables, self.task):
            is_state = name in self.task.state_names
            kind = "state" if is_state else "action"
            if candidate.add:
                spread = a.spread_of(name, is_state=is_state)
                method = "clone" if is_state else "gauss"
                changes.append(
                    VariableChange(
                        op=f"add_{kind}",
                        variable=name,
                        method=method,
                        std=spread,
                        n_clones=a.n_clones,
                        key_space=is_state,
                    )
                )
            else:
                changes.append(VariableChange(op=f"remove_{kind}", variable=name))
        phase = PhaseConfig(
            name=f"auto-{lineage.phase + 1}",
            start_episode=episode,
            k=dict(a.k) if candidate.add else {},
            capacity=dict(a.capacity) if candidate.add else {},
            exploration_interval=a.exploration_interval,
            hold_episodes=a.hold_episodes,
            changes=tuple(changes),
        )
        apply_phase(lineage.agent, phase, rng, self.config.model_on_expansion)
        if candidate.add:
            lineage.added.append(candidate.variables)
        else:
            lineage.added.remove(candidate.variables)
        if a.exploration_interval is not None:
            lineage.exploration_interval = a.exploration_interval
        lineage.phase += 1
        lineage.since_change = 0
        self._hold_until = episode + a.hold_episodes

    def _log(
        self, episode: int, event: str, candidate: _Candidate | None = None, **facts: float
    ) -> None:
        lineage = self._lineage
        assert lineage is not None
        nan = float("nan")
        self._decisions.append(
            Decision(
                episode=int(episode),
                event=event,
                candidate="" if candidate is None else candidate.label,
                relevance=nan if candidate is None else candidate.relevance,
                score=facts.get("score", nan),
                baseline=facts.get("baseline", nan),
                tau=facts.get("tau", nan),
                p_value=facts.get("p_value", nan),
                active=active_label(lineage.agent.states, lineage.agent.actions),
            )
        )


def _in_order(variables: Sequence[str], task: TaskSpec) -> list[str]:
    """Actions first, then positions before their rates (the original's order of phase 2:
    a2, theta, thetadot); a removal takes the reverse."""
    actions = [v for v in variables if v in task.action_names]
    states = sorted(
        (v for v in variables if v in task.state_names), key=lambda v: v not in task.positions
    )
    return [*actions, *states]
