"""The dataclasses of the environment and the MLAC agent, each checking its own values when built.

The whole experiment (:class:`~flexhdp.config.experiment.ExperimentConfig`), the scripted
curriculum of the agent's variables (:mod:`flexhdp.config.curriculum`) and the
Stable-Baselines3 alternative to the agent (:mod:`flexhdp.config.baseline`) have modules of
their own.

Every field declares its range once, beside the field (``field(metadata=ranged(...))``, see
:mod:`flexhdp.config._ranges`); ``__post_init__`` applies the declared ranges and then the rules
that tie fields of the same dataclass together (k <= capacity, the variables a curriculum
adds and removes). Rules that need the environment's variable names (every scale present, a
position with its rate) are checked when a trial is built (:mod:`flexhdp.mlac`).

The keyword-only ``owner`` of each dataclass is what its error messages name: the class when
it is built directly, the table and file (``"[agent] of paper-ffa.toml"``) when it is loaded.
"""

from __future__ import annotations

import math
import typing
from dataclasses import KW_ONLY, InitVar, dataclass, field
from typing import Any

from flexhdp._validation import fail
from flexhdp.config._ranges import (
    Choice,
    Instance,
    Int,
    Interval,
    Items,
    Name,
    Real,
    Table,
    check_fields,
    ranged,
)
from flexhdp.config.global_model import GlobalModelConfig
from flexhdp.config.imagination import ImaginationConfig

__all__ = [
    "EXTRAPOLATIONS",
    "HOLD_FREEZES",
    "MEMORY_NAMES",
    "MODEL_INPUTS",
    "TD_TARGETS",
    "TRANSITIONS",
    "UPDATE_ORDERS",
    "WEIGHTINGS",
    "AgentConfig",
    "EnvConfig",
    "MemoryConfig",
]

MEMORY_NAMES: tuple[str, ...] = ("actor", "critic", "model")
"""The three LLR memories of MLAC: actor M_ac, critic M_cr and plant model M_pm."""

TD_TARGETS = ("model", "real")
HOLD_FREEZES = ("actor_critic", "actor")
TRANSITIONS = ("auto", "counterfactual", "executed")
UPDATE_ORDERS = ("code", "paper")
MODEL_INPUTS = ("rates", "states", "rates_and_unpaired")
WEIGHTINGS = ("uniform", "tricube")
EXTRAPOLATIONS = ("linear", "nearest")

