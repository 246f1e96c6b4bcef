"""A parametric plant model that survives expansion: recursive least squares on features.

The paper's plant model is an LLR memory of measured transitions; when the agent gains a
variable, the memory is emptied and refilled during hold episodes without actor updates
(Section IV.B). Its future work (Section VII) suggests a global, parametric approximator, which
"likely speeds up learning as no in-between episodes without actor updates are required". This
module is one: the increment of every active state over one step is linear in a fixed feature
basis of the model's inputs,

    Delta s_j = theta_j^T phi(x / w),    phi(u) = [u, 1] ("linear") or [u, u_i u_j (i <= j), 1],

with w the keys' scales of ``[agent] scales``, learned online by recursive least squares with
forgetting factor lambda (each output j its own covariance P_j, started at ``prior I``):

    k_j = P_j phi / (lambda + phi^T P_j phi),   theta_j += k_j (y_j - theta_j^T phi),
    P_j = (P_j - k_j phi^T P_j) / lambda.

Gaining a variable extends the basis without forgetting: the new features (the new input, its
products) get weight 0 and covariance ``prior`` (uncorrelated with the rest), so every
prediction with the new input at 0, the value it was measured at while inactive, is unchanged;
a new output (the increment of a new state) gets weights 0 and a covariance of its own, so it
learns at the rate of a fresh model while the others keep theirs. Losing an input drops its
features (their marginal, the rows and columns of P). The Jacobian of eq. 14 is
``Theta dphi/dx``.

:class:`GlobalPlantModel` answers the calls the agent makes of its LLR plant model (queries
with a Jacobian, insertion, ageing, purging, structural changes), so :class:`~flexhdp.mlac.agent
.MLACAgent` uses either; its length is the number of samples it learned from.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from flexhdp._types import Array
from flexhdp._validation import check_choice, fail
from flexhdp.config import GLOBAL_BASES, AgentConfig, GlobalModelConfig
from flexhdp.llr import LLR, LLRQuery, Rule
from flexhdp.mlac.variables import fit_options, scales

__all__ = ["GlobalPlantModel", "PlantModel", "plant_model"]

_NO_INDICES = np.empty(0, dtype=np.int64)
_NO_DISTANCES = np.empty(0, dtype=np.float64)


def plant_model(config: AgentConfig, inputs: Sequence[str], states: Sequence[str]) -> PlantModel:
    """The agent's plant model, ``inputs`` (model input states, then actions) -> increments of
    ``states``: the LLR memory of ``[agent.model]`` (the paper), or the global model of
    ``[agent.global_model]`` where the configuration has one."""
    w = scales(config, list(inputs))
    if config.global_model is not None:
        return GlobalPlantModel(inputs, states, w, config.global_model, k=config.model.k)
    return LLR(
        len(inputs),
        len(states),
        k=config.model.k,
        capacity=config.model.capacity,
        scales=w,
        tolerance=0.0,
        **fit_options(config),
        input_names=tuple(inputs),
        output_names=tuple(states),
    )


def _features(n_inputs: int, basis: str) -> list[tuple[int, ...]]:
    """The basis as index tuples: (i,) for u_i, (i, j) for u_i u_j, () for the constant 1."""
    linear = [(i,) for i in range(n_inputs)]
    if basis == "linear":
        return [*linear, ()]
    pairs = list(itertools.combinations_with_replacement(range(n_inputs), 2))
    return [*linear, *pairs, ()]


class GlobalPlantModel:
    """Recursive least squares on a feature basis: (inputs) -> increments of the states.

    Parameters
    ----------
    input_names, output_names : sequence of str
        The model's inputs (model input states, then actions) and outputs (the active states).
    scales : array_like, shape (n_inputs,)
        Key scale w of each input (> 0); the features are of x / w.
    config : GlobalModelConfig
        Basis, forgetting factor and prior.
    k : int
        The agent's insertion rule learns from every sample while the model holds fewer than k
        (as it does for an LLR memory), then from those it predicted worse than the tolerance.

    Attributes
    ----------
    theta : ndarray, shape (n_outputs, n_features)
    covariance : ndarray, shape (n_outputs, n_features, n_features)
    capacity, tolerance : float
        Unused; kept so that a curriculum phase may set them as on an LLR memory.
    """

    def __init__(
        self,
        input_names: Sequence[str],
        output_names: Sequence[str],
        scales: Sequence[float] | Array,
        config: GlobalModelConfig,
        *,
        k: int = 1,
    ) -> None:
        if not isinstance(config, GlobalModelConfig):
            fail("config", "GlobalPlantModel", "a GlobalModelConfig", config, TypeError)
        self.basis = check_choice(config.basis, "basis", "GlobalPlantModel", GLOBAL_BASES)
        self.forgetting = config.forgetting
        self.prior = config.prior
        self.input_names = tuple(input_names)
        self.output_names = tuple(output_names)
        w = np.asarray(scales, dtype=np.float64).reshape(-1)
        if w.shape != (len(self.input_names),) or not np.all(w > 0):
            fail("scales", "GlobalPlantModel", "one scale > 0 per input", w)
        self._scales = w
        self.k = k
        self.capacity = np.inf
        self.tolerance = 0.0
        self._terms = _features(len(self.input_names), self.basis)
        self.clear()

    # ----------------------------------------------------------------------------------------
    # sizes

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    def n_outputs(self) -> int:
        return len(self.output_names)

    @property
    def n_features(self) -> int:
        return len(self._terms)

    def __len__(self) -> int:
        """Samples learned from since the model was built or cleared."""
        return self._n

    # ----------------------------------------------------------------------------------------
    # features

    def _phi(self, x: Array) -> tuple[Array, Array]:
        """phi(x / w) and its Jacobian d phi / d x, shape (n_features, n_inputs)."""
        u = np.asarray(x, dtype=np.float64) / self._scales
        phi = np.empty(self.n_features)
        d = np.zeros((self.n_features, self.n_inputs))
        for f, term in enumerate(self._terms):
            if not term:
                phi[f] = 1.0
            elif len(term) == 1:
                phi[f] = u[term[0]]
                d[f, term[0]] = 1.0
            else:
                i, j = term
                phi[f] = u[i] * u[j]
                d[f, i] += u[j]
                d[f, j] += u[i]
        return phi, d / self._scales

    # ----------------------------------------------------------------------------------------
    # queries and learning (the calls the agent makes of its plant model)

    def query_unchecked(self, x: Array, reset_age: bool = False) -> LLRQuery:
        """The predicted increments at ``x`` and their Jacobian d y / d x (``reset_age``: no
        ages here)."""
        phi, d = self._phi(x)
        return LLRQuery(
            self.theta @ phi, self.theta @ d, _NO_INDICES, _NO_DISTANCES, self._n >= self.k
        )

    def query(self, x: Array) -> LLRQuery:
        """:meth:`query_unchecked` after checking ``x``'s shape and values."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.n_inputs,) or not np.all(np.isfinite(x)):
            fail("x", "GlobalPlantModel.query", f"{self.n_inputs} finite inputs", x)
        return self.query_unchecked(x)

    def add(
        self,
        x: Array,
        y: Array,
        query: LLRQuery | None = None,
        *,
        rule: Rule = Rule.NEW_KEY,
        validate: bool = True,
    ) -> bool:
        """One RLS update of every output towards the measured increments ``y`` at ``x``.

        The call of :meth:`LLR.add <flexhdp.llr.LLR.add>`; ``query``, ``rule`` and
        ``validate`` are taken for that and unused: every sample updates the weights, and none
        is stored. Returns True.
        """
        phi, _ = self._phi(x)
        lam = self.forgetting
        p_phi = self.covariance @ phi  # (n_out, n_f)
        gain = p_phi / (lam + p_phi @ phi)[:, None]
        self.theta += gain * (np.asarray(y, dtype=np.float64) - self.theta @ phi)[:, None]
        # P_j <- (P_j - k_j (P_j phi)^T) / lambda; P_j phi is its row phi^T P_j (P symmetric)
        self.covariance -= gain[:, :, None] * p_phi[:, None, :]
        if lam != 1.0:
            self.covariance /= lam
        self._n += 1
        return True

    def age(self, dt: float) -> None:
        """Nothing: the model forgets by its factor lambda, not by age."""

    def purge(self, rng: np.random.Generator, *, max_age: float = np.inf) -> None:
        """Nothing: the model holds weights, not samples."""

    def clear(self) -> None:
        """Forget everything: weights 0, covariances ``prior I``, no samples."""
        self.theta = np.zeros((self.n_outputs, self.n_features))
        self.covariance = np.tile(
            self.prior * np.eye(self.n_features), (self.n_outputs, 1, 1)
        ).reshape(self.n_outputs, self.n_features, self.n_features)
        self._n = 0

    # ----------------------------------------------------------------------------------------
    # structural changes (the calls of flexhdp.mlac.model_expansion)

    def add_input(
        self,
        name: str,
        *,
        scale: float,
        method: str = "zero",
        index: int | None = None,
        **_: object,
    ) -> None:
        """Gain input ``name`` at ``index`` (last by default). Its features start at weight 0
        and covariance ``prior``, so predictions with the input at 0 are unchanged. "clone" is
        "zero" here: there are no samples to copy."""
        check_choice(method, "method", "GlobalPlantModel.add_input", ("zero", "clone"))
        if name in self.input_names:
            fail("name", "GlobalPlantModel.add_input", "a name that is not an input", name)
        at = self.n_inputs if index is None else int(index)
        if not 0 <= at <= self.n_inputs:
            fail("index", "GlobalPlantModel.add_input", f"in [0, {self.n_inputs}]", index)
        if not scale > 0:
            fail("scale", "GlobalPlantModel.add_input", "> 0", scale)
        # old input i becomes i + 1 from ``at`` on; each old feature keeps its weights
        shift = {i: i + (i >= at) for i in range(self.n_inputs)}
        old = [tuple(sorted(shift[i] for i in term)) for term in self._terms]
        names = list(self.input_names)
        names.insert(at, name)
        self.input_names = tuple(names)
        self._scales = np.insert(self._scales, at, float(scale))
        self._reshape(old, _features(self.n_inputs, self.basis))

    def remove_input(self, name: str) -> None:
        """Lose input ``name`` and every feature of it (the marginal of the others' weights)."""
        if name not in self.input_names:
            fail("name", "GlobalPlantModel.remove_input", f"one of {self.input_names}", name)
        at = self.input_names.index(name)
        shift = {i: i - (i > at) for i in range(self.n_inputs) if i != at}
        old = [
            tuple(sorted(shift[i] for i in term)) if at not in term else None
            for term in self._terms
        ]
        self.input_names = tuple(n for n in self.input_names if n != name)
        self._scales = np.delete(self._scales, at)
        self._reshape(old, _features(self.n_inputs, self.basis))

    def add_output(self, name: str, *, method: str = "zero", **_: object) -> None:
        """Gain output ``name`` (a new state's increment): weights 0, a fresh covariance."""
        check_choice(method, "method", "GlobalPlantModel.add_output", ("zero",))
        if name in self.output_names:
            fail("name", "GlobalPlantModel.add_output", "a name that is not an output", name)
        self.output_names = (*self.output_names, name)
        self.theta = np.vstack([self.theta, np.zeros((1, self.n_features))])
        fresh = self.prior * np.eye(self.n_features)[None]
        self.covariance = np.concatenate([self.covariance, fresh])

    def remove_output(self, name: str) -> None:
        """Lose output ``name`` with its weights."""
        if name not in self.output_names:
            fail("name", "GlobalPlantModel.remove_output", f"one of {self.output_names}", name)
        j = self.output_names.index(name)
        self.output_names = tuple(n for n in self.output_names if n != name)
        self.theta = np.delete(self.theta, j, axis=0)
        self.covariance = np.delete(self.covariance, j, axis=0)

    def _reshape(self, old: Sequence[tuple[int, ...] | None], new: list[tuple[int, ...]]) -> None:
        """Carry the weights and covariances of the features ``old`` (renumbered; None: dropped)
        into the basis ``new``; features new to it start at 0 and ``prior``."""
        position = {term: f for f, term in enumerate(new)}
        kept = [(f, position[t]) for f, t in enumerate(old) if t is not None]
        src = np.array([f for f, _ in kept], dtype=np.int64)
        dst = np.array([g for _, g in kept], dtype=np.int64)
        theta = np.zeros((self.n_outputs, len(new)))
        theta[:, dst] = self.theta[:, src]
        cov = np.tile(self.prior * np.eye(len(new)), (self.n_outputs, 1, 1))
        cov[:, dst[:, None], dst[None, :]] = self.covariance[:, src[:, None], src[None, :]]
        self._terms = new
        self.theta, self.covariance = theta, cov


#: The agent's plant model: the paper's LLR memory or the global model.
PlantModel = LLR | GlobalPlantModel
