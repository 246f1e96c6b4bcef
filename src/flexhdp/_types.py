"""The array and callable types the package's parts share, named once.

``Policy`` maps a state to an action, ``Reward`` is the task's rho(s, a) and ``Transition`` the
plant's s_{t+1} = f(s_t, a_t); all states and actions are float64 vectors in SI units. ``Index``
is an array of sample or variable indices.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["Array", "Index", "Policy", "Reward", "Transition"]

Array = NDArray[np.float64]
Index = NDArray[np.int64]
Policy = Callable[[Array], Array]
Reward = Callable[[Array, Array], float]
Transition = Callable[[Array, Array], Array]
