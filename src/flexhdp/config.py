"""Experiment configuration: frozen dataclasses, TOML presets, validation and overrides.

One :class:`ExperimentConfig` describes a whole study of one agent: the environment, the
learning parameters of the Model-Learning Actor-Critic (paper Section III, Tables 1-2), the
three LLR memories, the flexible curriculum (Section IV, Section V.C) and the run sizes.
Presets live in ``flexhdp/presets/*.toml`` (``paper-sfa``, ``paper-ffa``, ``pendulum``).

Episode numbers are 1-based everywhere in a configuration, as in the paper ("after 75 episodes
phase two starts" means ``start_episode = 76``).

Examples
--------
>>> from flexhdp.config import load_config, apply_overrides
>>> cfg = load_config("paper-ffa")
>>> cfg = apply_overrides(cfg, ["agent.alpha_actor=0.2", "trials=4"])
>>> cfg.trials
4
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "MEMORY_NAMES",
    "AgentConfig",
    "CurriculumConfig",
    "EnvConfig",
    "ExperimentConfig",
    "MemoryConfig",
    "PhaseConfig",
    "VariableChange",
    "apply_overrides",
    "config_from_dict",
    "config_to_dict",
    "list_presets",
    "load_config",
]

MEMORY_NAMES: tuple[str, ...] = ("actor", "critic", "model")
"""The three LLR memories of MLAC: actor M_ac, critic M_cr and plant model M_pm."""

TD_TARGETS = ("model", "real")
HOLD_FREEZES = ("actor_critic", "actor")
TRANSITIONS = ("auto", "counterfactual", "executed")
UPDATE_ORDERS = ("code", "paper")
MODEL_INPUTS = ("rates", "states")
CHANGE_OPS = ("add_state", "add_action", "remove_state", "remove_action")
STATE_METHODS = ("clone", "gauss", "zero")
ACTION_METHODS = ("gauss", "zero")


def _key(name: str) -> dict[str, str]:
    """Field metadata giving the TOML key where it differs from the Python name."""
    return {"key": name}


@dataclass(frozen=True)
class MemoryConfig:
    """Size and insertion tolerance of one LLR memory (paper Table 2).

    Parameters
    ----------
    k : int
        Number of nearest neighbours used by a query.
    capacity : int
        Maximum number of samples N_max kept after a purge.
    tolerance : float
        Actor and critic: the per-dimension distance tolerance eps of Table 2 (the effective
        threshold is eps * sqrt(n_inputs)). Plant model: the prediction-error tolerance eps_pm,
        compared with the squared error ||s_hat' - s'||^2 (spec section 3.2).
    """

    k: int
    capacity: int
    tolerance: float


@dataclass(frozen=True)
class EnvConfig:
    """The Gymnasium environment: a registered id and the keyword arguments of gymnasium.make."""

    id: str = "flexhdp/Quadrotor2D-v0"
    kwargs: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class AgentConfig:
    """Learning parameters of LLR-MLAC (paper Section III, Tables 1-2; spec sections 4 and 7).

    Parameters
    ----------
    gamma : float
        Discount rate, in (0, 1].
    lambda_ : float
        Eligibility-trace decay of the critic (TOML key ``lambda``), in [0, 1].
    alpha_actor, alpha_critic : float
        Learning rates of the actor (eq. 12) and the critic (eq. 13).
    scales : dict of str to float
        Per-variable KD-tree scale w of Table 1, by state or action name; keys are x / w.
    actor, critic, model : MemoryConfig
        The three memories in the first phase.
    max_age : float
        Samples whose age reaches this value [s] are deleted at a purge (Table 1).
    critic_bounds : tuple of float
        Saturation [low, high] of the value function.
    td_target : {"model", "real"}
        Bootstrap the TD error on V at the model-predicted next state (the original code) or at
        the measured next state (the paper's eq. 5).
    initial_action_fraction : float
        While the actor holds fewer than k samples its output is random,
        N(0, (fraction * limit)^2) per action: 1/30 in the original code, 1/3 in the paper text.
    exploration_fraction : float
        Standard deviation of the exploration perturbation as a fraction of the action limit
        (1/3 in Section V.D).
    hold_freezes : {"actor_critic", "actor"}
        What a hold after an expansion freezes: both actor and critic (the original code) or the
        actor only (the paper text).
    transition : {"auto", "counterfactual", "executed"}
        Which transition the agent learns from. "counterfactual": (s_t, a_t, Plant(s_t, a_t)),
        calling the environment's pure dynamics again with the unperturbed action (the original
        code); "executed": (s_t, a_executed, s_{t+1}) as on a real system; "auto": counterfactual
        where the environment offers ``transition``, executed otherwise.
    update_order : {"code", "paper"}
        "code": the actor gradient uses the critic and plant model as they stood before this
        step's updates (the original code). "paper": Algorithm 1's order, where the critic and the
        plant model are updated first and the gradient is taken from the updated memories.
    model_inputs : {"rates", "states"}
        State inputs of the plant model: the active states that are not positions, i.e. the
        rates (the incremental model of Section III.C, for translation-invariant plants such as
        the quadrotor), or every active state (for plants whose dynamics depend on a position,
        such as the pendulum's gravity torque).
    periodic : dict of str to float
        Periodic states (angles the environment wraps) and their period, e.g.
        ``{theta = 6.283185307179586}``: plant-model increments, prediction errors and predicted
        next states are wrapped to [-period/2, period/2), so that crossing the wrap is not a
        jump of one period. Empty for the quadrotor, whose pitch is not wrapped.
    ridge : float
        Ridge regularisation of the local fits (0: plain pseudo-inverse as in the paper).
    model_bounds : dict of str to (float, float)
        Saturation [low, high] of the plant model's predicted increment, by state name (states
        not named are unbounded). The original implementation saturates the increment to the
        *state* bounds of each state (z in [-25, 0] m, so every predicted descent dz > 0 becomes
        0; xdot and zdot in [-15, 15] m/s), because its LLR clips every prediction to the bounds
        of the output variables. Only the prediction is saturated (the next-state estimate, the
        TD target and the insertion error use it); stored samples and the Jacobian are not.
        Empty (no saturation) is the paper's text; see docs/fidelity.md.
    """

    gamma: float
    lambda_: float = field(metadata=_key("lambda"))
    alpha_actor: float
    alpha_critic: float
    scales: dict[str, float]
    actor: MemoryConfig
    critic: MemoryConfig
    model: MemoryConfig
    max_age: float = 45.0
    critic_bounds: tuple[float, float] = (-1.0e6, 1.0e6)
    td_target: str = "model"
    initial_action_fraction: float = 1.0 / 30.0
    exploration_fraction: float = 1.0 / 3.0
    hold_freezes: str = "actor_critic"
    transition: str = "auto"
    update_order: str = "code"
    model_inputs: str = "rates"
    periodic: dict[str, float] = field(default_factory=dict)
    ridge: float = 0.0
    model_bounds: dict[str, tuple[float, float]] = field(default_factory=dict)

    def memory(self, name: str) -> MemoryConfig:
        """The :class:`MemoryConfig` of memory ``name`` ("actor", "critic" or "model")."""
        return typing.cast(MemoryConfig, getattr(self, name))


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
        Copies per sample for "clone".
    capacity : dict of str to int
        Capacities N_max set just before this change (used by the purge that follows it).
    empty_model : bool
        Empty the plant model before the change (Section IV.B: its samples are ground truth, so
        they cannot be given invented values of a new variable). If False the plant model gains
        the new input and output with value 0.
    purge : bool
        Purge all three memories right after the change (the original code does).
    """

    op: str
    variable: str
    method: str = ""
    mean: float = 0.0
    std: float = 1.0
    n_clones: int = 3
    key_space: bool = False
    capacity: dict[str, int] = field(default_factory=dict)
    empty_model: bool = True
    purge: bool = True


