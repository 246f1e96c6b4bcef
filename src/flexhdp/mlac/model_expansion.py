"""What the plant model does with its samples when the agent gains or loses a variable.

The plant model maps (model input states, active actions) to the increment of every active
state over one step. A new state adds an output column, its increment, and, where it is a model
input (a rate with ``model_inputs = "rates"``, any state with ``"states"``), an input column;
a new action adds an input column. The samples are measured transitions, which is why the
paper empties the model and holds the policy while it refills (Section IV.B). The ways of
``[curriculum] model_on_expansion``:

- ``"empty"``: the model is cleared before it gains the variable (the paper and the original
  code). A change with ``empty_model = false`` takes the ``"neutral"`` way instead.
- ``"neutral"``: every sample stays and gains the new input and the new output at 0. For an
  action, 0 is the value an inactive action is sent at, so the new input is the one the sample
  was measured with. For a state, 0 is the rest value (the quadrotor's pitch and pitch rate);
  it is the measured value where the state stayed at rest while inactive, as the pitch does
  from the paper's start with a2 = 0.
- ``"clone"``: the new input column is made as the actor's and critic's are ([P] Fig. 4): each
  sample becomes ``n_clones`` copies that keep its inputs, outputs and age, each drawing the new
  input from the change's N(mean, std^2) (in key units with ``key_space``). A new output (the
  increment of a new state) is 0 on every copy. A state that is not a model input (a position
  with ``"rates"``) gains only the output, so the model is not cloned for it.
"""

from __future__ import annotations

import numpy as np

from flexhdp._validation import check_choice
from flexhdp.config import AgentConfig
from flexhdp.config.curriculum import MODEL_EXPANSIONS
from flexhdp.mlac.global_model import PlantModel
from flexhdp.mlac.task import TaskSpec
from flexhdp.mlac.variables import model_states_of, scales

__all__ = [
    "expansion_way",
    "gain_state",
    "gain_variable",
    "lose_state",
    "lose_variable",
    "shift_inputs",
]


def expansion_way(empty_model: bool, how: str | None, owner: str) -> str:
    """The way of one addition: ``how`` where given, else by ``empty_model`` ("empty" if true,
    "neutral" if false, as before the switch existed)."""
    if how is None:
        return "empty" if empty_model else "neutral"
    return check_choice(how, "model_expansion", owner, MODEL_EXPANSIONS)


def gain_variable(
    model: PlantModel,
    name: str,
    how: str,
    scale: float,
    input_at: int | None,
    output: bool,
    spread: tuple[float, float, int, np.random.Generator],
) -> None:
    """Give the plant model variable ``name`` by ``how`` (the ways of the module).

    Parameters
    ----------
    model : LLR or GlobalPlantModel
        The plant model; a global one keeps its weights in every way but "empty" (its "clone"
        is "neutral": it holds no samples to copy).
    name : str
    how : {"empty", "neutral", "clone"}
    scale : float
        Key scale w of the new input.
    input_at : int or None
        Position of the new input among the model's inputs; None: ``name`` is not an input (a
        position with ``model_inputs = "rates"``).
    output : bool
        Whether ``name`` is a new output (a state, whose increment the model predicts).
    spread : (mean, std, n_clones, rng)
        The change's Gaussian and copy count, used by "clone".
    """
    if how == "empty":
        model.clear()
    if input_at is not None:
        if how == "clone":
            mean, std, n_clones, rng = spread
            model.add_input(
                name,
                scale=scale,
                method="clone",
                mean=mean,
                std=std,
                n_clones=n_clones,
                rng=rng,
                index=input_at,
            )
        else:
            model.add_input(name, scale=scale, method="zero", index=input_at)
    if output:
        model.add_output(name, method="zero")


def lose_variable(model: PlantModel, name: str, empty_model: bool, *, output: bool) -> None:
    """Take variable ``name`` out of the plant model: emptied first with ``empty_model``, else
    its samples are projected onto the other inputs (duplicates merged, as the LLR does) and the
    output of a state is dropped."""
    if empty_model:
        model.clear()
    if name in model.input_names:
        model.remove_input(name)
    if output:
        model.remove_output(name)


def shift_inputs(
    model: PlantModel, before: list[str], after: list[str], scales: np.ndarray
) -> None:
    """Make the model's input states ``after`` (key scales ``scales``) from ``before``.

    With one-by-one addition (``[curriculum] addition = "one_by_one"``) a position is a model
    input while its rate is inactive. A position whose rate arrives stops being one (its samples
    projected onto the other inputs, duplicates merged, as a removal); a position whose rate
    leaves becomes one, at 0 on every sample (as ``"neutral"``).
    """
    for name in before:
        if name not in after:
            model.remove_input(name)
    for i, name in enumerate(after):
        if name not in before:
            model.add_input(name, scale=float(scales[i]), method="zero", index=i)


def gain_state(
    model: PlantModel,
    config: AgentConfig,
    task: TaskSpec,
    states: list[str],
    name: str,
    how: str,
    scale: float,
    spread: tuple[float, float, int, np.random.Generator],
) -> None:
    """The plant model's side of adding state ``name`` to the active ``states``: its increment
    as an output, and the state as an input where it is one (:func:`model_states_of`); a position
    whose rate this is stops being an input (:func:`shift_inputs`)."""
    now = model_states_of(states, task, config)
    then = model_states_of([*states, name], task, config)
    others = [n for n in then if n != name]
    shift_inputs(model, now, others, scales(config, others))
    gain_variable(model, name, how, scale, len(others) if name in then else None, True, spread)


def lose_state(
    model: PlantModel,
    config: AgentConfig,
    task: TaskSpec,
    states: list[str],
    name: str,
    empty_model: bool,
) -> None:
    """The plant model's side of removing state ``name`` from the active ``states``; a position
    whose rate this is becomes an input (:func:`shift_inputs`)."""
    now = [n for n in model_states_of(states, task, config) if n != name]
    lose_variable(model, name, empty_model, output=True)
    then = model_states_of([n for n in states if n != name], task, config)
    shift_inputs(model, now, then, scales(config, then))