_NONNEGATIVE = Real(low=0.0)
_POSITIVE = Real(low=0.0, low_inclusive=False)
_FRACTION = Real(low=0.0, high=1.0)
_DECAY = Real(low=0.0, high=1.0, low_inclusive=False, optional=True)
_FINAL = Real(low=0.0, optional=True)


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
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[agent] of paper-ffa.toml", when loaded).
    """

    k: int = field(metadata=ranged(Int(low=1)))
    capacity: int = field(metadata=ranged(Int(low=1)))
    tolerance: float = field(metadata=ranged(_NONNEGATIVE))
    _: KW_ONLY
    owner: InitVar[str] = "MemoryConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
        if self.k > self.capacity:
            fail("k", owner, f"an int <= 'capacity' ({self.capacity})", self.k)


@dataclass(frozen=True)
class EnvConfig:
    """The Gymnasium environment: a registered id and the keyword arguments of gymnasium.make.

    Parameters
    ----------
    id : str
        A registered environment id.
    kwargs : dict of str to any
        Keyword arguments of the environment (checked by the environment itself).
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[env] of paper-ffa.toml", when loaded).
    """

    id: str = field(default="flexhdp/Quadrotor2D-v0", metadata=ranged(Name()))
    kwargs: dict[str, Any] = field(default_factory=dict, metadata=ranged(Table()))
    _: KW_ONLY
    owner: InitVar[str] = "EnvConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)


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
    model_inputs : {"rates", "states", "rates_and_unpaired"}
        State inputs of the plant model: the active states that are not positions, i.e. the
        rates (the incremental model of Section III.C, for translation-invariant plants such as
        the quadrotor), or every active state (for plants whose dynamics depend on a position,
        such as the pendulum's gravity torque), or the rates and every position whose rate is
        inactive (one-by-one addition: a position may then be active without its rate,
        docs/agent.md).
    periodic : dict of str to float
        Periodic states (angles the environment wraps) and their period, e.g.
        ``{theta = 6.283185307179586}``: plant-model increments, prediction errors and predicted
        next states are wrapped to [-period/2, period/2), so that crossing the wrap is not a
        jump of one period. Empty for the quadrotor, whose pitch is not wrapped.
    ridge : float
        Ridge regularisation of the local fits (0: plain pseudo-inverse as in the paper).
    weighting, extrapolation, max_condition
        The robustness switches of every memory's local fit, as in :class:`flexhdp.llr.LLR`
        ("uniform", "linear" and inf: the paper's fit).
    actor_step_limit : float
        Largest actor step |alpha_actor g| per action, as a fraction of the action's half-range
        (a trust region on eq. 12; inf: unbounded, the paper).
    model_bounds : dict of str to (float, float)
        Saturation [low, high] of the plant model's predicted increment, by state name (states
        not named are unbounded). The original implementation saturates the increment to the
        *state* bounds of each state (z in [-25, 0] m, so every predicted descent dz > 0 becomes
        0; xdot and zdot in [-15, 15] m/s), because its LLR clips every prediction to the bounds
        of the output variables. Only the prediction is saturated (the next-state estimate, the
        TD target and the insertion error use it); stored samples and the Jacobian are not.
        Empty (no saturation) is the paper's text; see docs/fidelity.md.
    global_model : GlobalModelConfig or None
        A parametric plant model (recursive least squares on a feature basis) in place of the
        LLR memory ``model``, whose ``k`` then only says how many samples it learns from before
        the insertion rule applies (:mod:`flexhdp.config.global_model`); None: the LLR.
    imagination, exploration_decay, exploration_final_fraction : optional
        Dyna-style imagined transitions (:mod:`flexhdp.config.imagination`); at most one
        exploration schedule over the episodes (:func:`flexhdp.mlac.settings.scheduled_fraction`).
    lookahead : int or None
        Steps H >= 1 of the plant model the policy gradient looks ahead with the action held
        (:mod:`flexhdp.mlac.lookahead`); None or 1: one step, eq. 4 (the paper). H > 1 needs a
        reward with ``state_gradient(s, a)``, as :class:`flexhdp.envs.QuadraticReward` has.
    model_positions : tuple of str or None
        Positions or attitudes the plant model takes as inputs beside the rates while they are
        active, with ``model_inputs`` "rates" or "rates_and_unpaired", e.g. ``("theta",)``: a
        quadrotor's forces depend on its attitude, which the incremental model of Section III.C
        leaves out, so that without it the model averages the thrust's tilt over every pitch it
        met at the same rates (docs/generalisation.md). None or empty: the rates alone.
    learning_final_scale : float or None
        An annealing of the learning over the episodes, in (0, 1]: the actor's and the critic's
        rates and the actor's step limit scale linearly from 1 at the first episode to this at
        the last (:func:`flexhdp.mlac.settings.scheduled_learning_scale`), so that the policy
        settles instead of moving as much in the last episode as in the first. None: constant.
    mirror_states : tuple of str or None
        The states the plant's reflection symmetry negates, e.g. ``("theta", "thetadot")`` for
        the motor pendulum (whose dynamics are the same under (theta, thetadot, u) -> (-theta,
        -thetadot, -u)): after each real step the agent also learns from the mirrored state,
        as an imagined transition (:mod:`flexhdp.mlac.mirror`). None or empty: no mirroring.
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[agent] of paper-ffa.toml", when loaded).
    """

    gamma: float = field(metadata=ranged(Real(low=0.0, high=1.0, low_inclusive=False)))
    lambda_: float = field(metadata=ranged(_FRACTION, key="lambda"))
    alpha_actor: float = field(metadata=ranged(_NONNEGATIVE))
    alpha_critic: float = field(metadata=ranged(_NONNEGATIVE))
    scales: dict[str, float] = field(metadata=ranged(Table(_POSITIVE)))
    actor: MemoryConfig = field(metadata=ranged(Instance(MemoryConfig)))
    critic: MemoryConfig = field(metadata=ranged(Instance(MemoryConfig)))
    model: MemoryConfig = field(metadata=ranged(Instance(MemoryConfig)))
    max_age: float = field(
        default=45.0, metadata=ranged(Real(low=0.0, low_inclusive=False, allow_inf=True))
    )
    critic_bounds: tuple[float, float] = field(default=(-1.0e6, 1.0e6), metadata=ranged(Interval()))
    td_target: str = field(default="model", metadata=ranged(Choice(TD_TARGETS)))
    initial_action_fraction: float = field(default=1.0 / 30.0, metadata=ranged(_NONNEGATIVE))
    exploration_fraction: float = field(default=1.0 / 3.0, metadata=ranged(_NONNEGATIVE))
    hold_freezes: str = field(default="actor_critic", metadata=ranged(Choice(HOLD_FREEZES)))
    transition: str = field(default="auto", metadata=ranged(Choice(TRANSITIONS)))
    update_order: str = field(default="code", metadata=ranged(Choice(UPDATE_ORDERS)))
    model_inputs: str = field(default="rates", metadata=ranged(Choice(MODEL_INPUTS)))
    periodic: dict[str, float] = field(default_factory=dict, metadata=ranged(Table(_POSITIVE)))
    ridge: float = field(default=0.0, metadata=ranged(_NONNEGATIVE))
    weighting: str = field(default="uniform", metadata=ranged(Choice(WEIGHTINGS)))
    extrapolation: str = field(default="linear", metadata=ranged(Choice(EXTRAPOLATIONS)))
    max_condition: float = field(
        default=math.inf, metadata=ranged(Real(low=1.0, low_inclusive=False, allow_inf=True))
    )
    actor_step_limit: float = field(
        default=math.inf, metadata=ranged(Real(low=0.0, low_inclusive=False, allow_inf=True))
    )
    model_bounds: dict[str, tuple[float, float]] = field(
        default_factory=dict, metadata=ranged(Table(Interval()))
    )
    # Last, and omitted from the dict form when None, so that every other configuration's
    # dict and study fingerprints are what they were before they existed.
    global_model: GlobalModelConfig | None = field(
        default=None, metadata=ranged(Instance(GlobalModelConfig, optional=True))
    )
    imagination: ImaginationConfig | None = field(
        default=None, metadata=ranged(Instance(ImaginationConfig, optional=True))
    )
    exploration_decay: float | None = field(default=None, metadata=ranged(_DECAY))
    exploration_final_fraction: float | None = field(default=None, metadata=ranged(_FINAL))
    lookahead: int | None = field(default=None, metadata=ranged(Int(low=1, optional=True)))
    model_positions: tuple[str, ...] | None = field(
        default=None, metadata=ranged(Items(Name(), distinct=True, optional=True))
    )
    learning_final_scale: float | None = field(default=None, metadata=ranged(_DECAY))
    mirror_states: tuple[str, ...] | None = field(
        default=None, metadata=ranged(Items(Name(), distinct=True, optional=True))
    )
    _: KW_ONLY
    owner: InitVar[str] = "AgentConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
        if self.exploration_decay is not None and self.exploration_final_fraction is not None:
            expected = "left out when 'exploration_decay' is set (one exploration schedule)"
            fail("exploration_final_fraction", owner, expected, self.exploration_final_fraction)
        if self.model_positions and self.model_inputs == "states":
            expected = "left out with model_inputs = 'states' (every active state is an input)"
            fail("model_positions", owner, expected, list(self.model_positions))

    def memory(self, name: str) -> MemoryConfig:
        """The :class:`MemoryConfig` of memory ``name`` ("actor", "critic" or "model")."""
        return typing.cast(MemoryConfig, getattr(self, name))
