"""Fly a saved agent: greedy flights of a saved MLAC agent or SB3 model, against the references.

:func:`load_pilot` opens either kind of saved agent as a :class:`Pilot`: a deterministic policy
over the env's full state and action, with the env and the task's reward it is judged by. A
saved MLAC agent (:mod:`flexhdp.agents`) flies its greedy action
(:meth:`~flexhdp.mlac.MLACAgent.greedy_action`); a Stable-Baselines3 model (``.zip``, as
``--save-agents`` keeps a baseline's) flies ``model.predict(deterministic=True)`` through the
wrappers it trained in (:mod:`flexhdp.baselines.wrappers`). Both are flown from the same starts
by :func:`flexhdp.held_out.fly_from_starts` and summed as the greedy return is, so their
numbers compare with each other, with the training curves and with the references per start
(:func:`flexhdp.reference.start_references`: PD and the open-loop optimum).

:func:`write_video` draws the flights one after the other with the environment's own scene:
a GIF through matplotlib's Pillow writer, an MP4 through moviepy (the ``[render]`` extra).
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from flexhdp._types import Array
from flexhdp.agents.checkpoint import read_header
from flexhdp.agents.learner import MLAC
from flexhdp.agents.saving import read_sb3_config
from flexhdp.config import ExperimentConfig
from flexhdp.envs import ModelBasedTask, make_from_config
from flexhdp.held_out import StartFlights, fly_from_starts
from flexhdp.mlac.task import reward_functions
from flexhdp.reference import StartReferences, start_references
from flexhdp.results.files import ResultsFileError

__all__ = ["Pilot", "fly", "load_pilot", "ratios", "write_video"]


@dataclass(eq=False)
class Pilot:
    """A saved agent ready to fly: its policy, env, and the reward it is judged by.

    Attributes
    ----------
    kind : str
        ``"mlac"`` or the SB3 algorithm (``"SAC"``, ...).
    label : str
        What the table and the video call it.
    config : ExperimentConfig
    env : gymnasium.Env
        The env the flights run on (made from the configuration).
    policy : callable
        ``policy(s) -> a`` over the full state and action, deterministic, changing nothing.
    reward, transition : callable or None
        The task's rho and pure dynamics (None: the env's rewards; no out-of-bounds step).
    close : callable
        Closes what the pilot opened.
    """

    kind: str
    label: str
    config: ExperimentConfig
    env: gym.Env[Any, Any]
    policy: Callable[[Array], Array]
    reward: Callable[[Array, Array], float] | None
    transition: Callable[[Array, Array], Array] | None
    close: Callable[[], None]


def _is_sb3_model(path: Path) -> bool:
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    return "data" in names and "policy.pth" in names


def load_pilot(path: str | os.PathLike[str], config: ExperimentConfig | None = None) -> Pilot:
    """The saved MLAC agent or SB3 model at ``path`` as a :class:`Pilot`.

    ``config`` gives an SB3 model saved without flexhdp's configuration entry (by SB3 itself)
    its env and algorithm.

    Raises
    ------
    flexhdp.results.ResultsFileError
        If the file is neither (truncated, damaged, foreign), naming the path.
    ValueError
        If an SB3 model has no configuration and none is given.
    """
    p = Path(path)
    if p.is_file() and zipfile.is_zipfile(p) and _is_sb3_model(p):
        return _sb3_pilot(p, config)
    read_header(p)  # a foreign or damaged file is refused here, with its path
    agent = MLAC.load(p)
    mlac = agent.agent
    return Pilot(
        kind="mlac",
        label=f"{agent.config.name} after {agent.episodes_done} episodes",
        config=agent.config,
        env=agent.env,
        policy=mlac.greedy_action,
        reward=mlac.reward,
        transition=mlac.task.transition,
        close=agent.close,
    )


def _sb3_pilot(path: Path, config: ExperimentConfig | None) -> Pilot:
    from flexhdp.baselines.algorithms import algorithm_class
    from flexhdp.baselines.wrappers import wrap_env

    cfg = read_sb3_config(path) if config is None else config
    if cfg is None or cfg.baseline is None:
        raise ValueError(
            f"'{path}' is a Stable-Baselines3 model without flexhdp's configuration; pass the "
            "configuration it was trained with (flexhdp fly --config sac-tuned ...)."
        )
    try:
        model = algorithm_class(cfg.baseline.algorithm).load(str(path), device="cpu")
    except (ValueError, KeyError, RuntimeError, zipfile.BadZipFile) as exc:
        raise ResultsFileError(f"'{path}' cannot be read as an SB3 model ({exc}).") from exc
    env = make_from_config(cfg.env)
    wrapped = wrap_env(env)
    base = env.unwrapped
    reward = transition = None
    if isinstance(base, ModelBasedTask):
        reward = reward_functions(base.reward_function)[0]
        transition = base.transition
    # the policy maps a raw state to a raw action through the wrappers it trained in, so it
    # flies the raw env, as the trial's greedy evaluation does
    return Pilot(
        kind=cfg.baseline.algorithm,
        label=f"{cfg.name} ({cfg.baseline.algorithm})",
        config=cfg,
        env=env,
        policy=wrapped.policy(model),
        reward=reward,
        transition=transition,
        close=wrapped.env.close,
    )


def fly(pilot: Pilot, starts: Array, *, record_states: bool = False) -> StartFlights:
    """The pilot's greedy flights from each of ``starts`` (shape (M, n_s))."""
    return fly_from_starts(
        pilot.env,
        pilot.policy,
        starts,
        reward=pilot.reward,
        transition=pilot.transition,
        record_states=record_states,
    )


