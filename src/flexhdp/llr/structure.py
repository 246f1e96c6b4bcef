"""The variables and settings of an LLR, and the structural changes of [P] Sec. IV.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

An LLR's variables are its base inputs, the derived inputs (higher-order terms of the base inputs)
and its outputs, each with a name; the base and derived inputs together are the features, the
dimensions of key space. Its settings are k, the capacity, the insertion tolerance and the ridge.
Together they make the records that the kernels take (:mod:`flexhdp.llr.kernels`), which
:class:`Structure` rebuilds whenever one of them changes.

[P] Sec. IV lists five changes of a flexible function approximator: gain an input, gain an output,
lose an input, lose an output, and change the order. :class:`Structure` validates each change,
maps the stored samples with :mod:`flexhdp.llr.expansion` and reloads the memory. It is the part
of :class:`~flexhdp.llr.LLR` that knows the variables and the settings; the LLR adds the queries,
the insertions and the memory's per-step bookkeeping.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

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
from flexhdp.llr.kernels import (
    FeatureMap,
    FitSettings,
    InsertSettings,
    feature_map,
    fit_settings,
    insert_settings,
)
from flexhdp.llr.memory import SampleMemory

__all__ = ["EXTRAPOLATIONS", "SLACK", "WEIGHTINGS", "Structure"]

#: Spare slots above the capacity: the samples added during one episode before the purge.
SLACK = 512
#: The fit's weightings and extrapolations, in the order of the kernels' codes
#: (:data:`flexhdp.llr.kernels.UNIFORM`, ``TRICUBE``; ``LINEAR``, ``NEAREST``).
WEIGHTINGS = ("uniform", "tricube")
EXTRAPOLATIONS = ("linear", "nearest")


class _Derived(NamedTuple):
    name: str
    of: tuple[str, ...]
    power: int
    scale: float


class Structure:
    """The variables and settings of an :class:`~flexhdp.llr.LLR` and the changes of [P] Sec. IV.

    The LLR's constructor sets the state below; the methods here read and change it.
    """

    _mem: SampleMemory
    _capacity: int
    _k: int
    _tolerance: float
    _eps_eff: float
    _ridge: float
    _weighting: str
    _extrapolation: str
    _max_condition: float
    _fewer_than_k: str
    _fit_fewer: bool
    #: (2, n_outputs): low then high bounds of the outputs.
    _bounds: np.ndarray
    _input_names: tuple[str, ...]
    _output_names: tuple[str, ...]
    _derived: tuple[_Derived, ...]
    #: (3, n_derived): the inputs i, j (-1: a power) and the power of each derived input.
    _derived_table: np.ndarray
    # the kernels' records, rebuilt by _refresh_records
    _feature_map: FeatureMap
    _fit_settings: FitSettings
    _insert_settings: InsertSettings

    # ------------------------------------------------------------------ records
    def _refresh_derived(self) -> None:
        pos = {name: i for i, name in enumerate(self._input_names)}
        table = np.empty((3, len(self._derived)), dtype=np.int64)
        for col, d in enumerate(self._derived):
            table[:, col] = (pos[d.of[0]], pos[d.of[1]] if len(d.of) == 2 else -1, d.power)
        self._derived_table = table
        self._eps_eff = self._tolerance * math.sqrt(self.n_features)
        self._refresh_records()

    def _refresh_records(self) -> None:
        # the kernel arguments that change only with the structure or the settings, built once
        # so that a query or an insertion does not look each of them up
        self._feature_map = feature_map(self._mem.scales, self._derived_table)
        self._fit_settings = fit_settings(
            self._k,
            self._fit_fewer,
            self._ridge,
            self._bounds,
            WEIGHTINGS.index(self._weighting),
            EXTRAPOLATIONS.index(self._extrapolation),
            self._max_condition,
        )
        self._insert_settings = insert_settings(self._k, self._eps_eff, self._bounds)

    # ------------------------------------------------------------------ settings
    @property
    def k(self) -> int:
        """Number of neighbours of a fit; settable (an int in [1, capacity])."""
        return self._k

    @k.setter
    def k(self, value: int) -> None:
        v = check_int(value, "k", "LLR", low=1)
        if v > self._capacity:
            fail("k", "LLR", f"an int in [1, capacity = {self._capacity}]", value)
        self._k = v
        self._refresh_records()

    @property
    def capacity(self) -> int:
        """N_max kept by :meth:`purge`; settable (an int >= k)."""
        return self._capacity

    @capacity.setter
    def capacity(self, value: int) -> None:
        v = check_int(value, "capacity", "LLR", low=1)
        if v < self._k:
            fail("capacity", "LLR", f"an int >= k = {self._k}", value)
        self._capacity = v

    @property
    def tolerance(self) -> float:
        """Per-dimension insertion tolerance eps; settable (a finite real >= 0)."""
        return self._tolerance

    @tolerance.setter
    def tolerance(self, value: float) -> None:
        self._tolerance = check_real(value, "tolerance", "LLR", low=0.0)
        self._eps_eff = self._tolerance * math.sqrt(self.n_features)
        self._refresh_records()

    @property
    def effective_tolerance(self) -> float:
        """``tolerance * sqrt(n_features)``, the threshold on the mean neighbour distance."""
        return self._eps_eff

    @property
    def ridge(self) -> float:
        """Ridge weight of the fit."""
        return self._ridge

    @property
    def weighting(self) -> str:
        """Weights of the neighbours in the fit: ``"uniform"`` or ``"tricube"``."""
        return self._weighting

    @property
    def extrapolation(self) -> str:
        """Outside the neighbours' box: ``"linear"`` or ``"nearest"``."""
        return self._extrapolation

    @property
    def max_condition(self) -> float:
        """The conditioning guard of the fit (inf: none)."""
        return self._max_condition

    @property
    def fewer_than_k(self) -> str:
        """Behaviour with fewer than k samples: ``"zero"`` or ``"fit"``."""
        return self._fewer_than_k

    # ------------------------------------------------------------------ variables
    @property
    def n_inputs(self) -> int:
        """Number of base inputs (the length of a query)."""
        return len(self._input_names)

    @property
    def n_features(self) -> int:
        """Dimension of key space: base inputs plus derived inputs."""
        return len(self._input_names) + len(self._derived)

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return len(self._output_names)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the base inputs."""
        return self._input_names

    @property
    def derived_names(self) -> tuple[str, ...]:
        """Names of the derived inputs, in feature order after the base inputs."""
        return tuple(d.name for d in self._derived)

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Base then derived input names (the columns of :attr:`features`)."""
        return self._input_names + self.derived_names

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the outputs."""
        return self._output_names

    @property
    def scales(self) -> np.ndarray:
        """Key divisors of the base inputs, shape (n_inputs,) (a copy)."""
        return self._mem.scales[: self.n_inputs].copy()

    @property
    def feature_scales(self) -> np.ndarray:
        """Key divisors of every feature, shape (n_features,) (a copy)."""
        return self._mem.scales.copy()

    @property
    def output_bounds(self) -> np.ndarray | None:
        """``[low, high]`` per output, shape (n_outputs, 2), or None when no output is bounded."""
        if np.isinf(self._bounds).all():
            return None
        return self._bounds.T.copy()

    # ------------------------------------------------------------------ structural changes
    def _position(self, index: int | None, n: int, method: str) -> int:
        if index is None:
            return n
        i = check_int(index, "index", f"LLR.{method}", low=0)
        if i > n:
            fail("index", f"LLR.{method}", f"an int in [0, {n}]", index)
        return i

    def _new_name(self, name: Any, method: str) -> str:
        name = check_name(name, "name", f"LLR.{method}")
        taken = self.feature_names if method != "add_output" else self._output_names
        if name in taken:
            fail("name", f"LLR.{method}", f"a name not already in {taken}", name)
        return name

    def _load(
        self,
        x: np.ndarray,
        y: np.ndarray,
        ages: np.ndarray,
        traces: np.ndarray,
        scales: np.ndarray,
    ) -> None:
        self._mem.load(x, y, ages, traces, scales, max(self._capacity, x.shape[0]) + SLACK)

    def add_input(
        self,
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
        meth = "add_input"
        owner = f"LLR.{meth}"
        name = self._new_name(name, meth)
        sc = check_real(scale, "scale", owner, low=0.0, low_inclusive=False)
        method = check_choice(method, "method", owner, ("clone", "zero", "gauss"))
        mu = check_real(mean, "mean", owner)
        sd = check_real(std, "std", owner, low=0.0)
        nc = check_int(n_clones, "n_clones", owner, low=1)
        if method == "clone" and nc > 1 and sd == 0.0:
            fail("std", owner, "> 0 when cloning (copies would have identical keys)", std)
        if method != "zero":
            rng = check_generator(rng, "rng", owner)
        pos = self._position(index, self.n_inputs, meth)
        x, y, ages, tr = self._mem.snapshot()
        x2, y2, a2, t2 = gain_input(
            x, y, ages, tr, method=method, mean=mu, std=sd, n_clones=nc, rng=rng, index=pos
        )
        scales = np.insert(self._mem.scales, pos, sc)
        if method == "clone" and nc > 1:
            x2, y2, a2, t2 = merge_duplicate_keys(x2, x2 / scales, y2, a2, t2)
        self._input_names = (*self._input_names[:pos], name, *self._input_names[pos:])
        self._load(x2, y2, a2, t2, scales)
        self._refresh_derived()

    def remove_input(self, name: str) -> None:
        """Lose an input ([P] Sec. IV item 3): project the samples onto the other inputs.

        Samples whose keys become identical are merged into one at the position of the first:
        its input, the mean of their outputs, their minimum age and their maximum trace. So
        :meth:`add_input` followed by :meth:`remove_input` of the same name gives back the
        original memory exactly. A base input used by a derived input cannot be removed (remove
        the derived input first); at least one base input must remain.
        """
        owner = "LLR.remove_input"
        name = check_name(name, "name", owner)
        if name not in self._input_names:
            extra = " (use remove_derived_input)" if name in self.derived_names else ""
            fail("name", owner, f"one of the inputs {self._input_names}{extra}", name)
        users = [d.name for d in self._derived if name in d.of]
        if users:
            fail("name", owner, f"an input not used by the derived inputs {users}", name)
        if self.n_inputs == 1:
            fail("name", owner, "an input of an LLR with more than one input", name)
        pos = self._input_names.index(name)
        x, y, ages, tr = self._mem.snapshot()
        x2 = lose_column(x, pos)
        scales = np.delete(self._mem.scales, pos)
        x2, y2, a2, t2 = merge_duplicate_keys(x2, x2 / scales, y, ages, tr)
        self._input_names = self._input_names[:pos] + self._input_names[pos + 1 :]
        self._load(x2, y2, a2, t2, scales)
        self._refresh_derived()

    def add_output(
        self,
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
        meth = "add_output"
        owner = f"LLR.{meth}"
        name = self._new_name(name, meth)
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
        pos = self._position(index, self.n_outputs, meth)
        x, y, ages, tr = self._mem.snapshot()
        y2 = gain_output(y, method=method, mean=mu, std=sd, low=low, high=high, rng=rng, index=pos)
        self._bounds = np.insert(self._bounds, pos, [low, high], axis=1)
        self._output_names = (*self._output_names[:pos], name, *self._output_names[pos:])
        self._load(x, y2, ages, tr, self._mem.scales)
        self._refresh_records()

    def remove_output(self, name: str) -> None:
        """Lose an output ([P] Sec. IV item 4); the other outputs and all samples stay."""
        owner = "LLR.remove_output"
        name = check_name(name, "name", owner)
        if name not in self._output_names:
            fail("name", owner, f"one of the outputs {self._output_names}", name)
        if self.n_outputs == 1:
            fail("name", owner, "an output of an LLR with more than one output", name)
        pos = self._output_names.index(name)
        x, y, ages, tr = self._mem.snapshot()
        self._bounds = np.delete(self._bounds, pos, axis=1)
        self._output_names = self._output_names[:pos] + self._output_names[pos + 1 :]
        self._load(x, lose_column(y, pos), ages, tr, self._mem.scales)
        self._refresh_records()

    def add_derived_input(
        self, name: str, *, of: Sequence[str], scale: float, power: int = 2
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
        owner = "LLR.add_derived_input"
        name = self._new_name(name, "add_derived_input")
        if isinstance(of, str) or not isinstance(of, Sequence) or len(of) not in (1, 2):
            fail("of", owner, "a tuple of one or two base input names", of, TypeError)
        of_t = tuple(of)
        for o in of_t:
            if o not in self._input_names:
                fail("of", owner, f"names among the base inputs {self._input_names}", of)
        sc = check_real(scale, "scale", owner, low=0.0, low_inclusive=False)
        pw = check_int(power, "power", owner, low=2) if len(of_t) == 1 else 1
        d = _Derived(name, of_t, pw, sc)
        i = self._input_names.index(of_t[0])
        j = self._input_names.index(of_t[1]) if len(of_t) == 2 else -1
        x, y, ages, tr = self._mem.snapshot()
        col = derived_column(x[:, : self.n_inputs], i, j, pw)
        if not np.isfinite(col / sc).all():
            fail("of", owner, "inputs whose term is finite for every stored sample", of)
        x2 = np.concatenate([x, col[:, None]], axis=1)
        scales = np.append(self._mem.scales, sc)
        self._derived = (*self._derived, d)
        self._load(x2, y, ages, tr, scales)
        self._refresh_derived()

    def remove_derived_input(self, name: str) -> None:
        """Change the order back: drop a derived input. No samples merge (the term was a function
        of the remaining inputs)."""
        owner = "LLR.remove_derived_input"
        name = check_name(name, "name", owner)
        names = self.derived_names
        if name not in names:
            fail("name", owner, f"one of the derived inputs {names}", name)
        pos = names.index(name)
        x, y, ages, tr = self._mem.snapshot()
        col = self.n_inputs + pos
        scales = np.delete(self._mem.scales, col)
        self._derived = self._derived[:pos] + self._derived[pos + 1 :]
        self._load(lose_column(x, col), y, ages, tr, scales)
        self._refresh_derived()
