"""The scripted curriculum of the agent's variables (paper Section IV): its phases and the
structural changes each phase makes, each dataclass checking its own values when built.

A change names a variable of the environment; whether that variable exists is checked when a
trial is built (:mod:`flexhdp.mlac.curriculum`). Which variables are active before each change
is followed here once (:func:`track_change`), for the phases' own checks and for the curriculum
that applies them. The automatic curriculum's table is :mod:`flexhdp.config.auto_curriculum`.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, InitVar, dataclass, field

from flexhdp._validation import fail
from flexhdp.config._ranges import (
    Choice,
    Flag,
    Instance,
    Int,
    Items,
    Name,
    Real,
    Table,
    Text,
    check_fields,
    ranged,
)
from flexhdp.config.auto_curriculum import AutoCurriculumConfig
from flexhdp.config.schema import MEMORY_NAMES

__all__ = [
    "ACTION_METHODS",
    "CHANGE_OPS",
    "MODEL_EXPANSIONS",
    "STATE_METHODS",
    "CurriculumConfig",
    "PhaseConfig",
    "VariableChange",
    "track_change",
]

CHANGE_OPS = ("add_state", "add_action", "remove_state", "remove_action")
STATE_METHODS = ("clone", "gauss", "zero")
ACTION_METHODS = ("gauss", "zero")
#: What the plant model does with its samples when a variable is added
#: (:mod:`flexhdp.mlac.model_expansion`).
MODEL_EXPANSIONS = ("empty", "neutral", "clone")

_NONNEGATIVE = Real(low=0.0)
_MEMORY_SIZES = Table(Int(low=1), keys=MEMORY_NAMES)


@dataclass(frozen=True)
class VariableChange:
    """One structural change of the agent's variable set (paper Section IV.A).

    Parameters
    ----------
    op : {"add_state", "add_action", "remove_state", "remove_action"}
        What to do with ``variable``.
    variable : str
        A state or action name of the environment.
    method : {"", "clone", "gauss", "zero"}
        How existing actor and critic samples get a value for a new variable ("": "clone" for a
        state, "gauss" for an action): "clone" replaces
        every sample by ``n_clones`` copies with the new input ~ N(mean, std^2) (states only),
        "gauss" draws one value per sample, "zero" sets it to 0. A new action output of the
        actor uses "gauss" or "zero".
    mean, std : float
        Parameters of the Gaussian for "clone" and "gauss", in the variable's SI unit (or in key
        units with ``key_space``).
    key_space : bool
        States only: ``mean`` and ``std`` are in key space (key = x / w, w the variable's scale),
        as the original implementation draws the new key column directly; the physical spread is
        then ``std * w`` (Table 2's sigma_theta 0.106 is 0.244 rad with w = 2.3018). False: in
        the SI unit (the paper's text). See docs/fidelity.md.
    n_clones : int
        Copies per sample for "clone" (also of the plant model's samples with the curriculum's
        ``model_on_expansion = "clone"``).
    capacity : dict of str to int
        Capacities N_max set just before this change (used by the purge that follows it).
    empty_model : bool
        Empty the plant model before the change (Section IV.B: its samples are ground truth, so
        they cannot be given invented values of a new variable). If False the plant model gains
        the new input and output with value 0. The curriculum's ``model_on_expansion``, where
        set, decides for an addition instead.
    purge : bool
        Purge all three memories right after the change (the original code does).
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[agent] of paper-ffa.toml", when loaded).
    """

    op: str = field(metadata=ranged(Choice(CHANGE_OPS)))
    variable: str = field(metadata=ranged(Name()))
    method: str = field(default="", metadata=ranged(Text()))
    mean: float = field(default=0.0, metadata=ranged(Real()))
    std: float = field(default=1.0, metadata=ranged(_NONNEGATIVE))
    n_clones: int = field(default=3, metadata=ranged(Int(low=1)))
    key_space: bool = field(default=False, metadata=ranged(Flag()))
    capacity: dict[str, int] = field(default_factory=dict, metadata=ranged(_MEMORY_SIZES))
    empty_model: bool = field(default=True, metadata=ranged(Flag()))
    purge: bool = field(default=True, metadata=ranged(Flag()))
    _: KW_ONLY
    owner: InitVar[str] = "VariableChange"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
        methods = STATE_METHODS if self.is_state else ACTION_METHODS
        if self.method not in ("", *methods):
            kind = "a state" if self.is_state else "an action"
            expected = f"one of '', {', '.join(map(repr, methods))} for {kind}"
            fail("method", owner, expected, self.method)
        if self.key_space and self.op != "add_state":
            fail("key_space", owner, "false except on add_state (the spread of a new input)", True)

    @property
    def is_state(self) -> bool:
        """Whether the change adds or removes a state (else an action)."""
        return self.op.endswith("_state")


@dataclass(frozen=True)
class PhaseConfig:
    """One phase of the curriculum, applied before episode ``start_episode`` runs.

    The order of application reproduces the original code (spec section 5.3): first ``k``,
    ``capacity`` and ``tolerance``; then each of ``changes`` in order (set its capacities, apply
    it, purge); then traces are cleared. ``exploration_interval`` (j) holds from this phase on,
    and the policy is held for ``hold_episodes`` episodes.

    Parameters
    ----------
    name : str
    start_episode : int
        1-based episode before which the phase is applied.
    k, capacity, tolerance : dict of str to int, int and float
        New values of the memories named ("actor", "critic", "model").
    exploration_interval : int or None
        j from this phase on (None: unchanged).
    hold_episodes : int
        Episodes for which the policy is held after the phase is applied.
    changes : tuple of VariableChange
    exploration_fraction : float or None
        The exploration's standard deviation as a fraction of each action's limit from this
        phase on (None: unchanged; the agent's ``exploration_fraction`` until a phase sets one).
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[curriculum.phases.0] of paper-ffa.toml", when
        loaded).
    """

    name: str = field(metadata=ranged(Name()))
    start_episode: int = field(metadata=ranged(Int(low=1)))
    k: dict[str, int] = field(default_factory=dict, metadata=ranged(_MEMORY_SIZES))
    capacity: dict[str, int] = field(default_factory=dict, metadata=ranged(_MEMORY_SIZES))
    tolerance: dict[str, float] = field(
        default_factory=dict, metadata=ranged(Table(_NONNEGATIVE, keys=MEMORY_NAMES))
    )
    exploration_interval: int | None = field(
        default=None, metadata=ranged(Int(low=1, optional=True))
    )
    hold_episodes: int = field(default=0, metadata=ranged(Int(low=0)))
    changes: tuple[VariableChange, ...] = field(
        default=(), metadata=ranged(Items(Instance(VariableChange)))
    )
    exploration_fraction: float | None = field(
        default=None, metadata=ranged(Real(low=0.0, optional=True))
    )
    _: KW_ONLY
    owner: InitVar[str] = "PhaseConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)


@dataclass(frozen=True)
class CurriculumConfig:
    """The active variables at the start and the phases that change them (Sections IV and V.C).

    Parameters
    ----------
    states, actions : tuple of str
        Active state and action names in the first episode, in the order the memories use.
    exploration_interval : int
        j of Section V.D in the first phase: every j-th step is perturbed.
    phases : tuple of PhaseConfig
        Later phases, by increasing ``start_episode``.
    model_on_expansion : {None, "empty", "neutral", "clone"}
        What the plant model does with its samples at every addition of a variable. None (the
        key left out, as in every preset): each change's ``empty_model`` decides, emptied by
        default (Section IV.B). "empty": emptied. "neutral": the samples stay and gain the new
        input and output at 0. "clone": the samples stay; where the model gains an input, each
        becomes ``n_clones`` copies with the new input ~ N(mean, std^2) of the change, as the
        actor and critic; a new output is 0. Other than None it overrides ``empty_model`` of
        every addition (removals keep their ``empty_model``). Left out when None, so the dict
        form and a study's fingerprint are what they were before the key existed.
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[agent] of paper-ffa.toml", when loaded).
    """

    states: tuple[str, ...] = field(metadata=ranged(Items(Name(), non_empty=True, distinct=True)))
    actions: tuple[str, ...] = field(metadata=ranged(Items(Name(), non_empty=True, distinct=True)))
    exploration_interval: int = field(default=2, metadata=ranged(Int(low=1)))
    phases: tuple[PhaseConfig, ...] = field(
        default=(), metadata=ranged(Items(Instance(PhaseConfig)))
    )
    model_on_expansion: str | None = field(
        default=None, metadata=ranged(Choice(MODEL_EXPANSIONS, optional=True))
    )
    auto: AutoCurriculumConfig | None = field(
        default=None, metadata=ranged(Instance(AutoCurriculumConfig, optional=True))
    )
    _: KW_ONLY
    owner: InitVar[str] = "CurriculumConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
        if self.auto is not None and self.phases:
            expected = "no phases with [curriculum.auto] (it changes the variables itself)"
            fail("phases", owner, expected, [ph.name for ph in self.phases])
        active = {"state": list(self.states), "action": list(self.actions)}
        previous = 0
        for i, ph in enumerate(self.phases):
            if ph.start_episode <= previous:
                fail(
                    f"phases.{i}.start_episode",
                    owner,
                    f"an int > {previous} (phases start at increasing episodes)",
                    ph.start_episode,
                )
            previous = ph.start_episode
            for j, ch in enumerate(ph.changes):
                track_change(active, ch, f"phases.{i}.changes.{j}.variable", owner, ph.name)
                if self.model_on_expansion == "clone":
                    _check_model_spread(ch, f"phases.{i}.changes.{j}.std", owner)
            for kind, names in active.items():
                if not names:
                    done = [f"{ch.op} {ch.variable}" for ch in ph.changes]
                    fail(f"phases.{i}.changes", owner, f"changes that keep one {kind} active", done)


def track_change(
    active: dict[str, list[str]], ch: VariableChange, param: str, owner: str, phase: str
) -> None:
    """Add or remove ``ch.variable`` in ``active`` (``{"state": [...], "action": [...]}``),
    refusing a name added twice or not there: the one rule of how phases change the active
    variables, which :class:`flexhdp.mlac.curriculum.Curriculum` follows too."""
    kind = "state" if ch.is_state else "action"
    names = active[kind]
    if ch.op.startswith("add"):
        if ch.variable in names:
            fail(param, owner, f"an inactive {kind} (phase {phase!r} adds it twice)", ch.variable)
        names.append(ch.variable)
    else:
        if ch.variable not in names:
            expected = f"an active {kind} to remove (active: {', '.join(names)})"
            fail(param, owner, f"{expected} in phase {phase!r}", ch.variable)
        names.remove(ch.variable)


def _check_model_spread(ch: VariableChange, param: str, owner: str) -> None:
    """With the plant model cloned, copies of one sample must differ in the new input: refuse
    ``std = 0`` where an action (always a model input) or a cloned state is added."""
    cloned = ch.op == "add_action" or (ch.op == "add_state" and ch.method in ("", "clone"))
    if cloned and ch.n_clones > 1 and ch.std == 0.0:
        expected = "> 0 with model_on_expansion = 'clone' (copies would have identical keys)"
        fail(param, owner, expected, ch.std)
