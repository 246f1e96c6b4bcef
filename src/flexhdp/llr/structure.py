"""The structural changes of an LLR, [P] Sec. IV.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

[P] Sec. IV lists five changes of a flexible function approximator: gain an input, gain an output,
lose an input, lose an output, and change the order. They are methods of
:class:`~flexhdp.llr.LLR` (its class body names each one), written here as one concept. Each
validates its change, maps the stored samples with :mod:`flexhdp.llr.expansion` and hands the
LLR a :class:`Change`: its new :class:`~flexhdp.llr.variables.Variables` and the samples mapped
to them, which the LLR loads into its memory before it rebuilds its kernel records
(``LLR._restructure``). Nothing here changes a part of the LLR itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flexhdp._validation import (
    check_array,
    check_choice,
    check_generator,
    check_int,
    check_name,
    check_real,
    fail,
)
from flexhdp.llr.expansion import (
    derived_column,
    gain_input,
    gain_output,
    lose_column,
    merge_duplicate_keys,
)
from flexhdp.llr.parts import Change, LLRParts
from flexhdp.llr.variables import Derived, Variables

__all__ = [
    "add_derived_input",
    "add_input",
    "add_output",
    "remove_derived_input",
    "remove_input",
    "remove_output",
]


def _position(index: int | None, n: int, method: str) -> int:
    if index is None:
        return n
    i = check_int(index, "index", f"LLR.{method}", low=0)
    if i > n:
        fail("index", f"LLR.{method}", f"an int in [0, {n}]", index)
    return i


def _new_name(variables: Variables, name: Any, method: str) -> str:
    name = check_name(name, "name", f"LLR.{method}")
    taken = variables.feature_names if method != "add_output" else variables.outputs
    if name in taken:
        fail("name", f"LLR.{method}", f"a name not already in {taken}", name)
    return name


def add_input(
    self: LLRParts,
    name: str,
    *,
    scale: float,
    method: str = "clone",
    mean: float = 0.0,
    std: float = 1.0,
    n_clones: int = 3,
    rng: np.random.Generator | None = None,
    index: int | None = None,
) -> None:
    """Gain an input ([P] Sec. IV item 1, state- or action-space expansion).

    Parameters
    ----------
    name : str
        New input name (not yet an input or derived input).
    scale : float
        Its key divisor (> 0).
    method : {"clone", "zero", "gauss"}, default "clone"
        ``"zero"``: the new coordinate of every sample is 0. ``"gauss"``: drawn per sample
        from N(mean, std^2). ``"clone"``: N samples become ``n_clones * N``; each copy keeps
        its parent's inputs, outputs, age and trace and draws its own coordinate from
        N(mean, std^2) ([P] Fig. 4; copies of one sample are adjacent).
    mean, std : float
        Gaussian parameters in the input's physical unit (std >= 0; > 0 for cloning with
        ``n_clones > 1``, so that copies do not collide).
    n_clones : int, default 3
        Copies per sample (``"clone"``).
    rng : numpy.random.Generator
        Required by ``"gauss"`` and ``"clone"``.
    index : int, optional
        Position among the base inputs (default: last). Derived inputs stay after the base
        inputs.

    Notes
    -----
    The insertion threshold becomes ``tolerance * sqrt(n_features + 1)``. Capacity and k do
    not change; call :meth:`purge` to return to the capacity.
    """
    variables, memory = self._variables, self._mem
    meth = "add_input"
    owner = f"LLR.{meth}"
    name = _new_name(variables, name, meth)
    sc = check_real(scale, "scale", owner, low=0.0, low_inclusive=False)
    method = check_choice(method, "method", owner, ("clone", "zero", "gauss"))
    mu = check_real(mean, "mean", owner)
    sd = check_real(std, "std", owner, low=0.0)
    nc = check_int(n_clones, "n_clones", owner, low=1)
    if method == "clone" and nc > 1 and sd == 0.0:
        fail("std", owner, "> 0 when cloning (copies would have identical keys)", std)
    if method != "zero":
        rng = check_generator(rng, "rng", owner)
    pos = _position(index, variables.n_inputs, meth)
    x, y, ages, tr = memory.snapshot()
    x2, y2, a2, t2 = gain_input(
        x, y, ages, tr, method=method, mean=mu, std=sd, n_clones=nc, rng=rng, index=pos
    )
    scales = np.insert(memory.scales, pos, sc)
    if method == "clone" and nc > 1:
        x2, y2, a2, t2 = merge_duplicate_keys(x2, x2 / scales, y2, a2, t2)
    inputs = (*variables.inputs[:pos], name, *variables.inputs[pos:])
    self._restructure(Change(variables.replace(inputs=inputs), x2, y2, a2, t2, scales))


def remove_input(self: LLRParts, name: str) -> None:
    """Lose an input ([P] Sec. IV item 3): project the samples onto the other inputs.

    Samples whose keys become identical are merged into one at the position of the first:
    its input, the mean of their outputs, their minimum age and their maximum trace. So
    :meth:`add_input` followed by :meth:`remove_input` of the same name gives back the
    original memory exactly. A base input used by a derived input cannot be removed (remove
    the derived input first); at least one base input must remain.
    """
    variables, memory = self._variables, self._mem
    owner = "LLR.remove_input"
    name = check_name(name, "name", owner)
    inputs = variables.inputs
    if name not in inputs:
        extra = " (use remove_derived_input)" if name in variables.derived_names else ""
        fail("name", owner, f"one of the inputs {inputs}{extra}", name)
    users = [d.name for d in variables.derived if name in d.of]
    if users:
        fail("name", owner, f"an input not used by the derived inputs {users}", name)
    if len(inputs) == 1:
        fail("name", owner, "an input of an LLR with more than one input", name)
    pos = inputs.index(name)
    x, y, ages, tr = memory.snapshot()
    x2 = lose_column(x, pos)
    scales = np.delete(memory.scales, pos)
    x2, y2, a2, t2 = merge_duplicate_keys(x2, x2 / scales, y, ages, tr)
    inputs = inputs[:pos] + inputs[pos + 1 :]
    self._restructure(Change(variables.replace(inputs=inputs), x2, y2, a2, t2, scales))


def add_output(
    self: LLRParts,
    name: str,
    *,
    method: str = "zero",
    mean: float = 0.0,
    std: float = 1.0,
    bounds: Any = None,
    rng: np.random.Generator | None = None,
    index: int | None = None,
) -> None:
    """Gain an output ([P] Sec. IV item 2, e.g. an action variable of the actor).

    Parameters
    ----------
    name : str
    method : {"zero", "gauss"}, default "zero"
        Every sample's new output is 0, or drawn from N(mean, std^2); clipped to ``bounds``.
    mean, std : float
    bounds : (low, high), optional
        Bounds of the new output (default unbounded).
    rng : numpy.random.Generator
        Required by ``"gauss"``.
    index : int, optional
        Position among the outputs (default: last).
    """
    variables, memory = self._variables, self._mem
    meth = "add_output"
    owner = f"LLR.{meth}"
    name = _new_name(variables, name, meth)
    method = check_choice(method, "method", owner, ("zero", "gauss"))
    mu = check_real(mean, "mean", owner)
    sd = check_real(std, "std", owner, low=0.0)
    if bounds is None:
        low, high = -np.inf, np.inf
    else:
        b = check_array(bounds, "bounds", owner, (2,), allow_inf=True)
        if b[0] > b[1]:
            fail("bounds", owner, "(low, high) with low <= high", bounds)
        low, high = float(b[0]), float(b[1])
    if method == "gauss":
        rng = check_generator(rng, "rng", owner)
    pos = _position(index, variables.n_outputs, meth)
    x, y, ages, tr = memory.snapshot()
    y2 = gain_output(y, method=method, mean=mu, std=sd, low=low, high=high, rng=rng, index=pos)
    bounds = np.insert(variables.bounds, pos, [low, high], axis=1)
    outputs = (*variables.outputs[:pos], name, *variables.outputs[pos:])
    changed = variables.replace(outputs=outputs, bounds=bounds)
    self._restructure(Change(changed, x, y2, ages, tr, memory.scales))


def remove_output(self: LLRParts, name: str) -> None:
    """Lose an output ([P] Sec. IV item 4); the other outputs and all samples stay."""
    variables, memory = self._variables, self._mem
    owner = "LLR.remove_output"
    name = check_name(name, "name", owner)
    outputs = variables.outputs
    if name not in outputs:
        fail("name", owner, f"one of the outputs {outputs}", name)
    if len(outputs) == 1:
        fail("name", owner, "an output of an LLR with more than one output", name)
    pos = outputs.index(name)
    x, y, ages, tr = memory.snapshot()
    bounds = np.delete(variables.bounds, pos, axis=1)
    changed = variables.replace(outputs=outputs[:pos] + outputs[pos + 1 :], bounds=bounds)
    self._restructure(Change(changed, x, lose_column(y, pos), ages, tr, memory.scales))


def add_derived_input(
    self: LLRParts,
    name: str,
    *,
    of: Sequence[str],
    scale: float,
    power: int = 2,
) -> None:
    """Change the order ([P] Sec. IV item 5): add a higher-order term of the base inputs.

    ``of=(a, b)`` adds the product ``x_a * x_b`` (``(a, a)`` is the square); ``of=(a,)``
    adds ``x_a ** power``. The term of every stored sample is computed from its inputs, so
    no knowledge is invented. Queries keep taking the base inputs; the LLR computes the term
    and the Jacobian is the total derivative with respect to the base inputs.

    Parameters
    ----------
    name : str
    of : sequence of one or two base input names
    scale : float
        Key divisor of the new term (> 0), in the term's unit.
    power : int, default 2
        Exponent (>= 2) when ``of`` names one input.
    """
    variables, memory = self._variables, self._mem
    owner = "LLR.add_derived_input"
    name = _new_name(variables, name, "add_derived_input")
    inputs = variables.inputs
    if isinstance(of, str) or not isinstance(of, Sequence) or len(of) not in (1, 2):
        fail("of", owner, "a tuple of one or two base input names", of, TypeError)
    of_t = tuple(of)
    for o in of_t:
        if o not in inputs:
            fail("of", owner, f"names among the base inputs {inputs}", of)
    sc = check_real(scale, "scale", owner, low=0.0, low_inclusive=False)
    pw = check_int(power, "power", owner, low=2) if len(of_t) == 1 else 1
    d = Derived(name, of_t, pw, sc)
    i = inputs.index(of_t[0])
    j = inputs.index(of_t[1]) if len(of_t) == 2 else -1
    x, y, ages, tr = memory.snapshot()
    col = derived_column(x[:, : len(inputs)], i, j, pw)
    if not np.isfinite(col / sc).all():
        fail("of", owner, "inputs whose term is finite for every stored sample", of)
    x2 = np.concatenate([x, col[:, None]], axis=1)
    scales = np.append(memory.scales, sc)
    self._restructure(
        Change(variables.replace(derived=(*variables.derived, d)), x2, y, ages, tr, scales)
    )


def remove_derived_input(self: LLRParts, name: str) -> None:
    """Change the order back: drop a derived input. No samples merge (the term was a function
    of the remaining inputs)."""
    variables, memory = self._variables, self._mem
    owner = "LLR.remove_derived_input"
    name = check_name(name, "name", owner)
    names = variables.derived_names
    if name not in names:
        fail("name", owner, f"one of the derived inputs {names}", name)
    pos = names.index(name)
    x, y, ages, tr = memory.snapshot()
    col = variables.n_inputs + pos
    scales = np.delete(memory.scales, col)
    derived = variables.derived[:pos] + variables.derived[pos + 1 :]
    self._restructure(
        Change(variables.replace(derived=derived), lose_column(x, col), y, ages, tr, scales)
    )
