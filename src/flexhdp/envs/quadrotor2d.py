"""2D longitudinal Parrot AR.Drone 2.0 plant and its hover task (Helmer et al. 2018, Section V).

The plant is the one the paper trained on (its eqs. 14-17, resolved in spec quadrotor_plant.md):
momentum-theory rotor thrust with an empirical thrust-ratio law, blade flapping, body drag and lift,
in the x-z plane of a north-east-down frame. The code is shaped like Gymnasium's functional
``phys2d`` environments: dynamics, reward and observation are separate pure functions over a
frozen parameter dataclass, and the environment class only holds the episode state.

Conventions: state s = [x, z, xdot, zdot, theta, thetadot] in m, m/s, rad, rad/s; z points down
(altitude is -z); theta is positive nose-up. Action a = (a1, a2): a1 collective, a2 differential
front/rear, both scaled by kappa [RPM] around the lift-off speed.

Pitch representation (``QuadrotorParams.pitch``): "unwrapped" keeps theta as a plain angle (the
default; the physical rigid body). "folded" replicates the original implementation, which stores
the attitude as a quaternion and reads the pitch back with arcsin(2 q0 q2): after every step theta
becomes arcsin(sin(theta)), so it folds back at +-pi/2 and the vehicle can never pitch past the
vertical (its thrust never points down). See docs/fidelity.md.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, ClassVar

import gymnasium as gym
import numba
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from flexhdp.envs._validation import (
    as_finite,
    check_bool,
    check_choice,
    check_int,
    check_real,
    check_render_mode,
    check_reset_options,
    check_vector,
    raise_nonfinite,
    raise_shape,
    resolve_params,
)
from flexhdp.envs.reward import QuadraticReward

__all__ = [
    "ACTION_NAMES",
    "STATE_NAMES",
    "Quadrotor2DEnv",
    "QuadrotorParams",
    "derivative",
    "derivative_kernel",
    "env_step_kernel",
    "is_out_of_bounds",
    "observation",
    "paper_reward",
    "rotor_speeds",
    "rotor_speeds_kernel",
    "step",
    "step_kernel",
    "transition_kernel",
]

STATE_NAMES: tuple[str, ...] = ("x", "z", "xdot", "zdot", "theta", "thetadot")
ACTION_NAMES: tuple[str, ...] = ("a1", "a2")


#: Termination bounds of the hover task (the original's state bounds).
Z_MIN, Z_MAX, SPEED_MAX = -25.0, 0.0, 15.0

#: Paper Table 1 reward (exact values of the original code), over STATE_NAMES and ACTION_NAMES.
PAPER_S_DESIRED = (0.0, -10.0, 0.0, 0.0, 0.0, 0.0)
PAPER_WS = (0.0, 10.0, 0.0, 0.449165, 7.0, 0.3)
PAPER_WA = (3.551383, 4.983189)
#: Action Box of the hover task (the original agent's limits).
ACTION_LOW = (-1.0, -0.3)
ACTION_HIGH = (1.0, 0.3)
#: Start state of the paper's episodes.
PAPER_START = (0.0, -9.0, 0.0, 0.0, 0.0, 0.0)

# Empirical laws of the model (spec §3-4); not parameters of the vehicle, so not dataclass fields.
#: Thrust ratio k_i = TR_BASE - TR_COS cos(pi |v_i| / TR_SPEED) + TR_VZ v_iz  (v in m/s).
TR_BASE, TR_COS, TR_SPEED, TR_VZ = 1.15, 0.15, 20.0, 0.05
#: Body drag coefficient C_D(alpha) = CD_MEAN - CD_AMPLITUDE cos(2 alpha).
CD_MEAN, CD_AMPLITUDE = 1.25, 0.75
#: Below this airspeed [m/s] the angle of attack is taken as 0 (so C_D = 0.5 and no lift).
ALPHA_MIN_SPEED = 0.01
#: Body lift coefficient table at alpha = 0, 2, ..., 90 deg (multiplied by 0.1 in use).
CL_TABLE = np.array(
    [
        0, 0.20, 0.40, 0.60, 0.40, 0.36, 0.35, 0.35, 0.36, 0.37, 0.38, 0.40, 0.42, 0.44, 0.47,
        0.50, 0.53, 0.56, 0.58, 0.60, 0.62, 0.63, 0.64, 0.65, 0.65, 0.65, 0.64, 0.63, 0.62,
        0.60, 0.58, 0.56, 0.53, 0.50, 0.47, 0.43, 0.39, 0.35, 0.31, 0.27, 0.23, 0.19, 0.15,
        0.10, 0.05, 0,
    ],
    dtype=np.float64,
)  # fmt: skip
CL_TABLE.setflags(write=False)
CL_TABLE_STEP = math.radians(2.0)
CL_SCALE = 0.1

# Layout of the packed parameter array the compiled kernels read (QuadrotorParams.as_array()).
P_G, P_RHO, P_MASS, P_ARM, P_IYY, P_KT = 0, 1, 2, 3, 4, 5
P_OMEGA_LO, P_KAPPA, P_OMEGA_MIN, P_OMEGA_MAX = 6, 7, 8, 9
P_BETA, P_MBF, P_AREA, P_EDGE, P_FLAP, P_DT, P_RK4, P_FOLD = 10, 11, 12, 13, 14, 15, 16, 17
N_PACKED = 18
# The environment appends its action Box to the packed parameters for its transition kernels.
P_A_LOW, P_A_HIGH = 18, 20
N_TASK_PACKED = 22

_OWNER = "QuadrotorParams"


@dataclasses.dataclass(frozen=True)
class QuadrotorParams:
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
    pitch: str = "unwrapped"

    INTEGRATORS: ClassVar[tuple[str, ...]] = ("euler", "rk4")
    PITCH_MODES: ClassVar[tuple[str, ...]] = ("unwrapped", "folded")

    def __post_init__(self) -> None:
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
            object.__setattr__(self, name, check_real(getattr(self, name), name, _OWNER, low=0.0))
        for name in ("flapping_angle_gain", "flapping_moment_gain", "body_area"):
            value = check_real(getattr(self, name), name, _OWNER, low=0.0, low_inclusive=True)
            object.__setattr__(self, name, value)
        lo = check_real(
            self.rotor_speed_min, "rotor_speed_min", _OWNER, low=0.0, low_inclusive=True
        )
        object.__setattr__(self, "rotor_speed_min", lo)
        hi = check_real(self.rotor_speed_max, "rotor_speed_max", _OWNER, low=lo)
        object.__setattr__(self, "rotor_speed_max", hi)
        edge = check_real(self.lift_edge_angle, "lift_edge_angle", _OWNER, low=0.0, high=90.0)
        object.__setattr__(self, "lift_edge_angle", edge)
        object.__setattr__(
            self, "blade_flapping", check_bool(self.blade_flapping, "blade_flapping", _OWNER)
        )
        check_choice(self.integrator, "integrator", _OWNER, self.INTEGRATORS)
        check_choice(self.pitch, "pitch", _OWNER, self.PITCH_MODES)
        w_lo = self.omega_lift_off
        if not lo < w_lo < hi:
            raise ValueError(
                f"The 'rotor_speed_max' parameter of {_OWNER} must exceed the lift-off speed "
                f"{w_lo:.3f} RPM implied by mass, gravity, air density, rotor radius and power "
                f"coefficient (and 'rotor_speed_min' must lie below it). "
                f"Got [{lo!r}, {hi!r}] instead."
            )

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
    @functools.cached_property
    def _packed(self) -> NDArray[np.float64]:
        p = np.empty(N_PACKED, dtype=np.float64)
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
        p[P_FOLD] = 1.0 if self.pitch == "folded" else 0.0
        p.setflags(write=False)
        return p

    def as_array(self) -> NDArray[np.float64]:
        """Parameters packed for the compiled kernels, shape (18,), read-only and cached.

        The layout is given by the module constants ``P_*``; derived quantities (k_T, omega_lo,
        kappa) are stored, flags are 0.0/1.0, angles are in radians.
        """
        return self._packed


def _params_array(params: QuadrotorParams | NDArray[np.float64]) -> NDArray[np.float64]:
    if isinstance(params, QuadrotorParams):
        return params.as_array()
    p = np.asarray(params, dtype=np.float64)
    if p.shape != (N_PACKED,):
        raise ValueError(
            "The 'params' parameter must be a QuadrotorParams or its as_array() of shape "
            f"({N_PACKED},). Got shape {p.shape} instead."
        )
    return p


# ------------------------------------------------------------------------------------------------
# Compiled kernels. No checks: callers validate.
# ------------------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _sat(w: float, lo: float, hi: float) -> float:
    return min(max(w, lo), hi)


@numba.njit(cache=True)
def _mix(a1: float, a2: float, p: NDArray[np.float64]) -> tuple[float, float, float, float]:
    # Spec §2: rotor 1 front, 2 right, 3 rear, 4 left; the side rotors get the collective only.
    lo = p[P_OMEGA_MIN]
    hi = p[P_OMEGA_MAX]
    collective = p[P_OMEGA_LO] + p[P_KAPPA] * a1
    pitch = p[P_KAPPA] * a2
    w1 = _sat(collective + pitch, lo, hi)
    w2 = _sat(collective, lo, hi)
    w3 = _sat(collective - pitch, lo, hi)
    return w1, w2, w3, w2


@numba.njit(cache=True)
def rotor_speeds_kernel(a: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Compiled rotor mixing and saturation: rotor speeds [RPM], shape (4,), for action (2,)."""
    w1, w2, w3, w4 = _mix(a[0], a[1], p)
    out = np.empty(4)
    out[0] = w1
    out[1] = w2
    out[2] = w3
    out[3] = w4
    return out


