"""Equations of motion of the 2D longitudinal Parrot AR.Drone 2.0 (Helmer et al. 2018, Section V).

The plant is the one the paper trained on (its eqs. 14-17, resolved in spec quadrotor_plant.md):
momentum-theory rotor thrust with an empirical thrust-ratio law, blade flapping, body drag and lift,
in the x-z plane of a north-east-down frame. The equations are compiled numba kernels over the
packed parameters of :class:`~flexhdp.envs.quadrotor2d_params.Quadrotor2DParams` (no checks, for the
per-step paths of the environment and the optimal-control reference), with validated pure
functions on top, in the manner of Gymnasium's functional ``phys2d`` environments.

Conventions: state s = [x, z, xdot, zdot, theta, thetadot] in m, m/s, rad, rad/s; z points down
(altitude is -z); theta is positive nose-up. Action a = (a1, a2): a1 collective, a2 differential
front/rear, both scaled by kappa [RPM] around the lift-off speed.

Pitch representation (``Quadrotor2DParams.pitch``): "unwrapped" keeps theta as a plain angle (the
default; the physical rigid body). "folded" replicates the original implementation, which stores
the attitude as a quaternion and reads the pitch back with arcsin(2 q0 q2): after every step theta
becomes arcsin(sin(theta)), so it folds back at +-pi/2 and the vehicle can never pitch past the
vertical (its thrust never points down). See docs/fidelity.md.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.envs._arguments import as_finite, as_packed
from flexhdp.envs.integration import euler_into, rk4_into
from flexhdp.envs.quadrotor2d_params import (
    N_PACKED,
    P_A_HIGH,
    P_A_LOW,
    P_AREA,
    P_ARM,
    P_BETA,
    P_DT,
    P_EDGE,
    P_FLAP,
    P_FOLD,
    P_G,
    P_IYY,
    P_KAPPA,
    P_KT,
    P_MASS,
    P_MBF,
    P_OMEGA_LO,
    P_OMEGA_MAX,
    P_OMEGA_MIN,
    P_RHO,
    P_RK4,
    Quadrotor2DParams,
)

__all__ = [
    "derivative",
    "derivative_kernel",
    "env_step_kernel",
    "rotor_speeds",
    "rotor_speeds_kernel",
    "step",
    "step_kernel",
    "transition_kernel",
]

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
        euler_into(s, k1, dt, out)
        return _fold_pitch(out, p)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    tmp = np.empty(6)
    euler_into(s, k1, 0.5 * dt, tmp)
    _derivative_at(tmp, w1, w2, w3, w4, p, k2)
    euler_into(s, k2, 0.5 * dt, tmp)
    _derivative_at(tmp, w1, w2, w3, w4, p, k3)
    euler_into(s, k3, dt, tmp)
    _derivative_at(tmp, w1, w2, w3, w4, p, k4)
    rk4_into(s, k1, k2, k3, k4, dt, out)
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
    a: ArrayLike, params: Quadrotor2DParams | NDArray[np.float64]
) -> NDArray[np.float64]:
    """Rotor speeds [RPM] after mixing and saturation (spec §2).

    Parameters
    ----------
    a : array_like, shape (2,)
        Action (a1, a2), dimensionless; not clipped to the Box here (only the rotors saturate).
    params : Quadrotor2DParams or ndarray, shape (18,)
        Plant parameters or their ``as_array()``.

    Returns
    -------
    ndarray, shape (4,)
        omega_1..4 (front, right, rear, left) [RPM].
    """
    return rotor_speeds_kernel(as_finite(a, "a", 2), as_packed(params, Quadrotor2DParams, N_PACKED))


def derivative(
    s: ArrayLike, a: ArrayLike, params: Quadrotor2DParams | NDArray[np.float64]
) -> NDArray[np.float64]:
    """State derivative ds/dt of the plant (spec §4 and §6).

    Parameters
    ----------
    s : array_like, shape (6,)
        State [x, z, xdot, zdot, theta, thetadot] in m, m/s, rad, rad/s.
    a : array_like, shape (2,)
        Action (a1, a2); rotor speeds saturate, the action itself is not clipped.
    params : Quadrotor2DParams or ndarray, shape (18,)
        Plant parameters or their ``as_array()``.

    Returns
    -------
    ndarray, shape (6,)
        [xdot, zdot, xddot, zddot, thetadot, thetaddot] in m/s, m/s^2, rad/s, rad/s^2.
    """
    return derivative_kernel(
        as_finite(s, "s", 6), as_finite(a, "a", 2), as_packed(params, Quadrotor2DParams, N_PACKED)
    )


def step(
    s: ArrayLike, a: ArrayLike, params: Quadrotor2DParams | NDArray[np.float64]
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
    params : Quadrotor2DParams or ndarray, shape (18,)
        Plant parameters or their ``as_array()``.

    Returns
    -------
    ndarray, shape (6,)
        s_{t+1}.
    """
    return step_kernel(
        as_finite(s, "s", 6), as_finite(a, "a", 2), as_packed(params, Quadrotor2DParams, N_PACKED)
    )