@dataclass(frozen=True)
class PhaseConfig:
    """One phase of the curriculum, applied before episode ``start_episode`` runs.

    The order of application reproduces the original code (spec section 5.3): first ``k``,
    ``capacity`` and ``tolerance``; then each of ``changes`` in order (set its capacities, apply
    it, purge); then traces are cleared. ``exploration_interval`` (j) holds from this phase on,
    and the policy is held for ``hold_episodes`` episodes.
    """

    name: str
    start_episode: int
    k: dict[str, int] = field(default_factory=dict)
    capacity: dict[str, int] = field(default_factory=dict)
    tolerance: dict[str, float] = field(default_factory=dict)
    exploration_interval: int | None = None
    hold_episodes: int = 0
    changes: tuple[VariableChange, ...] = ()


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
    """

    states: tuple[str, ...]
    actions: tuple[str, ...]
    exploration_interval: int = 2
    phases: tuple[PhaseConfig, ...] = ()


@dataclass(frozen=True)
class ExperimentConfig:
    """A whole experiment of one agent: environment, agent, curriculum and run sizes.

    Parameters
    ----------
    name : str
        Name of the agent/experiment (used in result files).
    env : EnvConfig
    agent : AgentConfig
    curriculum : CurriculumConfig
    episodes : int
        Training episodes per trial (150 in the paper).
    trials : int
        Independent trials (64 in the paper).
    seed : int
        Root seed of the study.
    record_episodes : tuple of int
        1-based episodes whose trajectories every trial records (those > ``episodes`` are
        ignored).
    description : str
    """

    name: str
    env: EnvConfig
    agent: AgentConfig
    curriculum: CurriculumConfig
    episodes: int = 150
    trials: int = 64
    seed: int = 0
    record_episodes: tuple[int, ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        _validate(self)


# --------------------------------------------------------------------------------------------
# validation


def _fail(param: str, expected: str, value: object) -> typing.NoReturn:
    raise ValueError(f"The '{param}' parameter must be {expected}. Got {value!r} instead.")


def _check_int(param: str, value: int, low: int) -> None:
    if value < low:
        _fail(param, f"an int >= {low}", value)


def _check_float(param: str, value: float, expected: str, ok: bool) -> None:
    if not (math.isfinite(value) and ok):
        _fail(param, expected, value)


def _check_choice(param: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        _fail(param, "one of " + ", ".join(repr(c) for c in choices), value)


def _validate_memories(where: str, sizes: Mapping[str, tuple[int, int]]) -> None:
    for mem, (k, cap) in sizes.items():
        if k > cap:
            raise ValueError(
                f"{where}: the 'k.{mem}' value {k} exceeds the '{mem}' capacity {cap}; "
                f"k must be <= capacity."
            )


def _validate(cfg: ExperimentConfig) -> None:
    """Checks that need no environment. Names and rate pairs are checked against the env by
    :meth:`flexhdp.mlac.curriculum.Curriculum.validate`."""
    a = cfg.agent
    if not cfg.name:
        _fail("name", "a non-empty str", cfg.name)
    if not cfg.env.id:
        _fail("env.id", "a non-empty str", cfg.env.id)
    _check_int("episodes", cfg.episodes, 1)
    _check_int("trials", cfg.trials, 1)
    _check_int("seed", cfg.seed, 0)
    for ep in cfg.record_episodes:
        # Episodes beyond `episodes` are allowed (and never recorded) so that a preset can be
        # run shorter with a single override.
        if ep < 1:
            _fail("record_episodes", "a list of 1-based episode numbers (>= 1)", ep)
    _check_float("agent.gamma", a.gamma, "a float in (0, 1]", 0.0 < a.gamma <= 1.0)
    _check_float("agent.lambda", a.lambda_, "a float in [0, 1]", 0.0 <= a.lambda_ <= 1.0)
    _check_float("agent.alpha_actor", a.alpha_actor, "a float >= 0", a.alpha_actor >= 0.0)
    _check_float("agent.alpha_critic", a.alpha_critic, "a float >= 0", a.alpha_critic >= 0.0)
    if not (a.max_age > 0.0 and not math.isnan(a.max_age)):
        _fail("agent.max_age", "a float > 0 (inf allowed) [s]", a.max_age)
    lo, hi = a.critic_bounds
    if not lo < hi:
        _fail("agent.critic_bounds", "a pair [low, high] with low < high", list(a.critic_bounds))
    _check_float(
        "agent.initial_action_fraction",
        a.initial_action_fraction,
        "a float >= 0",
        a.initial_action_fraction >= 0.0,
    )
    _check_float(
        "agent.exploration_fraction",
        a.exploration_fraction,
        "a float >= 0",
        a.exploration_fraction >= 0.0,
    )
    _check_choice("agent.td_target", a.td_target, TD_TARGETS)
    _check_choice("agent.hold_freezes", a.hold_freezes, HOLD_FREEZES)
    _check_choice("agent.transition", a.transition, TRANSITIONS)
    _check_choice("agent.update_order", a.update_order, UPDATE_ORDERS)
    _check_choice("agent.model_inputs", a.model_inputs, MODEL_INPUTS)
    _check_float("agent.ridge", a.ridge, "a float >= 0", a.ridge >= 0.0)
    for name, w in a.scales.items():
        _check_float(f"agent.scales.{name}", w, "a float > 0", w > 0.0)
    for name, period in a.periodic.items():
        _check_float(f"agent.periodic.{name}", period, "a float > 0", period > 0.0)
    for name, (lo, hi) in a.model_bounds.items():
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            _fail(f"agent.model_bounds.{name}", "a pair [low, high] with low < high", [lo, hi])
    for mem in MEMORY_NAMES:
        m = a.memory(mem)
        _check_int(f"agent.{mem}.k", m.k, 1)
        _check_int(f"agent.{mem}.capacity", m.capacity, 1)
        _check_float(f"agent.{mem}.tolerance", m.tolerance, "a float >= 0", m.tolerance >= 0.0)
        if m.k > m.capacity:
            _fail(f"agent.{mem}.k", f"an int <= agent.{mem}.capacity ({m.capacity})", m.k)

    cur = cfg.curriculum
    _check_int("curriculum.exploration_interval", cur.exploration_interval, 1)
    if not cur.states:
        _fail("curriculum.states", "a non-empty list of state names", list(cur.states))
    if not cur.actions:
        _fail("curriculum.actions", "a non-empty list of action names", list(cur.actions))
    for kind, names in (("states", cur.states), ("actions", cur.actions)):
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            _fail(f"curriculum.{kind}", "a list without repeated names", list(names))
    states, actions = list(cur.states), list(cur.actions)
    k = {m: a.memory(m).k for m in MEMORY_NAMES}
    cap = {m: a.memory(m).capacity for m in MEMORY_NAMES}
    previous = 0
    for i, ph in enumerate(cur.phases):
        where = f"Phase '{ph.name}' (curriculum.phases[{i}])"
        if ph.start_episode <= previous:
            raise ValueError(
                f"{where}: the 'start_episode' value {ph.start_episode} must be > {previous} "
                "(phases start at increasing episodes)."
            )
        previous = ph.start_episode
        if ph.hold_episodes < 0:
            raise ValueError(f"{where}: 'hold_episodes' must be >= 0. Got {ph.hold_episodes}.")
        if ph.exploration_interval is not None and ph.exploration_interval < 1:
            raise ValueError(
                f"{where}: 'exploration_interval' must be an int >= 1. "
                f"Got {ph.exploration_interval} instead."
            )
        for table, values in (("k", ph.k), ("capacity", ph.capacity), ("tolerance", ph.tolerance)):
            for mem, v in values.items():
                if mem not in MEMORY_NAMES:
                    raise ValueError(
                        f"{where}: unknown memory '{mem}' in '{table}'; expected one of "
                        f"{', '.join(MEMORY_NAMES)}."
                    )
                if table != "tolerance" and v < 1:
                    raise ValueError(f"{where}: '{table}.{mem}' must be an int >= 1. Got {v}.")
                if table == "tolerance" and not (math.isfinite(v) and v >= 0.0):
                    raise ValueError(f"{where}: '{table}.{mem}' must be a float >= 0. Got {v}.")
        k.update(ph.k)
        cap.update(ph.capacity)
        _validate_memories(where, {m: (k[m], cap[m]) for m in MEMORY_NAMES})
        for j, ch in enumerate(ph.changes):
            cwhere = f"{where}, change {j} ({ch.op} {ch.variable!r})"
            _validate_change(cwhere, ch, states, actions)
            for mem in ch.capacity:
                if mem not in MEMORY_NAMES:
                    raise ValueError(
                        f"{cwhere}: unknown memory '{mem}' in 'capacity'; expected one of "
                        f"{', '.join(MEMORY_NAMES)}."
                    )
            cap.update(ch.capacity)
            _validate_memories(cwhere, {m: (k[m], cap[m]) for m in MEMORY_NAMES})
        if not states:
            raise ValueError(f"{where}: the phase removes every state variable.")
        if not actions:
            raise ValueError(f"{where}: the phase removes every action variable.")


def _validate_change(where: str, ch: VariableChange, states: list[str], actions: list[str]) -> None:
    _check_choice_at(where, "op", ch.op, CHANGE_OPS)
    is_state = ch.op.endswith("_state")
    active = states if is_state else actions
    kind = "state" if is_state else "action"
    if ch.op.startswith("add"):
        if ch.variable in active:
            raise ValueError(
                f"{where}: the 'variable' {ch.variable!r} is added twice (it is already an active "
                f"{kind})."
            )
        _check_choice_at(
            where, "method", ch.method, ("", *(STATE_METHODS if is_state else ACTION_METHODS))
        )
        active.append(ch.variable)
    else:
        if ch.variable not in active:
            raise ValueError(
                f"{where}: the 'variable' {ch.variable!r} cannot be removed: it is not an active "
                f"{kind} (active: {', '.join(active)})."
            )
        active.remove(ch.variable)
    if ch.n_clones < 1:
        raise ValueError(f"{where}: 'n_clones' must be an int >= 1. Got {ch.n_clones} instead.")
    if ch.key_space and ch.op != "add_state":
        raise ValueError(
            f"{where}: 'key_space' applies to add_state only (the spread of a new input); "
            f"got it on {ch.op}."
        )
    if not (math.isfinite(ch.std) and ch.std >= 0.0):
        raise ValueError(f"{where}: 'std' must be a float >= 0. Got {ch.std} instead.")
    if not math.isfinite(ch.mean):
        raise ValueError(f"{where}: 'mean' must be a finite float. Got {ch.mean} instead.")


def _check_choice_at(where: str, param: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(
            f"{where}: the '{param}' value {value!r} must be one of "
            + ", ".join(repr(c) for c in choices)
            + "."
        )


# --------------------------------------------------------------------------------------------
# dict <-> dataclass


def _toml_key(f: dataclasses.Field[Any]) -> str:
    return typing.cast(str, f.metadata.get("key", f.name))


def config_to_dict(cfg: ExperimentConfig) -> dict[str, Any]:
    """The configuration as a TOML-serialisable dict (``None`` fields are left out).

    ``config_from_dict(config_to_dict(cfg)) == cfg`` for every valid ``cfg``.
    """
    return typing.cast(dict[str, Any], _dump(cfg))


def _dump(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if v is None:
                continue
            out[_toml_key(f)] = _dump(v)
        return out
    if isinstance(obj, Mapping):
        return {str(k): _dump(v) for k, v in obj.items()}
    if isinstance(obj, tuple | list):
        return [_dump(v) for v in obj]
    return obj


def config_from_dict(d: Mapping[str, Any]) -> ExperimentConfig:
    """Build and validate an :class:`ExperimentConfig` from a (TOML-like) dict.

    Raises
    ------
    ValueError
        On an unknown key (with close matches), a missing required key or an invalid value.
    TypeError
        On a value of the wrong type.
    """
    return typing.cast(ExperimentConfig, _build(ExperimentConfig, d, ""))


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}.{key}" if path else str(key)
    return f"{path}.{key}" if path else key


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if tp is float:
        return "a float"
    if tp is int:
        return "an int"
    if tp is str:
        return "a str"
    if tp is bool:
        return "a bool"
    if origin is tuple:
        return "a list"
    if origin is dict or dataclasses.is_dataclass(tp):
        return "a table"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp) if a is not type(None))
    return str(tp)


def _wrong_type(path: str, tp: Any, value: object) -> typing.NoReturn:
    raise TypeError(
        f"The '{path}' parameter must be {_type_name(tp)}. Got {value!r} "
        f"({type(value).__name__}) instead."
    )


def _build(tp: Any, value: Any, path: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if not isinstance(value, Mapping):
            _wrong_type(path, tp, value)
        hints = _hints(tp)
        fields = {_toml_key(f): f for f in dataclasses.fields(tp)}
        unknown = [k for k in value if k not in fields]
        if unknown:
            raise ValueError(_unknown_key_message(_join(path, unknown[0]), unknown[0], fields))
        kwargs: dict[str, Any] = {}
        for key, f in fields.items():
            if key in value:
                kwargs[f.name] = _build(hints[f.name], value[key], _join(path, key))
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ValueError(f"The '{_join(path, key)}' parameter is required but missing.")
        return tp(**kwargs)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return None
        members = [a for a in typing.get_args(tp) if a is not type(None)]
        return _build(members[0], value, path)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            _wrong_type(path, tp, value)
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_build(args[0], v, _join(path, i)) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ValueError(
                f"The '{path}' parameter must be a list of {len(args)} values. "
                f"Got {list(value)!r} instead."
            )
        return tuple(
            _build(a, v, _join(path, i)) for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if origin is dict:
        if not isinstance(value, Mapping):
            _wrong_type(path, tp, value)
        _, vt = typing.get_args(tp)
        return {str(k): _build(vt, v, _join(path, str(k))) for k, v in value.items()}
    if tp is Any:
        return value
    if tp is bool:
        if not isinstance(value, bool):
            _wrong_type(path, tp, value)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            _wrong_type(path, tp, value)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            _wrong_type(path, tp, value)
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            _wrong_type(path, tp, value)
        return value
    raise TypeError(f"Unsupported configuration type {tp!r} at '{path}'.")  # pragma: no cover


def _unknown_key_message(path: str, key: str, known: Iterable[str]) -> str:
    known = list(known)
    close = difflib.get_close_matches(key, known, n=3, cutoff=0.5)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    return f"Unknown configuration key '{path}'.{hint} Valid keys here: {', '.join(known)}."


# --------------------------------------------------------------------------------------------
# presets and files


def _preset_dir() -> Any:
    return resources.files("flexhdp") / "presets"


def list_presets() -> list[str]:
    """Names of the bundled presets, e.g. ``["paper-ffa", "paper-sfa", "pendulum"]``."""
    return sorted(
        p.name[: -len(".toml")]
        for p in _preset_dir().iterdir()
        if p.name.endswith(".toml") and p.is_file()
    )


def load_config(name_or_path: str | Path) -> ExperimentConfig:
    """Load a preset by name (see :func:`list_presets`) or a TOML file by path.

    A file without a ``name`` key is named after its stem.

    Raises
    ------
    ValueError
        If the name is neither a preset nor an existing file, or the content is invalid.
    TypeError
        If ``name_or_path`` is neither a str nor a path (e.g. None).
    """
    text: str
    stem: str
    presets = list_presets()
    if not isinstance(name_or_path, str | os.PathLike):
        raise TypeError(
            f"The 'name_or_path' parameter of load_config must be a preset name "
            f"({', '.join(presets)}) or the path of a TOML file (a str or a path). "
            f"Got {name_or_path!r} ({type(name_or_path).__name__}) instead."
        )
    if isinstance(name_or_path, str) and name_or_path in presets:
        text = (_preset_dir() / f"{name_or_path}.toml").read_text(encoding="utf-8")
        stem = name_or_path
    else:
        path = Path(name_or_path)
        if not path.is_file():
            close = difflib.get_close_matches(str(name_or_path), presets, n=3, cutoff=0.5)
            hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
            raise ValueError(
                f"The 'name_or_path' parameter must be a preset name ({', '.join(presets)}) or "
                f"the path of a TOML file. Got {str(name_or_path)!r} instead.{hint}"
            )
        text = path.read_text(encoding="utf-8")
        stem = path.stem
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"Invalid TOML in {name_or_path!s}: {exc}") from exc
    data.setdefault("name", stem)
    return config_from_dict(data)


# --------------------------------------------------------------------------------------------
# overrides


def _parse_literal(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return _BARE(text)


class _BARE(str):
    """An override value that is not a TOML literal; accepted only where a str is expected."""


def apply_overrides(cfg: ExperimentConfig, overrides: Iterable[str]) -> ExperimentConfig:
    """Return ``cfg`` with dotted-key overrides applied, e.g. ``"agent.actor.k=30"``.

    Values are TOML literals (``0.2``, ``30``, ``true``, ``"text"``, ``[1, 2]``,
    ``{actor = 25}``); a bare word is accepted where a str is expected. List items are addressed
    by index (``curriculum.phases.0.start_episode=10``); table entries by key
    (``agent.scales.theta=2.0``).

    Raises
    ------
    ValueError
        On a malformed override or an unknown key (naming the key and listing close matches),
        or when the result is invalid.
    TypeError
        On a value of the wrong type, or when ``overrides`` is not a sequence of str (a single
        str is refused: ``["episodes=3"]``, not ``"episodes=3"``).
    """
    if not isinstance(cfg, ExperimentConfig):
        raise TypeError(
            "The 'cfg' parameter of apply_overrides must be an ExperimentConfig (see "
            f"load_config). Got {type(cfg).__name__} instead."
        )
    expected = 'a sequence of "key=value" strings, e.g. ["episodes=3"]'
    if isinstance(overrides, str | bytes) or not isinstance(overrides, Iterable):
        raise TypeError(
            f"The 'overrides' parameter of apply_overrides must be {expected}. "
            f"Got {overrides!r} ({type(overrides).__name__}) instead."
        )
    items = list(overrides)
    for item in items:
        if not isinstance(item, str):
            raise TypeError(
                f"The 'overrides' parameter of apply_overrides must be {expected}. Got the item "
                f"{item!r} ({type(item).__name__}) instead."
            )
    data = config_to_dict(cfg)
    for item in items:
        if "=" not in item:
            raise ValueError(
                f"The 'overrides' parameter must hold items 'key=value'. Got {item!r} instead."
            )
        dotted, raw = item.split("=", 1)
        dotted = dotted.strip()
        keys = dotted.split(".")
        if not dotted or any(not k for k in keys):
            raise ValueError(f"Malformed override key {dotted!r} in {item!r}.")
        value = _parse_literal(raw.strip())
        tp = _resolve(keys, dotted)
        if isinstance(value, _BARE):
            if tp is not str:
                raise ValueError(
                    f"The value of override {item!r} is not a TOML literal; quote strings, e.g. "
                    f'{dotted}="{raw.strip()}".'
                )
            value = str(value)
        _build(tp, value, dotted)  # type check early, with the dotted key in the message
        _set(data, keys, value, dotted)
    return config_from_dict(data)


def _resolve(keys: list[str], dotted: str) -> Any:
    """The declared type at a dotted path; ValueError with close matches on an unknown key."""
    tp: Any = ExperimentConfig
    path = ""
    for key in keys:
        origin = typing.get_origin(tp)
        if origin in (typing.Union, types.UnionType):
            tp = next(a for a in typing.get_args(tp) if a is not type(None))
            origin = typing.get_origin(tp)
        if dataclasses.is_dataclass(tp):
            fields = {_toml_key(f): f for f in dataclasses.fields(tp)}
            if key not in fields:
                raise ValueError(_unknown_key_message(_join(path, key), key, fields))
            tp = _hints(typing.cast(type, tp))[fields[key].name]
        elif origin is tuple:
            if not key.isdigit():
                raise ValueError(
                    f"Unknown configuration key '{dotted}': '{_join(path, key)}' must be a list "
                    "index (an int)."
                )
            args = typing.get_args(tp)
            tp = args[0] if args[-1] is Ellipsis else args[int(key)]
        elif origin is dict:
            tp = typing.get_args(tp)[1]
        else:
            raise ValueError(
                f"Unknown configuration key '{dotted}': '{path}' is a value, not a table."
            )
        path = _join(path, key)
    return tp


def _set(data: dict[str, Any], keys: list[str], value: Any, dotted: str) -> None:
    node: Any = data
    for i, key in enumerate(keys[:-1]):
        nxt = keys[i + 1]
        if isinstance(node, list):
            idx = int(key)
            if idx >= len(node):
                raise ValueError(
                    f"Unknown configuration key '{dotted}': index {idx} is out of range "
                    f"(the list has {len(node)} items)."
                )
            node = node[idx]
        else:
            if key not in node:
                node[key] = [] if nxt.isdigit() else {}
            node = node[key]
    last = keys[-1]
    if isinstance(node, list):
        idx = int(last)
        if idx >= len(node):
            raise ValueError(
                f"Unknown configuration key '{dotted}': index {idx} is out of range "
                f"(the list has {len(node)} items)."
            )
        node[idx] = value
    else:
        node[last] = value
