"""The explicit integrators' arithmetic, written once for the compiled plants.

A plant's step evaluates its own derivative (it knows which held inputs, e.g. the rotor speeds,
the derivative takes) and hands the stages to these kernels: :func:`euler_into` is the Euler step
and an RK4 stage point, :func:`rk4_into` the classic fourth-order combination. Each is the exact
expression the plants used before, in the same order, so every plant's numbers are unchanged.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)

__all__ = ["euler_into", "rk4_into"]


@numba.njit(cache=True)
def euler_into(
    s: NDArray[np.float64], k: NDArray[np.float64], h: float, out: NDArray[np.float64]
) -> None:
    """``out = s + h k``: the Euler step over h, or an RK4 stage point (h = dt / 2 or dt)."""
    for i in range(s.shape[0]):
        out[i] = s[i] + h * k[i]


@numba.njit(cache=True)
def rk4_into(
    s: NDArray[np.float64],
    k1: NDArray[np.float64],
    k2: NDArray[np.float64],
    k3: NDArray[np.float64],
    k4: NDArray[np.float64],
    dt: float,
    out: NDArray[np.float64],
) -> None:
    """``out = s + dt (k1 + 2 (k2 + k3) + k4) / 6``, the RK4 step from the four stage slopes."""
    for i in range(s.shape[0]):
        out[i] = s[i] + dt * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) / 6.0
