"""Physical and numerical parameters of the 2D AR.Drone 2.0 plant, and their packed layout.

:class:`Quadrotor2DParams` is the frozen, validated dataclass the dynamics, the hover environment
and the optimal-control reference share (Helmer et al. 2018, Section V; spec quadrotor_plant.md §3).
The compiled kernels of :mod:`flexhdp.envs.quadrotor2d_dynamics` read it as one float array
(:meth:`Quadrotor2DParams.as_array`); the ``P_*`` constants give that array's layout.

The airframe and rotor fields the 2D and the 3D plant share live in :class:`AirframeParams`;
:class:`Quadrotor2DParams` adds the 2D pitch representation, and
:class:`~flexhdp.envs.quadrotor3d_params.Quadrotor3DParams` the roll and yaw terms. The shared
fields take the first ``N_SHARED`` slots of both packed arrays, at the same indices.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_bool, check_choice, check_real

__all__ = ["AirframeParams", "Quadrotor2DParams"]

# Layout of the packed parameter array the compiled kernels read (Quadrotor2DParams.as_array()).
P_G, P_RHO, P_MASS, P_ARM, P_IYY, P_KT = 0, 1, 2, 3, 4, 5
P_OMEGA_LO, P_KAPPA, P_OMEGA_MIN, P_OMEGA_MAX = 6, 7, 8, 9
P_BETA, P_MBF, P_AREA, P_EDGE, P_FLAP, P_DT, P_RK4 = 10, 11, 12, 13, 14, 15, 16
#: Slots 0..N_SHARED-1 hold the fields of AirframeParams, in the 2D and the 3D layout alike.
N_SHARED = 17
P_FOLD = 17
N_PACKED = 18
# The environment appends its action Box to the packed parameters for its transition kernels.
P_A_LOW, P_A_HIGH = 18, 20
N_TASK_PACKED = 22


@dataclasses.dataclass(frozen=True)
class AirframeParams:
    """The AR.Drone 2.0 fields shared by the 2D and the 3D plant (spec quadrotor_plant.md §3).

    Every field is validated on construction (errors name the concrete class); derived quantities
    are properties. The fields are documented in :class:`Quadrotor2DParams`.
    """

    gravity: float = 9.80665
    air_density: float = 1.225
    mass: float = 0.42
    arm_length: float = 0.15
    inertia_yy: float = 2.25e-3
    rotor_radius: float = 0.10
    power_coefficient: float = 5.3e-10
    rotor_speed_min: float = 0.0
    rotor_speed_max: float = 3400.0
    flapping_angle_gain: float = 0.25
    flapping_moment_gain: float = 0.01
    body_area: float = 0.04
    lift_edge_angle: float = 85.0
    blade_flapping: bool = True
    dt: float = 0.02
    integrator: str = "euler"

    INTEGRATORS: ClassVar[tuple[str, ...]] = ("euler", "rk4")

    def __post_init__(self) -> None:
        owner = type(self).__name__
        positive = (
            "gravity",
            "air_density",
            "mass",
            "arm_length",
            "inertia_yy",
            "rotor_radius",
            "power_coefficient",
            "dt",
        )
        for name in positive:
            value = check_real(getattr(self, name), name, owner, low=0.0, low_inclusive=False)
            object.__setattr__(self, name, value)
        for name in ("flapping_angle_gain", "flapping_moment_gain", "body_area"):
            object.__setattr__(self, name, check_real(getattr(self, name), name, owner, low=0.0))
        lo = check_real(self.rotor_speed_min, "rotor_speed_min", owner, low=0.0)
        object.__setattr__(self, "rotor_speed_min", lo)
        hi = check_real(self.rotor_speed_max, "rotor_speed_max", owner, low=lo, low_inclusive=False)
        object.__setattr__(self, "rotor_speed_max", hi)
        edge = check_real(
            self.lift_edge_angle, "lift_edge_angle", owner, low=0.0, high=90.0, low_inclusive=False
        )
        object.__setattr__(self, "lift_edge_angle", edge)
        object.__setattr__(
            self, "blade_flapping", check_bool(self.blade_flapping, "blade_flapping", owner)
        )
        check_choice(self.integrator, "integrator", owner, self.INTEGRATORS)
        self._check_subclass_fields(owner)
        w_lo = self.omega_lift_off
        if not lo < w_lo < hi:
            raise ValueError(
                f"The 'rotor_speed_max' parameter of {owner} must exceed the lift-off speed "
                f"{w_lo:.3f} RPM implied by mass, gravity, air density, rotor radius and power "
                f"coefficient (and 'rotor_speed_min' must lie below it). "
                f"Got [{lo!r}, {hi!r}] instead."
            )

    def _check_subclass_fields(self, owner: str) -> None:
        """Validate the fields a subclass adds (called before the lift-off check)."""

    # -- derived quantities (spec §3) -----------------------------------------------------------
    @property
    def disk_area(self) -> float:
        """Rotor disk area A = pi R^2 [m^2]."""
        return math.pi * self.rotor_radius**2

    @property
    def k_T(self) -> float:
        """Static thrust coefficient k_T = c_P^(2/3) (2 rho A)^(1/3) [N/RPM^2], T_i = k_T w_i^2."""
        return self.power_coefficient ** (2.0 / 3.0) * (
            2.0 * self.air_density * self.disk_area
        ) ** (1.0 / 3.0)

    @property
    def omega_lift_off(self) -> float:
        """Rotor speed at which four rotors carry m g at rest [RPM] (1922.547 by default)."""
        power = (self.mass * self.gravity / 4.0) ** 1.5 / math.sqrt(
            2.0 * self.air_density * self.disk_area
        )
        return float((power / self.power_coefficient) ** (1.0 / 3.0))

    @property
    def kappa(self) -> float:
        """Action scale kappa = min(omega_lo - omega_min, omega_max - omega_lo) [RPM] (1477.453)."""
        w_lo = self.omega_lift_off
        return min(w_lo - self.rotor_speed_min, self.rotor_speed_max - w_lo)

    # -- packing for the compiled kernels -------------------------------------------------------
    def _pack_shared(self, size: int) -> NDArray[np.float64]:
        # The first N_SHARED slots, identical in the 2D and the 3D layout.
        p = np.empty(size, dtype=np.float64)
        p[P_G] = self.gravity
        p[P_RHO] = self.air_density
        p[P_MASS] = self.mass
        p[P_ARM] = self.arm_length
        p[P_IYY] = self.inertia_yy
        p[P_KT] = self.k_T
        p[P_OMEGA_LO] = self.omega_lift_off
        p[P_KAPPA] = self.kappa
        p[P_OMEGA_MIN] = self.rotor_speed_min
        p[P_OMEGA_MAX] = self.rotor_speed_max
        p[P_BETA] = math.radians(self.flapping_angle_gain)  # rad per m/s
        p[P_MBF] = self.flapping_moment_gain
        p[P_AREA] = self.body_area
        p[P_EDGE] = math.radians(self.lift_edge_angle)
        p[P_FLAP] = 1.0 if self.blade_flapping else 0.0
        p[P_DT] = self.dt
        p[P_RK4] = 1.0 if self.integrator == "rk4" else 0.0
        return p


@dataclasses.dataclass(frozen=True)
class Quadrotor2DParams(AirframeParams):
    """Physical and numerical parameters of the 2D AR.Drone 2.0 plant (spec quadrotor_plant.md §3).

    Every field is validated on construction; derived quantities are properties.

    Parameters
    ----------
    gravity : float, default 9.80665
        Gravitational acceleration g [m/s^2].
    air_density : float, default 1.225
        Air density rho [kg/m^3].
    mass : float, default 0.42
        Vehicle mass m [kg] (centre 0.22 + four arms of 0.05).
    arm_length : float, default 0.15
        Distance l from the centre to each rotor [m].
    inertia_yy : float, default 2.25e-3
        Pitch moment of inertia I_yy [kg m^2] (2 * 0.05 kg * l^2, arms as point masses).
    rotor_radius : float, default 0.10
        Rotor radius R [m]; disk area A = pi R^2.
    power_coefficient : float, default 5.3e-10
        c_P in P_i = c_P omega_i^3 [W/RPM^3] (omega in RPM).
    rotor_speed_min, rotor_speed_max : float, default 0 and 3400
        Rotor saturation limits [RPM].
    flapping_angle_gain : float, default 0.25
        Blade flapping angle per unit of in-plane rotor velocity [deg/(m/s)].
    flapping_moment_gain : float, default 0.01
        Flapping pitch moment per rotor per unit flapping angle [N m/rad].
    body_area : float, default 0.04
        Body reference area S for drag and lift [m^2].
    lift_edge_angle : float, default 85.0
        Body lift acts only for 0 < |alpha| < lift_edge_angle [deg].
    blade_flapping : bool, default True
        Include blade flapping (the paper's runs do).
    dt : float, default 0.02
        Control step [s] (50 Hz); the action is held over the step.
    integrator : {"euler", "rk4"}, default "euler"
        One forward-Euler step (the paper's) or one classical Runge-Kutta step per control step.
    pitch : {"unwrapped", "folded"}, default "unwrapped"
        How theta is represented after each step. "unwrapped": a plain angle (the rigid body).
        "folded": theta <- arcsin(sin(theta)) after each step, as the original implementation's
        quaternion round trip does; theta then stays in [-pi/2, pi/2] and reflects at the
        vertical, while the pitch rate keeps its sign.
    """

    pitch: str = "unwrapped"

    PITCH_MODES: ClassVar[tuple[str, ...]] = ("unwrapped", "folded")

    def _check_subclass_fields(self, owner: str) -> None:
        check_choice(self.pitch, "pitch", owner, self.PITCH_MODES)

    @functools.cached_property
    def _packed(self) -> NDArray[np.float64]:
        p = self._pack_shared(N_PACKED)
        p[P_FOLD] = 1.0 if self.pitch == "folded" else 0.0
        p.setflags(write=False)
        return p

    def as_array(self) -> NDArray[np.float64]:
        """Parameters packed for the compiled kernels, shape (18,), read-only and cached.

        The layout is given by this module's constants ``P_*``; derived quantities (k_T, omega_lo,
        kappa) are stored, flags are 0.0/1.0, angles are in radians.
        """
        return self._packed
