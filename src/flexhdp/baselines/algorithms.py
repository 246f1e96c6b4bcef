"""The baselines' algorithms by library and name, and the check of their hyperparameters.

Stable-Baselines3 and torch are the optional ``[baselines]`` extra, SBX and JAX the ``[sbx]``
extra, so nothing here imports them at module level: :func:`algorithm_class` imports
``stable_baselines3`` or ``sbx`` when a baseline is checked or trained, and says how to install
it when it is missing. Before it imports SBX it pins JAX to one CPU thread
(:mod:`flexhdp.baselines.jax_cpu`).

The hyperparameters of a ``[baseline]`` table are the keyword arguments of the algorithm's
constructor, read from its signature, less the ones the runner sets itself
(:data:`RUNNER_SET`) and the ones whose value is a Python object that a TOML file cannot hold
(:data:`OBJECT_VALUED`).
"""

from __future__ import annotations

import difflib
import importlib
import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np

from flexhdp._validation import fail
from flexhdp.baselines.jax_cpu import pin_jax_to_one_cpu_thread
from flexhdp.config import LIBRARIES, ActionNoiseConfig

__all__ = [
    "INSTALL_HINT",
    "MODULES",
    "OBJECT_VALUED",
    "RUNNER_SET",
    "SBX_INSTALL_HINT",
    "action_noise",
    "algorithm_class",
    "check_hyperparameters",
    "constructor_kwargs",
    "hyperparameter_names",
]

INSTALL_HINT = (
    "Baselines need Stable-Baselines3 and torch: pip install 'flexhdp[baselines]' (on a machine "
    "without a GPU, install the CPU build of torch first, e.g. pip install torch "
    "--index-url https://download.pytorch.org/whl/cpu)"
)

SBX_INSTALL_HINT = (
    "SBX baselines need SBX and JAX: pip install 'flexhdp[sbx]' (it brings the [baselines] "
    "extra too; install the CPU build of torch first, as for [baselines])"
)

#: The module of each library's classes.
MODULES: dict[str, str] = {"sb3": "stable_baselines3", "sbx": "sbx"}

_HINTS: dict[str, str] = {"sb3": INSTALL_HINT, "sbx": SBX_INSTALL_HINT}

#: Constructor arguments the runner sets, and why: a trial is a pure function of its seed and
#: runs on one CPU thread, silently, on the env the configuration names.
RUNNER_SET: dict[str, str] = {
    "policy": "'MlpPolicy', the policy of a flat Box observation",
    "env": "the configured [env], wrapped as docs/baselines.md describes",
    "seed": "derived from the trial's seed",
    "device": "'cpu'",
    "verbose": "0: the study runner reports progress",
    "tensorboard_log": "None: a study writes its own results files",
    "_init_setup_model": "True: the model is built at once",
}

#: Constructor arguments whose value is a Python object (a class or an instance), which a TOML
#: table cannot spell (``action_noise`` has its own table, :func:`action_noise`).
OBJECT_VALUED: frozenset[str] = frozenset(
    {"action_noise", "replay_buffer_class", "rollout_buffer_class"}
)


def algorithm_class(algorithm: str, library: str = "sb3") -> Any:
    """The class named ``algorithm`` of ``library`` (``"sb3"`` or ``"sbx"``).

    Raises
    ------
    ValueError
        If ``library`` is not one of :data:`flexhdp.config.LIBRARIES`, or ``algorithm`` is not
        one of its algorithms.
    ImportError
        If the library is not installed (the message says how to install it).
    """
    if library not in LIBRARIES:
        fail("library", "[baseline]", "one of " + ", ".join(map(repr, LIBRARIES)), library)
    if algorithm not in LIBRARIES[library]:
        valid = ", ".join(map(repr, LIBRARIES[library]))
        fail("algorithm", "[baseline]", f"one of {library!r}'s algorithms ({valid})", algorithm)
    if library == "sbx":
        pin_jax_to_one_cpu_thread()
    try:
        module = importlib.import_module(MODULES[library])
    except ImportError as exc:
        raise ImportError(_HINTS[library]) from exc
    return getattr(module, algorithm)


def hyperparameter_names(algorithm: str, library: str = "sb3") -> tuple[str, ...]:
    """The hyperparameters a ``[baseline]`` table may give ``algorithm`` of ``library``, sorted.

    The keyword arguments of the installed class's constructor, less :data:`RUNNER_SET` and
    :data:`OBJECT_VALUED`.
    """
    params = inspect.signature(algorithm_class(algorithm, library).__init__).parameters
    return tuple(
        sorted(
            name
            for name, p in params.items()
            if name != "self"
            and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
            and name not in RUNNER_SET
            and name not in OBJECT_VALUED
        )
    )


def check_hyperparameters(
    algorithm: str, hyperparameters: Mapping[str, Any], library: str = "sb3"
) -> None:
    """Refuse a hyperparameter name that ``algorithm``'s constructor does not take.

    Raises
    ------
    ValueError
        Naming the unknown key, its close matches and every valid name; or a key the runner
        sets itself, or one that needs a Python object, with the reason.
    """
    owner = "[baseline]"
    valid = hyperparameter_names(algorithm, library)
    for key, value in hyperparameters.items():
        if key in RUNNER_SET:
            expected = f"left out: the runner sets {key!r} itself ({RUNNER_SET[key]})"
            fail(f"hyperparameters.{key}", owner, expected, value)
        if key in OBJECT_VALUED:
            expected = (
                f"left out: {key!r} takes a Python object, which a configuration file cannot "
                "hold (the library's default is used)"
            )
            fail(f"hyperparameters.{key}", owner, expected, value)
        if key not in valid:
            close = difflib.get_close_matches(key, valid, n=3, cutoff=0.5)
            hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
            expected = (
                f"a table of keyword arguments of {MODULES[library]}.{algorithm}{hint}; "
                f"valid names: {', '.join(valid)}"
            )
            fail("hyperparameters", owner, expected, key)


def constructor_kwargs(hyperparameters: Mapping[str, Any]) -> dict[str, Any]:
    """The hyperparameters as constructor keywords: a top-level list becomes a tuple.

    TOML has lists, not tuples, and SB3 tells ``train_freq = [1, "episode"]`` (a (frequency,
    unit) pair) from a bare frequency by ``isinstance(train_freq, tuple)``. Nested values
    (``policy_kwargs = {net_arch = [64, 64]}``) are passed as they are.
    """
    return {k: tuple(v) if isinstance(v, list) else v for k, v in hyperparameters.items()}


def action_noise(noise: ActionNoiseConfig | None, n_actions: int) -> Any:
    """SB3's action noise for ``[baseline.action_noise]`` on ``n_actions`` actions, or None.

    Zero mean and the same ``sigma`` on every action, in the rescaled action space where SB3's
    off-policy algorithms add it (before clipping to [-1, 1]). Its draws come from numpy's
    global generator, which SB3 seeds from the trial's seed.
    """
    if noise is None:
        return None
    from stable_baselines3.common import noise as sb3_noise

    cls = {
        "normal": sb3_noise.NormalActionNoise,
        "ornstein-uhlenbeck": sb3_noise.OrnsteinUhlenbeckActionNoise,
    }[noise.kind]
    return cls(mean=np.zeros(n_actions), sigma=np.full(n_actions, noise.sigma))
