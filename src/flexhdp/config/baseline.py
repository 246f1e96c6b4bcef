"""The ``[baseline]`` table: a Stable-Baselines3 algorithm in place of the MLAC agent.

A configuration either describes the MLAC agent (``[agent]`` and ``[curriculum]``) or names a
baseline, one of Stable-Baselines3's model-free algorithms with its constructor arguments::

    [baseline]
    algorithm = "SAC"
    hyperparameters = { learning_rate = 3e-4, buffer_size = 1_000_000 }

An off-policy algorithm's exploration noise (SB3's ``action_noise``, a Python object) is its own
table, as rl-baselines3-zoo spells it with ``noise_type`` and ``noise_std``::

    [baseline.action_noise]
    kind = "normal"     # or "ornstein-uhlenbeck"
    sigma = 0.1         # in the rescaled action space [-1, 1], the same on every action

This module checks what it can without Stable-Baselines3 (the algorithm's name, that the
hyperparameters are a table). The hyperparameter *names* are the keyword arguments of the
algorithm's constructor, so they are checked against the installed Stable-Baselines3 when a
trial is built (:func:`flexhdp.baselines.check_baseline`), as the environment's keywords are
checked by the environment: a configuration loads, lists and round-trips without the optional
``[baselines]`` extra.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, InitVar, dataclass, field
from typing import Any

from flexhdp._validation import fail
from flexhdp.config._ranges import Choice, Instance, Real, Table, check_fields, ranged

__all__ = ["ALGORITHMS", "NOISE_KINDS", "ActionNoiseConfig", "BaselineConfig"]

ALGORITHMS: tuple[str, ...] = ("A2C", "DDPG", "PPO", "SAC", "TD3")
"""Stable-Baselines3's model-free algorithms for continuous (Box) actions, by their SB3 names."""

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
    algorithm : {"A2C", "DDPG", "PPO", "SAC", "TD3"}
        The class of ``stable_baselines3`` to train.
    hyperparameters : dict of str to any
        Keyword arguments of that class's constructor, e.g. ``learning_rate``, ``batch_size``,
        ``policy_kwargs = {net_arch = [64, 64]}``; empty: SB3's defaults. The runner sets
        ``policy`` ("MlpPolicy"), ``env``, ``seed``, ``device`` ("cpu") and ``verbose`` itself.
    action_noise : ActionNoiseConfig or None
        The exploration noise of an off-policy algorithm (DDPG, SAC, TD3); None: SB3's default
        (none; TD3 and DDPG then explore only during their random warm-up).
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[baseline] of sac-default.toml", when loaded).
    """

    algorithm: str = field(metadata=ranged(Choice(ALGORITHMS)))
    hyperparameters: dict[str, Any] = field(default_factory=dict, metadata=ranged(Table()))
    action_noise: ActionNoiseConfig | None = field(
        default=None, metadata=ranged(Instance(ActionNoiseConfig, optional=True))
    )
    _: KW_ONLY
    owner: InitVar[str] = "BaselineConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
        if self.action_noise is not None and self.algorithm in ON_POLICY:
            fail(
                "action_noise",
                owner,
                f"absent for {self.algorithm}: an on-policy algorithm explores by its Gaussian "
                "policy (only DDPG, SAC and TD3 take an action noise)",
                self.action_noise.kind,
            )
