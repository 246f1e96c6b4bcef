"""An LLR memory as plain data: settings and names as JSON values, samples as arrays.

:func:`llr_state` takes an :class:`~flexhdp.llr.LLR` apart into a dict of JSON values (its
variables, derived inputs and settings) and a dict of float64 arrays (scales, bounds, and every
sample's input, key, output, age and trace); :func:`restore_llr` builds the same memory back.
The keys are stored as well as the inputs, although ``key = x / scale``, so that a restored
memory holds the very doubles the saved one searched, whichever code computed them. The
neighbour index is not stored: it changes the speed of a search, never its result
(:mod:`flexhdp.llr._index`), and is rebuilt from the keys. So a restored memory answers every
query, insertion and purge bit for bit as the saved one would have.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexhdp.llr.approximator import LLR
from flexhdp.llr.parts import Change
from flexhdp.llr.variables import Derived

__all__ = ["llr_state", "restore_llr"]

#: The arrays of a memory's state.
ARRAYS = ("scales", "bounds", "x", "keys", "y", "ages", "traces")


def llr_state(llr: LLR) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """``(meta, arrays)``: the settings and names of ``llr`` and copies of its arrays."""
    meta = {
        "n_inputs": llr.n_inputs,
        "n_outputs": llr.n_outputs,
        "k": llr.k,
        "capacity": llr.capacity,
        "tolerance": llr.tolerance,
        "ridge": llr.ridge,
        "weighting": llr.weighting,
        "extrapolation": llr.extrapolation,
        "max_condition": llr.max_condition,
        "fewer_than_k": llr.fewer_than_k,
        "input_names": list(llr.input_names),
        "output_names": list(llr.output_names),
        "derived": [[d.name, list(d.of), d.power, d.scale] for d in llr._variables.derived],
        "traces": llr.has_traces,
        "index": llr.index,
    }
    arrays = {
        "scales": llr.feature_scales,
        "bounds": llr._variables.bounds.copy(),
        "x": np.array(llr.features),
        "keys": np.array(llr.keys),
        "y": np.array(llr.outputs),
        "ages": np.array(llr.ages),
        "traces": np.array(llr.traces),
    }
    return meta, arrays


def restore_llr(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> LLR:
    """The memory :func:`llr_state` took apart.

    Raises
    ------
    KeyError, ValueError, TypeError
        If ``meta`` or ``arrays`` lack an entry or hold values of the wrong shape or range.
    """
    n_in = int(meta["n_inputs"])
    scales = np.asarray(arrays["scales"], dtype=np.float64)
    bounds = np.asarray(arrays["bounds"], dtype=np.float64)
    llr = LLR(
        n_in,
        int(meta["n_outputs"]),
        k=int(meta["k"]),
        capacity=int(meta["capacity"]),
        scales=scales[:n_in],
        tolerance=float(meta["tolerance"]),
        output_bounds=bounds.T,
        ridge=float(meta["ridge"]),
        weighting=meta["weighting"],
        extrapolation=meta["extrapolation"],
        max_condition=float(meta["max_condition"]),
        fewer_than_k=meta["fewer_than_k"],
        input_names=tuple(meta["input_names"]),
        output_names=tuple(meta["output_names"]),
        traces=bool(meta["traces"]),
        index=meta["index"],
    )
    derived = tuple(
        Derived(str(name), tuple(of), int(power), float(scale))
        for name, of, power, scale in meta["derived"]
    )
    variables = llr._variables.replace(derived=derived, bounds=bounds.copy())
    x, keys = np.asarray(arrays["x"], np.float64), np.asarray(arrays["keys"], np.float64)
    n = x.shape[0]
    if (
        scales.shape != (variables.n_features,)
        or x.shape[1:] != scales.shape
        or keys.shape != x.shape
    ):
        raise ValueError(
            f"an LLR of {variables.n_features} features with {scales.shape[0]} scales, inputs of "
            f"shape {x.shape} and keys of shape {keys.shape}"
        )
    y, ages, traces = arrays["y"], arrays["ages"], arrays["traces"]
    llr._restructure(Change(variables, x, y, ages, traces, scales))
    mem = llr._mem
    mem.keys_t[:, :n] = keys.T  # the saved keys themselves, not x / scales again
    mem.refresh_index()
    return llr