@numba.njit(cache=True, inline="always")
def _thrust_ratio(u: float, vz: float) -> float:
    return TR_BASE - TR_COS * math.cos(math.pi * math.sqrt(u * u + vz * vz) / TR_SPEED) + TR_VZ * vz


@numba.njit(cache=True)
def _lift_coefficient(alpha_abs: float) -> float:
    # Linear interpolation of CL_TABLE over 0..90 deg, flat beyond the table as np.interp is.
    x = alpha_abs / CL_TABLE_STEP
    n = CL_TABLE.shape[0] - 1
    if x >= n:
        return CL_TABLE[n]
    i = int(x)
    frac = x - i
    return CL_TABLE[i] + frac * (CL_TABLE[i + 1] - CL_TABLE[i])


@numba.njit(cache=True)
def _derivative_at(
    s: NDArray[np.float64],
    w1: float,
    w2: float,
    w3: float,
    w4: float,
    p: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    xdot = s[2]
    zdot = s[3]
    theta = s[4]
    q = s[5]
    c = math.cos(theta)
    sn = math.sin(theta)
    # Body-axis velocity (spec §4.1).
    u = c * xdot - sn * zdot
    w = sn * xdot + c * zdot
    arm = p[P_ARM]
    k_t = p[P_KT]
    # Thrust ratio from each rotor's local velocity (spec §4.2-4.3); rotors 2 and 4 see (u, w).
    lq = arm * q
    t1 = k_t * w1 * w1 * _thrust_ratio(u, w - lq)
    t3 = k_t * w3 * w3 * _thrust_ratio(u, w + lq)
    ratio_side = _thrust_ratio(u, w)
    t2 = k_t * w2 * w2 * ratio_side
    t4 = k_t * w4 * w4 * ratio_side
    thrust = t1 + t2 + t3 + t4
    fx = 0.0
    fz = -thrust
    my = arm * (t1 - t3)
    if p[P_FLAP] != 0.0:
        beta = p[P_BETA] * u
        fx -= thrust * math.sin(beta)
        my += 4.0 * p[P_MBF] * beta
    # Fuselage drag and lift (spec §4.5-4.6). At V = 0 there is no force; the guard avoids 0/0.
    v2 = xdot * xdot + zdot * zdot
    if v2 > 0.0:
        v = math.sqrt(v2)
        alpha = 0.0
        if v >= ALPHA_MIN_SPEED:
            alpha = math.asin(min(max(w / v, -1.0), 1.0))
        q_dyn = p[P_RHO] * v2 * p[P_AREA]  # no 1/2, as in the original model
        drag = (CD_MEAN - CD_AMPLITUDE * math.cos(2.0 * alpha)) * q_dyn
        fx -= drag * u / v
        fz -= drag * w / v
        alpha_abs = abs(alpha)
        if 0.0 < alpha_abs < p[P_EDGE]:
            lift = CL_SCALE * _lift_coefficient(alpha_abs) * q_dyn
            fx += abs(lift * math.sin(alpha)) * np.sign(u)
            fz -= np.sign(w) * math.cos(alpha) * lift
    # Equations of motion in the inertial NED frame (spec §6).
    m = p[P_MASS]
    out[0] = xdot
    out[1] = zdot
    out[2] = (c * fx + sn * fz) / m
    out[3] = (-sn * fx + c * fz) / m + p[P_G]
    out[4] = q
    out[5] = my / p[P_IYY]


@numba.njit(cache=True)
def derivative_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Compiled ds/dt, shape (6,), for state (6,), action (2,) and packed parameters (18,)."""
    w1, w2, w3, w4 = _mix(a[0], a[1], p)
    out = np.empty(6)
    _derivative_at(s, w1, w2, w3, w4, p, out)
    return out


@numba.njit(cache=True, inline="always")
def _fold_pitch(out: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    # The original reads theta back from its attitude quaternion with arcsin(2 q0 q2), which
    # equals arcsin(sin(theta)): past +-pi/2 the pitch reflects instead of going on.
    if p[P_FOLD] != 0.0:
        out[4] = math.asin(math.sin(out[4]))
    return out


@numba.njit(cache=True)
def _step_into(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    # Rotor speeds depend on the held action only, so they are mixed once per control step.
    w1, w2, w3, w4 = _mix(a[0], a[1], p)
    dt = p[P_DT]
    k1 = np.empty(6)
    _derivative_at(s, w1, w2, w3, w4, p, k1)
    out = np.empty(6)
    if p[P_RK4] == 0.0:
        for i in range(6):
            out[i] = s[i] + dt * k1[i]
        return _fold_pitch(out, p)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    tmp = np.empty(6)
    for i in range(6):
        tmp[i] = s[i] + 0.5 * dt * k1[i]
    _derivative_at(tmp, w1, w2, w3, w4, p, k2)
    for i in range(6):
        tmp[i] = s[i] + 0.5 * dt * k2[i]
    _derivative_at(tmp, w1, w2, w3, w4, p, k3)
    for i in range(6):
        tmp[i] = s[i] + dt * k3[i]
    _derivative_at(tmp, w1, w2, w3, w4, p, k4)
    for i in range(6):
        out[i] = s[i] + dt * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) / 6.0
    return _fold_pitch(out, p)


@numba.njit(cache=True)
def step_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Compiled next state, shape (6,), after one control step p[P_DT] (pitch per p[P_FOLD])."""
    return _step_into(s, a, p)


@numba.njit(cache=True, inline="always")
def _finite_clipped(
    s: NDArray[np.float64],
    a: NDArray[np.float64],
    tp: NDArray[np.float64],
    a_exec: NDArray[np.float64],
) -> int:
    for i in range(6):
        if not math.isfinite(s[i]):
            return 1
    for j in range(2):
        if not math.isfinite(a[j]):
            return 2
        a_exec[j] = min(max(a[j], tp[P_A_LOW + j]), tp[P_A_HIGH + j])
    return 0


@numba.njit(cache=True)
def transition_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], tp: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Compiled environment transition: finiteness check, action clipping, one control step.

    Parameters
    ----------
    s : ndarray, shape (6,)
        State.
    a : ndarray, shape (2,)
        Action, clipped to the Box stored in ``tp``.
    tp : ndarray, shape (22,)
        Packed plant parameters (18,) followed by the action Box low (2,) and high (2,).

    Returns
    -------
    ndarray, shape (6,) or (0,)
        Next state; an empty array signals a non-finite entry in ``s`` or ``a``. (One array out
        keeps the call overhead low: this runs twice per control step.)
    """
    a_exec = np.empty(2)
    if _finite_clipped(s, a, tp, a_exec) != 0:
        return np.empty(0)
    return _step_into(s, a_exec, tp)


@numba.njit(cache=True)
def env_step_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], tp: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], int]:
    """Compiled ``transition_kernel`` that also returns the executed action and rotor speeds.

    Returns ``(s_next (6,), a_exec (2,), omega (4,) [RPM], status)`` with status 0 on success,
    1 for a non-finite state and 2 for a non-finite action.
    """
    a_exec = np.empty(2)
    status = _finite_clipped(s, a, tp, a_exec)
    if status != 0:
        return np.empty(6), a_exec, np.empty(4), status
    return _step_into(s, a_exec, tp), a_exec, rotor_speeds_kernel(a_exec, tp), 0


# ------------------------------------------------------------------------------------------------
# Public pure functions (validated wrappers of the kernels).
# ------------------------------------------------------------------------------------------------
def rotor_speeds(
    a: ArrayLike, params: QuadrotorParams | NDArray[np.float64]
) -> NDArray[np.float64]:
    """Rotor speeds [RPM] after mixing and saturation (spec §2).

    Parameters
    ----------
    a : array_like, shape (2,)
        Action (a1, a2), dimensionless; not clipped to the Box here (only the rotors saturate).
    params : QuadrotorParams or ndarray, shape (18,)
        Plant parameters or their ``as_array()``.

    Returns
    -------
    ndarray, shape (4,)
        omega_1..4 (front, right, rear, left) [RPM].
    """
    return rotor_speeds_kernel(as_finite(a, "a", 2), _params_array(params))


def derivative(
    s: ArrayLike, a: ArrayLike, params: QuadrotorParams | NDArray[np.float64]
) -> NDArray[np.float64]:
    """State derivative ds/dt of the plant (spec §4 and §6).

    Parameters
    ----------
    s : array_like, shape (6,)
        State [x, z, xdot, zdot, theta, thetadot] in m, m/s, rad, rad/s.
    a : array_like, shape (2,)
        Action (a1, a2); rotor speeds saturate, the action itself is not clipped.
    params : QuadrotorParams or ndarray, shape (18,)
        Plant parameters or their ``as_array()``.

    Returns
    -------
    ndarray, shape (6,)
        [xdot, zdot, xddot, zddot, thetadot, thetaddot] in m/s, m/s^2, rad/s, rad/s^2.
    """
    return derivative_kernel(as_finite(s, "s", 6), as_finite(a, "a", 2), _params_array(params))


def step(
    s: ArrayLike, a: ArrayLike, params: QuadrotorParams | NDArray[np.float64]
) -> NDArray[np.float64]:
    """Next state after one control step ``params.dt`` by ``params.integrator`` (spec §7).

    The action is held over the step; theta is folded to [-pi/2, pi/2] only with
    ``params.pitch == "folded"``.

    Parameters
    ----------
    s : array_like, shape (6,)
        State.
    a : array_like, shape (2,)
        Action (not clipped; rotor speeds saturate).
    params : QuadrotorParams or ndarray, shape (18,)
        Plant parameters or their ``as_array()``.

    Returns
    -------
    ndarray, shape (6,)
        s_{t+1}.
    """
    return step_kernel(as_finite(s, "s", 6), as_finite(a, "a", 2), _params_array(params))


def observation(s: ArrayLike) -> NDArray[np.float64]:
    """Observation of the hover task: the full state, as a new float64 array of shape (6,)."""
    return np.array(s, dtype=np.float64)


def is_out_of_bounds(s: ArrayLike) -> bool:
    """Termination test of the hover task: z outside [-25, 0] m or |xdot| or |zdot| > 15 m/s."""
    s_arr = np.asarray(s, dtype=np.float64)
    z = float(s_arr[1])
    return bool(z < Z_MIN or z > Z_MAX or abs(s_arr[2]) > SPEED_MAX or abs(s_arr[3]) > SPEED_MAX)


def paper_reward() -> QuadraticReward:
    """The reward of paper eq. 18 with the Table 1 weights, towards hover at z = -10 m."""
    return QuadraticReward(PAPER_S_DESIRED, PAPER_WS, PAPER_WA)


# ------------------------------------------------------------------------------------------------
# Environment
# ------------------------------------------------------------------------------------------------
_ENV_OWNER = "Quadrotor2DEnv"
_ENV_ARGS = ("params", "initial_state", "random_start", "start_std", "max_episode_steps")


class Quadrotor2DEnv(gym.Env[NDArray[np.float64], NDArray[np.float64]]):
    """Hover of a 2D longitudinal Parrot AR.Drone 2.0 at 10 m (Helmer et al. 2018, Section V).

    ## Description

    A quadrotor in plus configuration moves in the vertical x-z plane of a north-east-down frame
    (z down, so altitude is -z). The front and rear rotors are driven differentially for pitch; all
    four share the collective command. Thrust follows momentum theory with an empirical
    thrust-ratio law; blade flapping, body drag and body lift act on the airframe (spec
    quadrotor_plant.md). The task is to climb from 9 m to 10 m and hover there.

    ## Action Space

    ``Box(low=[-1, -0.3], high=[1, 0.3], shape=(2,), dtype=float64)``. Rotor speeds [RPM] are
    ``omega_lo + kappa * (a1 +- a2)`` for the front/rear rotors and ``omega_lo + kappa * a1``
    for the side rotors, each saturated to [0, 3400]; omega_lo = 1922.547, kappa = 1477.453.

    | Num | Action | Min  | Max |
    |-----|--------|------|-----|
    | 0   | a1: collective rotor speed command | -1 | 1 |
    | 1   | a2: front-minus-rear speed command (pitch) | -0.3 | 0.3 |

    Actions outside the Box are clipped to it before they are executed; the reward and
    ``transition`` use the clipped action. A non-finite action raises ``ValueError``.

    ## Observation Space

    ``Box(-f, f, shape=(6,), dtype=float64)`` with ``f = numpy.finfo(float64).max`` (unbounded),
    the full state:

    | Num | Observation | Unit | Terminates outside |
    |-----|-------------|------|--------------------|
    | 0   | x: north position | m | - |
    | 1   | z: down position (altitude is -z) | m | [-25, 0] |
    | 2   | xdot: north velocity | m/s | [-15, 15] |
    | 3   | zdot: down velocity | m/s | [-15, 15] |
    | 4   | theta: pitch, nose-up positive (unwrapped, or in [-pi/2, pi/2] when folded) | rad | - |
    | 5   | thetadot: pitch rate | rad/s | - |

    ## Rewards

    Paper eq. 18: ``r = -1/2 (e^T Ws e + a^T Wa a)`` with ``e = s_desired - s_t`` on the state
    *before* the transition and the executed (clipped) action; ``s_desired = [0, -10, 0, 0, 0, 0]``,
    ``Ws = diag(0, 10, 0, 0.449165, 7, 0.3)``, ``Wa = diag(3.551383, 4.983189)`` (Table 1).
    Hovering at the start state earns -5 per step.

    ## Starting State

    ``[0, -9, 0, 0, 0, 0]`` (at rest, 9 m up). With ``random_start=True`` each reset adds
    ``start_std * N(0, 1)`` noise drawn from ``self.np_random``; ``reset(options={"state": s})``
    starts from a given state instead.

    ## Episode End

    - Termination: z leaves [-25, 0] m, or |xdot| > 15 m/s, or |zdot| > 15 m/s.
    - Truncation: after ``max_episode_steps`` steps (150, i.e. 3 s at 50 Hz).

    ``info["rotor_speeds"]`` holds the four rotor speeds [RPM] of the executed action
    (of the zero action after ``reset``).

    ## Arguments

    ```python
    import gymnasium as gym
    import flexhdp.envs
    env = gym.make("flexhdp/Quadrotor2D-v0", integrator="rk4", blade_flapping=False)
    env = gym.make("flexhdp/Quadrotor2D-v0", pitch="folded")  # the original's pitch fold
    ```

    - ``params`` (QuadrotorParams, optional): the plant; defaults to ``QuadrotorParams()``.
    - any field of :class:`QuadrotorParams` as a keyword (``dt``, ``integrator``, ``pitch``,
      ``blade_flapping``, ``mass``, ...), overriding ``params``.
    - ``initial_state`` (array (6,), default ``[0, -9, 0, 0, 0, 0]``).
    - ``random_start`` (bool, default False) and ``start_std`` (array (6,) >= 0, default
      ``[0.5, 0.5, 0.2, 0.2, 0.05, 0.1]``): Gaussian start-state noise.
    - ``max_episode_steps`` (int, default 150).

    Unknown keywords raise ``TypeError``; non-physical values raise ``ValueError``.

    The environment also implements :class:`flexhdp.envs.task.ModelBasedTask`.
    """

    metadata: dict[str, Any] = {"render_modes": [], "render_fps": 50}  # noqa: RUF012

    state_names: tuple[str, ...] = STATE_NAMES
    action_names: tuple[str, ...] = ACTION_NAMES

    def __init__(
        self,
        params: QuadrotorParams | None = None,
        *,
        initial_state: ArrayLike = PAPER_START,
        random_start: bool = False,
        start_std: ArrayLike = (0.5, 0.5, 0.2, 0.2, 0.05, 0.1),
        max_episode_steps: int = 150,
        render_mode: str | None = None,
        **param_overrides: Any,
    ) -> None:
        owner = _ENV_OWNER
        params = resolve_params(params, param_overrides, owner, QuadrotorParams, _ENV_ARGS)
        check_render_mode(render_mode, owner)
        self.render_mode = None
        self.params: QuadrotorParams = params
        self.dt: float = params.dt
        self.rate_of: dict[str, str] = {"x": "xdot", "z": "zdot", "theta": "thetadot"}
        self.reward_function: QuadraticReward = paper_reward()
        self.initial_state = check_vector(initial_state, "initial_state", owner, size=6)
        self.random_start = check_bool(random_start, "random_start", owner)
        self.start_std = check_vector(start_std, "start_std", owner, size=6, nonnegative=True)
        self.max_episode_steps = check_int(max_episode_steps, "max_episode_steps", owner, low=1)

        self.action_space = spaces.Box(
            low=np.array(ACTION_LOW), high=np.array(ACTION_HIGH), dtype=np.float64
        )
        # The state is unbounded (termination bounds are checked on it, not imposed), so the Box
        # spans all finite floats, as classic-control CartPole does for its velocities.
        big = np.finfo(np.float64).max
        self.observation_space = spaces.Box(low=-big, high=big, shape=(6,), dtype=np.float64)
        # Cached for the hot path: transition() is called twice per control step by the agent.
        self._p = params.as_array()
        self._tp = np.concatenate([self._p, ACTION_LOW, ACTION_HIGH])
        self._tp.setflags(write=False)
        self._state: NDArray[np.float64] | None = None
        self._elapsed = 0

    # -- ModelBasedTask -------------------------------------------------------------------------
    def transition(self, s: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """Pure next state for state ``s`` (6,) and action ``a`` (2,) clipped to the Box.

        Uses no random numbers and does not touch the episode state. Raises ``ValueError`` for a
        wrong shape or a non-finite entry.
        """
        s_arr = np.asarray(s, dtype=np.float64)
        a_arr = np.asarray(a, dtype=np.float64)
        if s_arr.shape != (6,) or a_arr.shape != (2,):
            raise_shape(_ENV_OWNER, s_arr, a_arr, 6, 2)
        s_next = transition_kernel(s_arr, a_arr, self._tp)
        if s_next.shape[0] == 0:
            raise_nonfinite(_ENV_OWNER, 1 if not np.all(np.isfinite(s_arr)) else 2, s_arr, a_arr)
        return s_next

    def is_out_of_bounds(self, s: ArrayLike) -> bool:
        """Termination test: z outside [-25, 0] m, or |xdot| or |zdot| > 15 m/s."""
        return is_out_of_bounds(s)

    # -- Gymnasium API --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Start an episode; ``options={"state": s}`` starts from ``s`` (6,).

        ``options`` must be None or a dict with no key but "state" (``TypeError``,
        ``ValueError`` otherwise).
        """
        opts = check_reset_options(options, "Quadrotor2DEnv.reset")
        super().reset(seed=seed)
        if "state" in opts:
            s0 = check_vector(opts["state"], "options['state']", "Quadrotor2DEnv.reset", size=6)
        elif self.random_start:
            s0 = self.initial_state + self.start_std * self.np_random.standard_normal(6)
        else:
            s0 = self.initial_state.copy()
        self._state = s0
        self._elapsed = 0
        info = {"rotor_speeds": rotor_speeds_kernel(np.zeros(2), self._p)}
        return observation(s0), info

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        """Advance one control step with ``action`` clipped to the Box."""
        if self._state is None:
            raise gym.error.ResetNeeded("Call reset() before step().")
        s_t = self._state
        a_arr = np.asarray(action, dtype=np.float64)
        if a_arr.shape != (2,):
            raise_shape(_ENV_OWNER, s_t, a_arr, 6, 2)
        s_tp1, a_exec, omega, status = env_step_kernel(s_t, a_arr, self._tp)
        if status:
            raise_nonfinite(_ENV_OWNER, status, s_t, a_arr)
        r_tp1 = self.reward_function(s_t, a_exec)
        self._state = s_tp1
        self._elapsed += 1
        terminated = is_out_of_bounds(s_tp1)
        truncated = self._elapsed >= self.max_episode_steps
        info = {"rotor_speeds": omega}
        return observation(s_tp1), r_tp1, terminated, truncated, info

    @property
    def state(self) -> NDArray[np.float64] | None:
        """Copy of the current state (6,), or None before the first reset."""
        return None if self._state is None else self._state.copy()
