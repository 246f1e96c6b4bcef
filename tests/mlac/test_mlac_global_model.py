"""The global plant model (recursive least squares on features, [agent.global_model]):
against batch least squares, its Jacobian, and the structural changes that forget nothing."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

import flexhdp.envs  # noqa: F401 - registers the env ids
from flexhdp.config import GlobalModelConfig, apply_overrides, config_to_dict, load_config
from flexhdp.llr import Rule
from flexhdp.mlac.agent import MLACAgent
from flexhdp.mlac.global_model import GlobalPlantModel
from flexhdp.mlac.task import TaskSpec
from flexhdp.training import run_trial

SCALES = np.array([2.0, 0.5, 1.5])
NAMES = ("u", "v", "w")


def _phi(x: np.ndarray, basis: str, scales: np.ndarray = SCALES) -> np.ndarray:
    """The basis recomputed by hand: [u, (u_i u_j, i <= j), 1] of u = x / w."""
    u = x / scales
    quad = [u[i] * u[j] for i, j in itertools.combinations_with_replacement(range(u.size), 2)]
    return np.array([*u, *(quad if basis == "quadratic" else []), 1.0])


def _data(n: int, n_in: int = 3, n_out: int = 2, seed: int = 0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2.0, 2.0, (n, n_in))
    y = np.stack([np.sin(x[:, 0]) + x[:, 1] * x[:, 2], 0.3 * x[:, 0] - x[:, 2] ** 2], axis=1)
    return x, y[:, :n_out] + rng.normal(0.0, 0.01, (n, n_out))


def _fit(model: GlobalPlantModel, x: np.ndarray, y: np.ndarray) -> None:
    for xi, yi in zip(x, y, strict=True):
        model.add(xi, yi, rule=Rule.NEW_KEY, validate=False)


@pytest.mark.parametrize("basis", ["linear", "quadratic"])
@pytest.mark.parametrize("forgetting", [1.0, 0.97])
def test_rls_equals_weighted_ridge_regression(basis: str, forgetting: float) -> None:
    # RLS from P_0 = prior I minimises sum_t lambda^(n-1-t) (y_t - theta phi_t)^2
    # + lambda^n / prior ||theta||^2: its closed form, recomputed here with numpy
    prior = 50.0
    x, y = _data(80)
    model = GlobalPlantModel(NAMES, ("a", "b"), SCALES, GlobalModelConfig(basis, forgetting, prior))
    _fit(model, x, y)
    phi = np.array([_phi(xi, basis) for xi in x])
    n = len(x)
    weights = forgetting ** np.arange(n - 1, -1, -1)
    gram = phi.T @ (weights[:, None] * phi) + forgetting**n / prior * np.eye(phi.shape[1])
    theta = np.linalg.solve(gram, phi.T @ (weights[:, None] * y)).T
    np.testing.assert_allclose(model.theta, theta, rtol=1e-7, atol=1e-9)
    assert len(model) == n
    q = model.query(x[3])
    np.testing.assert_allclose(q.value, theta @ _phi(x[3], basis), rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("basis", ["linear", "quadratic"])
def test_the_jacobian_is_the_derivative_of_the_prediction(basis: str) -> None:
    x, y = _data(40)
    model = GlobalPlantModel(NAMES, ("a", "b"), SCALES, GlobalModelConfig(basis))
    _fit(model, x, y)
    at = np.array([0.4, -1.1, 0.7])
    jac = model.query(at).jacobian
    h = 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        fd = (model.query(at + e).value - model.query(at - e).value) / (2 * h)
        np.testing.assert_allclose(jac[:, i], fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("basis", ["linear", "quadratic"])
def test_gaining_an_input_forgets_nothing(basis: str) -> None:
    # A model that had input v all along, on data measured with v = 0, holds the same weights
    # and covariances as one that gains v afterwards: v's features were 0 on every sample.
    cfg = GlobalModelConfig(basis, 1.0, 20.0)
    x, y = _data(60)
    x[:, 1] = 0.0
    grown = GlobalPlantModel(("u", "w"), ("a", "b"), SCALES[[0, 2]], cfg)
    _fit(grown, x[:, [0, 2]], y)
    before = grown.query(x[5][[0, 2]]).value
    grown.add_input("v", scale=SCALES[1], index=1)
    assert grown.input_names == NAMES
    np.testing.assert_allclose(grown.query(x[5]).value, before, rtol=1e-12, atol=1e-14)
    full = GlobalPlantModel(NAMES, ("a", "b"), SCALES, cfg)
    _fit(full, x, y)
    np.testing.assert_allclose(grown.theta, full.theta, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(grown.covariance, full.covariance, rtol=1e-9, atol=1e-12)
    # and both learn alike from samples where v moves
    x2, y2 = _data(30, seed=1)
    _fit(grown, x2, y2)
    _fit(full, x2, y2)
    np.testing.assert_allclose(grown.theta, full.theta, rtol=1e-7, atol=1e-10)


def test_losing_an_input_keeps_the_marginal_of_the_other_weights() -> None:
    x, y = _data(50)
    model = GlobalPlantModel(NAMES, ("a", "b"), SCALES, GlobalModelConfig("quadratic"))
    _fit(model, x, y)
    keep = [f for f, t in enumerate(model._terms) if 1 not in t]
    theta, cov = model.theta[:, keep].copy(), model.covariance[:, keep][:, :, keep].copy()
    model.remove_input("v")
    assert model.input_names == ("u", "w") and model.n_features == len(keep)
    np.testing.assert_array_equal(model.theta, theta)
    np.testing.assert_array_equal(model.covariance, cov)


def test_a_new_output_learns_as_a_fresh_model_while_the_others_keep_theirs() -> None:
    cfg = GlobalModelConfig("linear", 1.0, 100.0)
    x, y = _data(40)
    model = GlobalPlantModel(NAMES, ("a",), SCALES, cfg)
    _fit(model, x, y[:, :1])
    old = model.theta.copy()
    model.add_output("b")
    np.testing.assert_array_equal(model.theta[0], old[0])
    np.testing.assert_array_equal(model.theta[1], 0.0)
    x2, y2 = _data(25, seed=2)
    _fit(model, x2, y2)
    fresh = GlobalPlantModel(NAMES, ("b",), SCALES, cfg)
    _fit(fresh, x2, y2[:, 1:])
    np.testing.assert_allclose(model.theta[1], fresh.theta[0], rtol=1e-9, atol=1e-12)
    model.remove_output("a")
    assert model.output_names == ("b",) and model.theta.shape[0] == 1


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda m: m.add_input("u", scale=1.0), "not an input"),
        (lambda m: m.add_input("z", scale=0.0), r"'scale'.*> 0"),
        (lambda m: m.add_input("z", scale=1.0, index=9), r"'index'.*\[0, 3\]"),
        (lambda m: m.add_input("z", scale=1.0, method="gauss"), "'method'"),
        (lambda m: m.remove_input("z"), "one of"),
        (lambda m: m.add_output("a"), "not an output"),
        (lambda m: m.remove_output("z"), "one of"),
        (lambda m: m.query([1.0, 2.0]), "3 finite inputs"),
    ],
)
def test_bad_calls_name_the_parameter(call, match: str) -> None:
    model = GlobalPlantModel(NAMES, ("a", "b"), SCALES, GlobalModelConfig())
    with pytest.raises(ValueError, match=match):
        call(model)


GLOBAL = [
    'agent.global_model={basis = "quadratic"}',
    'agent.model_inputs="states"',
    "agent.model.tolerance=0",
    "curriculum.model_on_expansion=neutral",
]


def test_the_config_table_is_left_out_when_unset_and_round_trips() -> None:
    paper = load_config("paper-ffa")
    assert "global_model" not in config_to_dict(paper)["agent"]
    cfg = apply_overrides(paper, GLOBAL[:1])
    assert cfg.agent.global_model == GlobalModelConfig("quadratic", 1.0, 1e3)
    assert config_to_dict(cfg)["agent"]["global_model"] == {
        "basis": "quadratic",
        "forgetting": 1.0,
        "prior": 1000.0,
    }
    with pytest.raises(ValueError, match=r"'forgetting' parameter of \[agent.global_model\]"):
        apply_overrides(paper, ["agent.global_model={forgetting = 0}"])


def test_the_agent_keeps_its_global_model_through_an_expansion() -> None:
    task = TaskSpec.from_env(gym.make("flexhdp/Quadrotor2D-v0"))
    cfg = apply_overrides(load_config("paper-ffa"), GLOBAL)
    rng = np.random.default_rng(3)
    agent = MLACAgent(task, cfg.agent, ["z", "zdot"], ["a1"], rng)
    assert isinstance(agent.model, GlobalPlantModel)
    for _ in range(30):
        agent.model.add(
            rng.uniform(-2, 2, 3), rng.normal(0, 0.05, 2), rule=Rule.NEW_KEY, validate=False
        )
    s = np.zeros(6)
    s[1], s[3] = -9.5, 0.4
    before = agent.predict_next(s, np.array([0.1]))
    agent.add_state("theta", model_expansion="neutral", rng=rng)
    agent.add_action("a2", model_expansion="neutral", rng=rng)
    assert agent.model.input_names == ("z", "zdot", "theta", "a1", "a2")
    assert agent.model.output_names == ("z", "zdot", "theta")
    after = agent.predict_next(s, np.array([0.1, 0.0]))
    np.testing.assert_allclose(after[:2], before, rtol=1e-12, atol=1e-14)
    assert len(agent.model) == 30  # nothing emptied


def test_a_training_run_with_the_global_model_learns_every_step() -> None:
    cfg = apply_overrides(
        load_config("paper-ffa"),
        [*GLOBAL, "episodes=4", "curriculum.phases.0.start_episode=3"],
    )
    result = run_trial(cfg, np.random.SeedSequence(4))
    assert np.all(np.isfinite(result.returns))
    # with tolerance 0 the model learns from every step: its size is the steps so far
    np.testing.assert_array_equal(result.memory_sizes["model"], np.cumsum(result.steps))
