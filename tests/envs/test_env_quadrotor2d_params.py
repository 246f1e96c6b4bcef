"""Quadrotor2DParams: defaults and derived constants (spec quadrotor_plant.md §3), validation."""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest

from flexhdp.envs.quadrotor2d_params import N_PACKED, P_KAPPA, P_KT, P_OMEGA_LO, Quadrotor2DParams


def test_derived_constants_match_spec() -> None:
    p = Quadrotor2DParams()
    assert p.k_T == pytest.approx(2.78584e-7, rel=2e-6)
    # The same coefficient per (rad/s)^2.
    assert p.k_T * (30.0 / math.pi) ** 2 == pytest.approx(2.54038e-5, rel=2e-6)
    assert p.omega_lift_off == pytest.approx(1922.547, abs=5e-4)
    assert p.kappa == pytest.approx(1477.453, abs=5e-4)
    assert p.omega_lift_off + p.kappa == pytest.approx(3400.0, abs=1e-9)
    assert p.disk_area == pytest.approx(0.0314159, abs=1e-7)
    assert p.inertia_yy == pytest.approx(2 * 0.05 * 0.15**2, rel=1e-12)
    assert p.mass == pytest.approx(0.22 + 4 * 0.05, rel=1e-12)
    # Four rotors at lift-off carry exactly m g.
    assert 4 * p.k_T * p.omega_lift_off**2 == pytest.approx(p.mass * p.gravity, rel=1e-12)


def test_paper_rounding_1920_sinks() -> None:
    # Spec §8: at 1920 RPM four rotors give 4.1079 N against m g = 4.1188 N, 0.26 % short.
    p = Quadrotor2DParams()
    thrust = 4 * p.k_T * 1920.0**2
    assert thrust == pytest.approx(4.1079, abs=1e-4)
    assert p.mass * p.gravity == pytest.approx(4.1188, abs=1e-4)
    assert 1.0 - thrust / (p.mass * p.gravity) == pytest.approx(0.0026, abs=5e-5)
    # The resulting sink rate g (1 - T / m g) is 0.0260 m/s^2 (the spec prints 0.0255).
    assert p.gravity - thrust / p.mass == pytest.approx(0.0260, abs=1e-4)


def test_defaults_are_the_papers() -> None:
    p = Quadrotor2DParams()
    assert p.blade_flapping is True
    assert p.dt == 0.02
    assert p.integrator == "euler"


def test_derived_quantities_follow_the_inputs() -> None:
    heavy = Quadrotor2DParams(mass=0.5)
    assert heavy.omega_lift_off > Quadrotor2DParams().omega_lift_off
    assert 4 * heavy.k_T * heavy.omega_lift_off**2 == pytest.approx(0.5 * heavy.gravity)
    assert heavy.kappa == pytest.approx(3400.0 - heavy.omega_lift_off)


def test_packed_array_is_cached_read_only_and_consistent() -> None:
    p = Quadrotor2DParams()
    arr = p.as_array()
    assert arr.shape == (N_PACKED,)
    assert arr.dtype == np.float64
    assert p.as_array() is arr
    assert not arr.flags.writeable
    assert arr[P_KT] == p.k_T
    assert arr[P_OMEGA_LO] == p.omega_lift_off
    assert arr[P_KAPPA] == p.kappa
    assert not np.array_equal(arr, Quadrotor2DParams(integrator="rk4").as_array())


def test_frozen_and_picklable() -> None:
    p = Quadrotor2DParams(dt=0.01)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.dt = 0.02  # type: ignore[misc]
    q = pickle.loads(pickle.dumps(p))
    assert q == p
    np.testing.assert_array_equal(q.as_array(), p.as_array())


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("mass", 0.0),
        ("mass", -0.42),
        ("dt", 0.0),
        ("dt", -0.02),
        ("dt", math.inf),
        ("arm_length", 0.0),
        ("inertia_yy", -1e-3),
        ("rotor_radius", 0.0),
        ("power_coefficient", 0.0),
        ("gravity", math.nan),
        ("air_density", -1.0),
        ("body_area", -0.04),
        ("flapping_angle_gain", -0.25),
        ("rotor_speed_min", -1.0),
        ("lift_edge_angle", 95.0),
        ("integrator", "rk45"),
        ("integrator", "Euler"),
    ],
)
def test_non_physical_parameters_are_rejected(name: str, value: object) -> None:
    with pytest.raises(
        ValueError, match=f"The '{name}' parameter of Quadrotor2DParams must be"
    ) as e:
        Quadrotor2DParams(**{name: value})  # type: ignore[arg-type]
    assert repr(value) in str(e.value) or str(value) in str(e.value)


@pytest.mark.parametrize(
    ("name", "value"),
    [("mass", "heavy"), ("dt", None), ("blade_flapping", 1), ("blade_flapping", "yes")],
)
def test_wrong_types_are_rejected(name: str, value: object) -> None:
    with pytest.raises(TypeError, match=f"The '{name}' parameter of Quadrotor2DParams must be"):
        Quadrotor2DParams(**{name: value})  # type: ignore[arg-type]


def test_rotor_limit_below_lift_off_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"'rotor_speed_max'.*lift-off speed 1922\.547"):
        Quadrotor2DParams(rotor_speed_max=1500.0)
    with pytest.raises(ValueError, match="'rotor_speed_max'"):
        Quadrotor2DParams(rotor_speed_min=3400.0, rotor_speed_max=3400.0)


def test_unknown_field_is_rejected() -> None:
    with pytest.raises(TypeError, match="masss"):
        Quadrotor2DParams(masss=0.4)  # type: ignore[call-arg]
