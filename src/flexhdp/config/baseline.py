"""The ``[baseline]`` table: a Stable-Baselines3 algorithm in place of the MLAC agent.

A configuration either describes the MLAC agent (``[agent]`` and ``[curriculum]``) or names a
baseline, one of Stable-Baselines3's model-free algorithms with its constructor arguments::

    [baseline]
    algorithm = "SAC"
    hyperparameters = { learning_rate = 3e-4, buffer_size = 1_000_000 }

or, with ``library = "sbx"``, one of SBX's (Stable-Baselines3 in JAX, whose CrossQ and TQC are
the frontier of sample efficiency)::

    [baseline]
    library = "sbx"
    algorithm = "CrossQ"

An off-policy algorithm's exploration noise (SB3's ``action_noise``, a Python object) is its own
table, as rl-baselines3-zoo spells it with ``noise_type`` and ``noise_std``::

    [baseline.action_noise]
    kind = "normal"     # or "ornstein-uhlenbeck"
    sigma = 0.1         # in the rescaled action space [-1, 1], the same on every action

This module checks what it can without Stable-Baselines3 (the algorithm's name, that it is one
of the library's, that the hyperparameters are a table). The hyperparameter *names* are the
keyword arguments of the algorithm's constructor, so they are checked against the installed
library when a trial is built (:func:`flexhdp.baselines.check_baseline`), as the environment's
keywords are checked by the environment: a configuration loads, lists and round-trips without
the optional ``[baselines]`` and ``[sbx]`` extras.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, InitVar, dataclass, field
from typing import Any

from flexhdp._validation import fail
from flexhdp.config._ranges import Choice, Instance, Name, Real, Table, check_fields, ranged

__all__ = [
    "ALGORITHMS",
    "LIBRARIES",
    "NOISE_KINDS",
    "SBX_ALGORITHMS",
    "ActionNoiseConfig",
    "BaselineConfig",
]

ALGORITHMS: tuple[str, ...] = ("A2C", "DDPG", "PPO", "SAC", "TD3")
"""Stable-Baselines3's model-free algorithms for continuous (Box) actions, by their SB3 names."""

SBX_ALGORITHMS: tuple[str, ...] = ("CrossQ", "DDPG", "PPO", "SAC", "TD3", "TQC")
"""SBX's (``sbx-rl``, Stable-Baselines3 in JAX) algorithms for continuous actions. DroQ is SBX's
SAC with dropout and layer norm in its critics and many gradient steps per env step (the
``droq`` preset), not a class of its own."""

LIBRARIES: dict[str, tuple[str, ...]] = {"sb3": ALGORITHMS, "sbx": SBX_ALGORITHMS}
"""The algorithms of each library a ``[baseline]`` may name: ``sb3`` (Stable-Baselines3 on
torch, the default) or ``sbx`` (SBX on JAX's CPU backend)."""

ON_POLICY: tuple[str, ...] = ("A2C", "PPO")
"""The algorithms of :data:`ALGORITHMS` that learn from their own rollouts (no action noise)."""

NOISE_KINDS: tuple[str, ...] = ("normal", "ornstein-uhlenbeck")
"""SB3's action noises: ``NormalActionNoise`` and ``OrnsteinUhlenbeckActionNoise``."""


@dataclass(frozen=True)
class ActionNoiseConfig:
    """The exploration noise an off-policy algorithm adds to its actions.

    Parameters
    ----------
    kind : {"normal", "ornstein-uhlenbeck"}
        SB3's ``NormalActionNoise`` (independent per step) or ``OrnsteinUhlenbeckActionNoise``
        (temporally correlated, SB3's default theta = 0.15 and dt = 0.01).
    sigma : float
        Standard deviation (> 0) of every action's noise, in the rescaled action space [-1, 1]
        where SB3 adds it; the mean is zero.
    owner : str, keyword-only
        What error messages name as the owner of a bad value.
    """

    kind: str = field(metadata=ranged(Choice(NOISE_KINDS)))
    sigma: float = field(metadata=ranged(Real(low=0.0, low_inclusive=False)))
    _: KW_ONLY
    owner: InitVar[str] = "ActionNoiseConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)


