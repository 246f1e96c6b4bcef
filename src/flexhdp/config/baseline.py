"""The ``[baseline]`` table: a Stable-Baselines3 algorithm in place of the MLAC agent.

A configuration either describes the MLAC agent (``[agent]`` and ``[curriculum]``) or names a
baseline, one of Stable-Baselines3's model-free algorithms with its constructor arguments::

    [baseline]
    algorithm = "SAC"
    hyperparameters = { learning_rate = 3e-4, buffer_size = 1_000_000 }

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

from flexhdp.config._ranges import Choice, Table, check_fields, ranged

__all__ = ["ALGORITHMS", "BaselineConfig"]

ALGORITHMS: tuple[str, ...] = ("A2C", "DDPG", "PPO", "SAC", "TD3")
"""Stable-Baselines3's model-free algorithms for continuous (Box) actions, by their SB3 names."""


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
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[baseline] of sac-default.toml", when loaded).
    """

    algorithm: str = field(metadata=ranged(Choice(ALGORITHMS)))
    hyperparameters: dict[str, Any] = field(default_factory=dict, metadata=ranged(Table()))
    _: KW_ONLY
    owner: InitVar[str] = "BaselineConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