def references(pilot: Pilot, starts: Array, *, optimal: bool) -> StartReferences | None:
    """PD and (with ``optimal``) the open-loop optimum from each start, where the env has them
    (flexhdp's envs); None for another env."""
    env_id = pilot.config.env.id
    if not env_id.startswith("flexhdp/"):
        return None
    return start_references(env_id, pilot.config.env.kwargs, starts, optimal=optimal)


def ratios(returns: Array, reference: Array | None) -> Array:
    """``return / reference`` per start (1 = as good, 2 = twice the cost); NaN where unknown.

    Returns are costs summed as negatives, so a ratio above 1 is worse than the reference.
    """
    if reference is None:
        return np.full(returns.shape, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(reference < 0, returns / reference, np.nan)


def write_video(
    path: str | os.PathLike[str],
    flights: StartFlights,
    pilot: Pilot,
    *,
    titles: Sequence[str] | None = None,
) -> Path:
    """Draw the flights one after the other into ``path`` (``.gif``, or ``.mp4`` with moviepy).

    Raises
    ------
    ValueError
        If the suffix is neither, the env has no scene, or the flights kept no states.
    ImportError
        For an MP4 without moviepy (the ``[render]`` extra).
    """
    from flexhdp.plotting.animation import animation_frames, flight_scene
    from flexhdp.results import Flight

    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"A video is a .gif or an .mp4 file. Got {str(target)!r} instead.")
    if flights.states is None:
        raise ValueError("The flights kept no states (fly with record_states=True).")
    names = tuple(pilot.env.unwrapped.state_names)  # type: ignore[attr-defined]
    first = Flight(
        agent=pilot.label,
        trial=0,
        episode=0,
        states=flights.states[0],
        actions=np.empty((0, 0)),
        policy_actions=np.empty((0, 0)),
        state_names=names,
        action_names=(),
        dt=float(pilot.env.unwrapped.dt),  # type: ignore[attr-defined]
        episode_return=float(flights.returns[0]),
    )
    scene = flight_scene(first)
    if scene is None:
        raise ValueError(f"The env of {pilot.label} has no scene to draw.")
    if suffix == ".mp4":
        import moviepy  # noqa: F401  (the [render] extra; say so before drawing anything)
    frames = _frames(scene, flights, first.dt, titles or [pilot.label] * len(flights.states))
    _, fps = animation_frames(flights.states[0].shape[0], first.dt)
    target.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        _write_gif(target, frames, fps)
    else:
        from moviepy import ImageSequenceClip

        ImageSequenceClip(frames, fps=fps).write_videofile(str(target), logger=None)
    return target


def _frames(scene: Any, flights: StartFlights, dt: float, titles: Sequence[str]) -> list[Any]:
    """RGB frames of every flight, every few states (:func:`animation_frames`)."""
    from flexhdp.envs.rendering import scene_figure
    from flexhdp.plotting.animation import GIF_DPI, animation_frames

    assert flights.states is not None
    fig, ax = scene_figure(scene, dpi=GIF_DPI)
    drawing = scene.prepare(ax)
    frames = []
    for i, states in enumerate(flights.states):
        indices, _ = animation_frames(states.shape[0], dt)
        for k in indices:
            ret = flights.returns[i]
            drawing.show(
                states[k], title=f"{titles[i]}: start {i + 1}, t = {k * dt:.2f} s, return {ret:.0f}"
            )
            fig.canvas.draw()
            rgba = fig.canvas.buffer_rgba()  # type: ignore[attr-defined]  # the Agg canvas
            frames.append(np.asarray(rgba)[..., :3].copy())
    return frames


def _write_gif(target: Path, frames: list[Any], fps: float) -> None:
    from PIL import Image

    from flexhdp.results import atomic_write

    images = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE) for f in frames]
    with tempfile.TemporaryDirectory() as scratch:
        tmp = Path(scratch) / target.name
        images[0].save(
            tmp, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0
        )
        with atomic_write(target, "wb") as fh:
            fh.write(tmp.read_bytes())