@dataclass(frozen=True)
class BaselineConfig:
    """A Stable-Baselines3 algorithm and the keyword arguments of its constructor.

    Parameters
    ----------
    algorithm : str
        The class to train: of ``stable_baselines3`` (:data:`ALGORITHMS`: A2C, DDPG, PPO, SAC,
        TD3), or with ``library = "sbx"`` of ``sbx`` (:data:`SBX_ALGORITHMS`: CrossQ, DDPG, PPO,
        SAC, TD3, TQC). An algorithm of the other library is refused, naming the valid ones.
    hyperparameters : dict of str to any
        Keyword arguments of that class's constructor, e.g. ``learning_rate``, ``batch_size``,
        ``policy_kwargs = {net_arch = [64, 64]}``; empty: SB3's defaults. The runner sets
        ``policy`` ("MlpPolicy"), ``env``, ``seed``, ``device`` ("cpu") and ``verbose`` itself.
    action_noise : ActionNoiseConfig or None
        The exploration noise of an off-policy algorithm (DDPG, SAC, TD3); None: SB3's default
        (none; TD3 and DDPG then explore only during their random warm-up).
    library : {"sbx"} or None
        ``"sbx"``: SBX (``sbx-rl``, Stable-Baselines3 in JAX, the optional ``[sbx]`` extra) on
        JAX's CPU backend; None (or ``"sb3"``, the same): Stable-Baselines3 on torch.
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[baseline] of sac-default.toml", when loaded).
    """

    # checked against its library's algorithms in __post_init__
    algorithm: str = field(metadata=ranged(Name()))
    hyperparameters: dict[str, Any] = field(default_factory=dict, metadata=ranged(Table()))
    action_noise: ActionNoiseConfig | None = field(
        default=None, metadata=ranged(Instance(ActionNoiseConfig, optional=True))
    )
    # Last, and None for Stable-Baselines3, so that the SB3 configurations keep their dict form
    # (and their study directories their fingerprints).
    library: str | None = field(default=None, metadata=ranged(Choice(("sbx",), optional=True)))
    _: KW_ONLY
    owner: InitVar[str] = "BaselineConfig"

    def __post_init__(self, owner: str) -> None:
        if self.library == "sb3":
            # the default spelt out: the same configuration as leaving it out
            object.__setattr__(self, "library", None)
        check_fields(self, owner)
        self._check_library(owner)
        if self.action_noise is not None and self.algorithm in ON_POLICY:
            fail(
                "action_noise",
                owner,
                f"absent for {self.algorithm}: an on-policy algorithm explores by its Gaussian "
                "policy (only DDPG, SAC and TD3 take an action noise)",
                self.action_noise.kind,
            )

    @property
    def library_name(self) -> str:
        """``"sb3"`` or ``"sbx"``: the library whose class :attr:`algorithm` names."""
        return self.library or "sb3"

    def _check_library(self, owner: str) -> None:
        """Refuse an algorithm that is not the library's, naming its algorithms (and, for one of
        the other library's, the library to set)."""
        mine = LIBRARIES[self.library_name]
        if self.algorithm in mine:
            return
        expected = "one of " + ", ".join(map(repr, mine))
        other = "sbx" if self.library_name == "sb3" else "sb3"
        if self.algorithm in LIBRARIES[other]:
            default = " (the default)" if self.library is None else ""
            expected += (
                f" with library = {self.library_name!r}{default}; {self.algorithm!r} is an "
                f"algorithm of {other!r} (set library = {other!r}, whose algorithms are "
                f"{', '.join(LIBRARIES[other])})"
            )
        fail("algorithm", owner, expected, self.algorithm)
