"""The variables of an LLR: its base inputs, derived inputs and outputs ([P] Sec. IV).

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

An LLR's variables are its base inputs, the derived inputs (higher-order terms of the base inputs)
and its outputs, each with a name, and the outputs' bounds; the base and derived inputs together
are the features, the dimensions of key space. :class:`Variables` is that part of an
:class:`~flexhdp.llr.LLR`, frozen: a structural change (:mod:`flexhdp.llr.structure`) makes a new
one.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

__all__ = ["Derived", "Variables"]


class Derived(NamedTuple):
    """A derived input: ``x[of[0]] * x[of[1]]``, or ``x[of[0]] ** power`` for one name."""

    name: str
    of: tuple[str, ...]
    power: int
    scale: float


@dataclasses.dataclass(frozen=True, eq=False)
class Variables:
    """The names of an LLR's inputs, derived inputs and outputs, and the outputs' bounds.

    Attributes
    ----------
    inputs : tuple of str
        The base inputs, in the order of a query.
    outputs : tuple of str
    derived : tuple of Derived
        The derived inputs, in feature order after the base inputs.
    bounds : ndarray, shape (2, n_outputs)
        Low then high bounds of the outputs (+-inf for none).
    """

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    derived: tuple[Derived, ...]
    bounds: np.ndarray

    @property
    def n_inputs(self) -> int:
        """Number of base inputs."""
        return len(self.inputs)

    @property
    def n_features(self) -> int:
        """Base plus derived inputs: the dimension of key space."""
        return len(self.inputs) + len(self.derived)

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return len(self.outputs)

    @property
    def derived_names(self) -> tuple[str, ...]:
        """Names of the derived inputs."""
        return tuple(d.name for d in self.derived)

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Base then derived input names."""
        return self.inputs + self.derived_names

    def derived_table(self) -> np.ndarray:
        """(3, n_derived) int64: the inputs i, j (-1: a power) and the power of each derived
        input, as the feature map's record holds them."""
        pos = {name: i for i, name in enumerate(self.inputs)}
        table = np.empty((3, len(self.derived)), dtype=np.int64)
        for col, d in enumerate(self.derived):
            table[:, col] = (pos[d.of[0]], pos[d.of[1]] if len(d.of) == 2 else -1, d.power)
        return table

    def replace(self, **changes: object) -> Variables:
        """A copy with ``changes`` (fields by name)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]
