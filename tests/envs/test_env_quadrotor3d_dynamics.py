"""The 3D plant: the original's trajectories, equilibria, the quaternion and the exact symmetries.

The reference trajectories in tests/data/quadrotor3d_original.json were computed once, outside
this repository, by the original ``QuadRotor3DPlant.get_next_state`` (amchelmer/FHDP, Python 2.7
with numpy 1.12), from four starts: hover at 9 m under 50 random actions with Euler and with
RK4, a tumbling start with body rates about all three axes (flapping off), and the author's own
99-step test vector at dt = 0.005. They were run at the same precision as here, so the plant
must reproduce them to rounding (measured: 1.2e-14 over a whole trajectory).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from flexhdp.envs.attitude import euler_to_quaternion, quaternion_to_euler
from flexhdp.envs.quadrotor3d_dynamics import derivative, rotor_speeds, step
from flexhdp.envs.quadrotor3d_params import Quadrotor3DParams

DATA = Path(__file__).resolve().parents[1] / "data" / "quadrotor3d_original.json"
CASES = json.loads(DATA.read_text())["cases"]
P = Quadrotor3DParams()
S_HOVER = np.array([0, 0, -10, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0], dtype=float)


def _params(case: dict) -> Quadrotor3DParams:
    return Quadrotor3DParams(
        dt=case["dt"], integrator=case["integrator"], blade_flapping=case["blade_flapping"]
    )


def _actions(case: dict) -> np.ndarray:
    # The original's u = (collective, roll, pitch, yaw) is the env's (a1, a3, a2, a4).
    return np.asarray(case["actions_u"])[:, [0, 2, 1, 3]]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_reproduces_the_original_plant(case: dict) -> None:
    params = _params(case)
    ref = np.asarray(case["states"])
    actions = _actions(case)
    s = ref[0]
    for k, a in enumerate(actions):
        # each step from the original's own state, and the free trajectory
        np.testing.assert_allclose(step(ref[k], a, params), ref[k + 1], rtol=0, atol=1e-13)
        s = step(s, a, params)
    np.testing.assert_allclose(s, ref[-1], rtol=0, atol=1e-12)


def test_author_vector_derivative_and_rotor_speeds() -> None:
    # The original's own test vector (test_quad_rotor_3d_plant.py: DERIVATIVE, rotor speeds).
    s = np.array([0.4, 0.2, -0.1, 1.1, 1.2, -1.3, 0.662146043378, 0.1891370141, 0.0945685087871,
                  0.718920443639, 0.05, -0.013, 0.098])  # fmt: skip
    a = np.array([0.1, 0.08, -0.1, -0.05])  # u = (0.1, -0.1, 0.08, -0.05)
    np.testing.assert_allclose(
        rotor_speeds(a, P), [2262.36143631, 2144.1652219, 2025.96900749, 1848.67468588], atol=1e-7
    )
    expected = [1.1, 1.2, -1.3, -4.637556106981045, 0.987388233221743, 0.055248844646686,
                -0.039340831985, 0.025860490915, 0.0044013485, 0.028851552645,
                -21.042058323460186, 18.237995664161065, -0.077661295582294]  # fmt: skip
    # The author checks these to 6 decimals (assert_array_almost_equal), as printed there.
    np.testing.assert_allclose(derivative(s, a, P), expected, rtol=0, atol=1.5e-6)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_hover_is_an_equilibrium_at_any_heading(yaw: float) -> None:
    s = S_HOVER.copy()
    s[6:10] = euler_to_quaternion([0.0, 0.0, yaw])
    np.testing.assert_allclose(derivative(s, np.zeros(4), P), 0.0, atol=1e-12)


def test_control_authorities() -> None:
    # Pitch as in 2D (spec §8.4: 211.0159 a2 rad/s^2), roll the same about x, yaw 4 c_P w kappa.
    f = derivative(S_HOVER, [0, 0.1, 0, 0], P)
    assert f[11] == pytest.approx(21.10159, abs=5e-6)
    g = derivative(S_HOVER, [0, 0, 0.1, 0], P)
    assert g[10] == pytest.approx(21.10159, abs=5e-6)
    h = derivative(S_HOVER, [0, 0, 0, 0.1], P)
    w_lo, kappa = P.omega_lift_off, P.kappa
    expected = 0.5 * P.power_coefficient * 8 * w_lo * kappa * 0.1 / P.inertia_zz
    assert h[12] == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(h[[3, 4, 10, 11]], 0.0, atol=1e-12)


def test_pitch_command_has_a_reaction_torque() -> None:
    # omega_1^2 + omega_3^2 > omega_2^2 + omega_4^2 when a2 != 0: a yaw moment the 2D plant
    # discards (docs/fidelity.md): r_dot = -c_P (kappa a2)^2 / I_zz.
    f = derivative(S_HOVER, [0, 0.3, 0, 0], P)
    assert f[12] == pytest.approx(-P.power_coefficient * (P.kappa * 0.3) ** 2 / P.inertia_zz)
    assert f[12] < 0.0


def test_quaternion_stays_unit_to_rounding() -> None:
    rng = np.random.default_rng(5)
    s = S_HOVER.copy()
    s[10:] = [2.0, -3.0, 1.0]
    worst = 0.0
    for _ in range(500):
        s = step(s, rng.uniform([-0.5, -0.3, -0.3, -0.3], [0.5, 0.3, 0.3, 0.3]), P)
        worst = max(worst, abs(math.sqrt(float(s[6:10] @ s[6:10])) - 1.0))
    # Normalised after every step: a few ulp of 1 (measured 2.2e-16).
    assert worst <= 4 * np.finfo(float).eps


def _random_state(rng: np.random.Generator) -> np.ndarray:
    s = np.empty(13)
    s[:3] = [rng.normal(0, 2), rng.normal(0, 2), rng.uniform(-20, -1)]
    s[3:6] = rng.normal(0, 2, 3)
    s[6:10] = euler_to_quaternion(rng.uniform(-1.2, 1.2, 3))
    s[10:] = rng.normal(0, 2, 3)
    return s


def _yaw_pi(s: np.ndarray) -> np.ndarray:
    # Earth and body turned by pi about z: rotor 1 <-> 3, 2 <-> 4 (spins preserved).
    return s * np.array([-1, -1, 1, -1, -1, 1, 1, -1, -1, 1, -1, -1, 1])


def _diagonal_mirror(s: np.ndarray) -> np.ndarray:
    # Mirror in the vertical plane x = y of earth and body: rotor 1 <-> 2, 3 <-> 4. A mirror
    # reverses each rotor's spin, and 1 and 2 spin opposite, so each lands on a rotor of its
    # reversed spin. Axial vectors (body rates, the quaternion's vector part) go to -P v.
    x, y, z, vx, vy, vz, q0, q1, q2, q3, p, q, r = s
    return np.array([y, x, z, vy, vx, vz, q0, -q2, -q1, -q3, -q, -p, -r])


SYMMETRIES = {
    # state map, action map (a1, a2 pitch, a3 roll, a4 yaw)
    "yaw_pi": (_yaw_pi, np.array([1, -1, -1, 1])),
    "diagonal_mirror": (_diagonal_mirror, None),
}


@pytest.mark.parametrize("name", list(SYMMETRIES))
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_symmetric_inputs_give_symmetric_trajectories(name: str, integrator: str) -> None:
    """Exact symmetries of the model, up to the rounding of reordered sums.

    A mirror through two opposite rotors (y -> -y) is *not* one: it reverses the spins and so
    the reaction torque; the diagonal mirror, which swaps pitch and roll, is.
    """
    smap, amap = SYMMETRIES[name]
    params = Quadrotor3DParams(integrator=integrator)
    rng = np.random.default_rng(11)
    for _ in range(8):
        s = _random_state(rng)
        m = smap(s)
        for _ in range(40):
            a = rng.uniform([-0.5, -0.3, -0.3, -0.3], [0.5, 0.3, 0.3, 0.3])
            a_m = a * amap if amap is not None else np.array([a[0], -a[2], -a[1], -a[3]])
            s, m = step(s, a, params), step(m, a_m, params)
        np.testing.assert_allclose(m, smap(s), rtol=0, atol=1e-10)


def test_euler_conversions_round_trip() -> None:
    rng = np.random.default_rng(2)
    for _ in range(200):
        e = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        q = euler_to_quaternion(e)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
        np.testing.assert_allclose(quaternion_to_euler(q), e, atol=1e-12)
        np.testing.assert_allclose(quaternion_to_euler(3.0 * q), e, atol=1e-12)
    # Past the vertical, pitch reads back below 90 degrees with roll and yaw turned by pi.
    back = quaternion_to_euler(euler_to_quaternion([0.0, 2.0, 0.0]))
    np.testing.assert_allclose(np.abs(back), [math.pi, math.pi - 2.0, math.pi], atol=1e-12)


def test_bad_input_to_the_pure_functions() -> None:
    with pytest.raises(ValueError, match=r"'s' parameter must be a float array of shape \(13,\)"):
        step(S_HOVER[:12], np.zeros(4), P)
    with pytest.raises(ValueError, match=r"'a' parameter must be a float array of shape \(4,\)"):
        derivative(S_HOVER, np.zeros(2), P)
    bad = S_HOVER.copy()
    bad[4] = math.nan
    with pytest.raises(ValueError, match="'s' parameter must contain only finite values"):
        step(bad, np.zeros(4), P)
    zero_q = S_HOVER.copy()
    zero_q[6] = 0.0
    with pytest.raises(ValueError, match="quaternion of non-zero norm"):
        step(zero_q, np.zeros(4), P)
    with pytest.raises(ValueError, match="'params' parameter must be a Quadrotor3DParams"):
        step(S_HOVER, np.zeros(4), np.zeros(18))
    with pytest.raises(ValueError, match="'q' parameter must be a quaternion of non-zero norm"):
        quaternion_to_euler(np.zeros(4))
