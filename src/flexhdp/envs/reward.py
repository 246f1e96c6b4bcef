"""Quadratic tracking reward, paper eq. 18 (Helmer et al. 2018, Section V.A).

    rho(s_t, a_t) = -1/2 (e_t^T W_s e_t + a_t^T W_a a_t),    e_t = s_desired - s_t,

with diagonal weights W_s and W_a (paper Table 1 for the quadrotor). Its gradient with respect to
the action, d rho / d a = -W_a a_t (the -1/2 cancels the 2 of the square), is what the actor's
policy gradient needs (spec mlac_llr.md §7(g)).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._validation import check_vector

__all__ = ["QuadraticReward", "quadratic_reward_kernel"]


@numba.njit(cache=True)
def quadratic_reward_kernel(
    s: NDArray[np.float64],
    a: NDArray[np.float64],
    s_desired: NDArray[np.float64],
    ws: NDArray[np.float64],
    wa: NDArray[np.float64],
) -> float:
    """Compiled -1/2 (e^T diag(ws) e + a^T diag(wa) a) with e = s_desired - s (no checks)."""
    acc = 0.0
    for i in range(s.shape[0]):
        e = s_desired[i] - s[i]
        acc += ws[i] * e * e
    for j in range(a.shape[0]):
        acc += wa[j] * a[j] * a[j]
    return -0.5 * acc


class QuadraticReward:
    """Quadratic reward -1/2 (e^T Ws e + a^T Wa a), e = s_desired - s (paper eq. 18).

    Parameters
    ----------
    s_desired : array_like, shape (n_s,)
        Reference state, in the units of the state.
    Ws : array_like, shape (n_s,)
        Diagonal of the state weight matrix, entries >= 0 (per squared state unit).
    Wa : array_like, shape (n_a,)
        Diagonal of the action weight matrix, entries >= 0 (per squared action unit).

    Examples
    --------
    >>> rho = QuadraticReward([0.0, -10.0], [0.0, 10.0], [3.0])
    >>> rho([0.0, -9.0], [0.0])
    -5.0
    """

    def __init__(self, s_desired: ArrayLike, Ws: ArrayLike, Wa: ArrayLike) -> None:
        owner = "QuadraticReward"
        self._s_desired = check_vector(s_desired, "s_desired", owner)
        self._ws = check_vector(Ws, "Ws", owner, size=self._s_desired.shape[0], nonnegative=True)
        self._wa = check_vector(Wa, "Wa", owner, nonnegative=True)
        for arr in (self._s_desired, self._ws, self._wa):
            arr.setflags(write=False)

    # -- read-only views ------------------------------------------------------------------------
    @property
    def s_desired(self) -> NDArray[np.float64]:
        """Reference state, shape (n_s,) (read-only)."""
        return self._s_desired

    @property
    def Ws(self) -> NDArray[np.float64]:
        """Diagonal of the state weights, shape (n_s,) (read-only)."""
        return self._ws

    @property
    def Wa(self) -> NDArray[np.float64]:
        """Diagonal of the action weights, shape (n_a,) (read-only)."""
        return self._wa

    @property
    def n_states(self) -> int:
        """Number of state variables n_s."""
        return int(self._s_desired.shape[0])

    @property
    def n_actions(self) -> int:
        """Number of action variables n_a."""
        return int(self._wa.shape[0])

    # -- evaluation -----------------------------------------------------------------------------
    def _arrays(self, s: Any, a: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        s_arr = np.asarray(s, dtype=np.float64)
        a_arr = np.asarray(a, dtype=np.float64)
        if s_arr.shape != self._s_desired.shape:
            raise ValueError(
                f"The 's' parameter of QuadraticReward must have shape {self._s_desired.shape}. "
                f"Got shape {s_arr.shape} instead."
            )
        if a_arr.shape != self._wa.shape:
            raise ValueError(
                f"The 'a' parameter of QuadraticReward must have shape {self._wa.shape}. "
                f"Got shape {a_arr.shape} instead."
            )
        return s_arr, a_arr

    def __call__(self, s: ArrayLike, a: ArrayLike) -> float:
        """Reward rho(s, a).

        Parameters
        ----------
        s : array_like, shape (n_s,)
            State.
        a : array_like, shape (n_a,)
            Action.

        Returns
        -------
        float
            -1/2 (e^T Ws e + a^T Wa a), e = s_desired - s.
        """
        s_arr, a_arr = self._arrays(s, a)
        return float(quadratic_reward_kernel(s_arr, a_arr, self._s_desired, self._ws, self._wa))

    def action_gradient(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Gradient d rho / d a = -Wa a, shape (n_a,). ``s`` is checked but not used."""
        _, a_arr = self._arrays(s, a)
        return -self._wa * a_arr

    def state_gradient(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Gradient d rho / d s = Ws (s_desired - s), shape (n_s,); ``a`` is checked, not used."""
        s_arr, a_arr = self._arrays(s, a)
        return self.state_gradient_unchecked(s_arr, a_arr)

    # -- unchecked evaluation, for per-step callers whose arrays are right by construction -----
    def reward_unchecked(self, s: NDArray[np.float64], a: NDArray[np.float64]) -> float:
        """rho(s, a) without the checks of ``__call__``: float64 arrays of shapes (n_s,), (n_a,)."""
        return float(quadratic_reward_kernel(s, a, self._s_desired, self._ws, self._wa))

    def action_gradient_unchecked(
        self, s: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """d rho / d a = -Wa a without the checks of :meth:`action_gradient` (same arrays)."""
        return -self._wa * a

    def state_gradient_unchecked(
        self, s: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """d rho / d s = Ws (s_desired - s) without the checks of :meth:`state_gradient`."""
        return self._ws * (self._s_desired - s)

    def subset(
        self, state_indices: Sequence[int] | NDArray[np.integer], action_indices: Sequence[int]
    ) -> QuadraticReward:
        """The same reward restricted to some state and action variables.

        Parameters
        ----------
        state_indices : sequence of int
            Indices into the state, in the order of the new state.
        action_indices : sequence of int
            Indices into the action, in the order of the new action.

        Returns
        -------
        QuadraticReward
            Reward over ``s[state_indices]`` and ``a[action_indices]``.
        """
        si = np.asarray(state_indices, dtype=np.int64)
        ai = np.asarray(action_indices, dtype=np.int64)
        for name, idx, n in (
            ("state_indices", si, self.n_states),
            ("action_indices", ai, self.n_actions),
        ):
            if idx.ndim != 1 or idx.size == 0 or np.any(idx < 0) or np.any(idx >= n):
                raise ValueError(
                    f"The '{name}' parameter of QuadraticReward.subset must be a non-empty "
                    f"sequence of ints in [0, {n}). Got {list(idx.ravel())} instead."
                )
        return QuadraticReward(self._s_desired[si], self._ws[si], self._wa[ai])

    def __repr__(self) -> str:
        return (
            f"QuadraticReward(s_desired={self._s_desired.tolist()}, Ws={self._ws.tolist()}, "
            f"Wa={self._wa.tolist()})"
        )
