"""Equations of motion of the 3D Parrot AR.Drone 2.0 (the original's ``QuadRotor3DPlant``).

The model is the one the 2D plant of the paper is cut from (Helmer et al. 2018, Section V; its
ref. 29): amchelmer/FHDP ``lib/plants/quad_rotor_plant/quad_rotor_3d_plant.py``, "ported from the
Simulink model by Djim Molenkamp". The 2D plant (:mod:`flexhdp.envs.quadrotor2d_dynamics`, spec
quadrotor_plant.md) is this model with y, roll and yaw held at zero; every term below reduces to
its 2D counterpart there. As in 2D, the equations are compiled numba kernels over packed
parameters (:class:`~flexhdp.envs.quadrotor3d_params.Quadrotor3DParams`), with validated pure
functions on top.

State (13), as the original's: s = [x, y, z, xdot, ydot, zdot, q0, q1, q2, q3, p, q, r], position
and velocity in the earth NED frame (z down), the attitude quaternion (scalar first, body to
earth) and the body rates p, q, r (roll, pitch, yaw) in rad/s. Rotors in plus configuration:
1 front (+x_b), 2 right (+y_b), 3 rear, 4 left; 1 and 3 spin opposite to 2 and 4.

Action a = (a1, a2, a3, a4): collective, pitch, roll and yaw commands, each scaled by kappa [RPM]
(the 2D action is its first two entries). The original's inputs are u = (u1, u2, u3, u4) =
(collective, roll, pitch, yaw), so u = (a1, a3, a2, a4); its ``map_input`` gives

    omega_1 = sat(omega_lo + kappa (a1 + a2 - a4))        front
    omega_2 = sat(omega_lo + kappa (a1 - a3 + a4))        right
    omega_3 = sat(omega_lo + kappa (a1 - a2 - a4))        rear
    omega_4 = sat(omega_lo + kappa (a1 + a3 + a4))        left

each saturated to [0, 3400] RPM. The forces and moments in body axes (original method names):

- Body velocity (``rotate_earth_to_body``): (u, v, w) = R(q) (xdot, ydot, zdot), R the
  earth-to-body direction cosine matrix of q.
- Rotor velocity (``_compute_total_velocity``): (u, v, w_i) with w_1 = w - l q, w_2 = w + l p,
  w_3 = w + l q, w_4 = w - l p, the normal part of omega x r_i (the in-plane part r l is left
  out, as in the original).
- Thrust (``_compute_thrust``, ``_compute_thrust_ratio``): momentum theory T_i = k_T omega_i^2
  times k_i = 1.15 - 0.15 cos(pi |v_i| / 20) + 0.05 w_i (spec §4.3).
- Rotor torque (``tau_engine``): Q_i = 0.5 P_i / omega_i = 0.5 c_P omega_i^2 (0 at rest);
  M_z = Q_2 + Q_4 - Q_1 - Q_3.
- Blade flapping (if on): beta_x = -0.25 deg * v, beta_y = 0.25 deg * u per m/s, the same for
  every rotor; X = -sum T_i sin(beta_y), Y = +sum T_i sin(beta_x), and 0.01 N m/rad per rotor:
  M_x += 4 * 0.01 beta_x, M_y += 4 * 0.01 beta_y.
- Rotor moments: M_x = l (T_4 - T_2), M_y = l (T_1 - T_3); Z = -sum T_i.
- Fuselage (``_get_fuselage_forces_and_moments``): with V = |v| and alpha = arcsin(w / V)
  (0 below 0.01 m/s), drag D = (1.25 - 0.75 cos 2 alpha) rho V^2 S along -(u, v, w) / V; lift
  L = 0.1 C_L(|alpha|) rho V^2 S for 0 < |alpha| < 85 deg, -sign(w) cos(alpha) L along z_b and
  |L sin alpha| along (u, v) / (V cos alpha); yaw damping M_z -= sign(r) 0.5 rho r^2 * 0.005.

Equations of motion (``compute_derivative``):

    (xddot, yddot, zddot) = R(q)^T (X, Y, Z) / m + (0, 0, g)
    I omega_dot = M - omega x (I omega),          I = diag(I_xx, I_yy, I_zz)
    q_dot = 1/2 q (x) (0, p, q, r)                (``get_wb``)

Integration (``AbstractPlant.get_next_state``): the quaternion is normalised, one Euler (or RK4)
step of dt is taken on all 13 states with the rotor speeds held, and the quaternion is normalised
again. The original also clips the position to the state bounds (z in [-25, 0]) after each step;
the environment terminates there instead (docs/fidelity.md).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.envs._arguments import as_finite, as_packed
from flexhdp.envs.attitude import (
    euler_to_quaternion_into,
    normalize_quaternion_at,
    quaternion_to_euler_into,
)
from flexhdp.envs.integration import euler_into, rk4_into
from flexhdp.envs.quadrotor2d_dynamics import (
    ALPHA_MIN_SPEED,
    CD_AMPLITUDE,
    CD_MEAN,
    CL_SCALE,
    TR_BASE,
    TR_COS,
    TR_SPEED,
    TR_VZ,
    _lift_coefficient,
)
from flexhdp.envs.quadrotor2d_params import (
    P_AREA,
    P_ARM,
    P_BETA,
    P_DT,
    P_EDGE,
    P_FLAP,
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
)
from flexhdp.envs.quadrotor3d_params import (
    N3_PACKED,
    P3_A_HIGH,
    P3_A_LOW,
    P3_CP,
    P3_CQ,
    P3_IXX,
    P3_IZZ,
    P3_QFACTOR,
    Quadrotor3DParams,
)

__all__ = [
    "derivative",
    "derivative_kernel",
    "env_step_kernel",
    "rotor_speeds",
    "rotor_speeds_kernel",
    "state_from_2d",
    "state_to_2d",
    "step",
    "step_kernel",
    "transition_kernel",
]

#: Index of q0 in the 13-state; the quaternion is s[Q0:Q0 + 4].
Q0 = 6


# ------------------------------------------------------------------------------------------------
# Compiled kernels. No checks: callers validate.
# ------------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _mix(a: NDArray[np.float64], p: NDArray[np.float64]) -> tuple[float, float, float, float]:
    # The original's map_input on u = (a1, a3, a2, a4) * kappa + (omega_lo, 0, 0, 0), saturated.
    lo = p[P_OMEGA_MIN]
    hi = p[P_OMEGA_MAX]
    kappa = p[P_KAPPA]
    collective = p[P_OMEGA_LO] + kappa * a[0]
    pitch = kappa * a[1]
    roll = kappa * a[2]
    yaw = kappa * a[3]
    w1 = min(max(collective + pitch - yaw, lo), hi)
    w2 = min(max(collective - roll + yaw, lo), hi)
    w3 = min(max(collective - pitch - yaw, lo), hi)
    w4 = min(max(collective + roll + yaw, lo), hi)
    return w1, w2, w3, w4


@numba.njit(cache=True)
def rotor_speeds_kernel(a: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Compiled rotor mixing and saturation: rotor speeds [RPM], shape (4,), for action (4,)."""
    w1, w2, w3, w4 = _mix(a, p)
    out = np.empty(4)
    out[0] = w1
    out[1] = w2
    out[2] = w3
    out[3] = w4
    return out


@numba.njit(cache=True, inline="always")
def _thrust_ratio(u: float, v: float, vz: float) -> float:
    speed = math.sqrt(u * u + v * v + vz * vz)
    return TR_BASE - TR_COS * math.cos(math.pi * speed / TR_SPEED) + TR_VZ * vz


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
    vx, vy, vz = s[3], s[4], s[5]
    q0, q1, q2, q3 = s[6], s[7], s[8], s[9]
    pr, qr, rr = s[10], s[11], s[12]
    # Earth-to-body direction cosine matrix of the quaternion (rotate_earth_to_body).
    r00 = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    r01 = 2.0 * q1 * q2 + 2.0 * q0 * q3
    r02 = 2.0 * q1 * q3 - 2.0 * q0 * q2
    r10 = 2.0 * q1 * q2 - 2.0 * q0 * q3
    r11 = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    r12 = 2.0 * q2 * q3 + 2.0 * q0 * q1
    r20 = 2.0 * q1 * q3 + 2.0 * q0 * q2
    r21 = 2.0 * q2 * q3 - 2.0 * q0 * q1
    r22 = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    u = r00 * vx + r01 * vy + r02 * vz
    v = r10 * vx + r11 * vy + r12 * vz
    w = r20 * vx + r21 * vy + r22 * vz
    arm = p[P_ARM]
    k_t = p[P_KT]
    # Rotors: thrust with the thrust-ratio law on each rotor's own velocity, reaction torque.
    t1 = k_t * w1 * w1 * _thrust_ratio(u, v, w - arm * qr)
    t2 = k_t * w2 * w2 * _thrust_ratio(u, v, w + arm * pr)
    t3 = k_t * w3 * w3 * _thrust_ratio(u, v, w + arm * qr)
    t4 = k_t * w4 * w4 * _thrust_ratio(u, v, w - arm * pr)
    thrust = t1 + t2 + t3 + t4
    c_q = p[P3_QFACTOR] * p[P3_CP]  # Q_i = factor * P_i / omega_i = factor * c_P omega_i^2
    fx = 0.0
    fy = 0.0
    fz = -thrust
    mx = arm * (t4 - t2)
    my = arm * (t1 - t3)
    mz = c_q * (w2 * w2 + w4 * w4 - w1 * w1 - w3 * w3)
    if p[P_FLAP] != 0.0:
        beta_x = -p[P_BETA] * v
        beta_y = p[P_BETA] * u
        fx -= thrust * math.sin(beta_y)
        fy += thrust * math.sin(beta_x)
        mx += 4.0 * p[P_MBF] * beta_x
        my += 4.0 * p[P_MBF] * beta_y
    # Fuselage drag and lift; at V = 0 there is no force (the original's caught 0/0).
    v2 = vx * vx + vy * vy + vz * vz
    if v2 > 0.0:
        speed = math.sqrt(v2)
        alpha = 0.0
        if speed >= ALPHA_MIN_SPEED:
            alpha = math.asin(min(max(w / speed, -1.0), 1.0))
        q_dyn = p[P_RHO] * v2 * p[P_AREA]  # no 1/2, as in the original model
        drag = (CD_MEAN - CD_AMPLITUDE * math.cos(2.0 * alpha)) * q_dyn
        fx -= drag * u / speed
        fy -= drag * v / speed
        fz -= drag * w / speed
        alpha_abs = abs(alpha)
        if 0.0 < alpha_abs < p[P_EDGE]:
            lift = CL_SCALE * _lift_coefficient(alpha_abs) * q_dyn
            fz -= np.sign(w) * math.cos(alpha) * lift
            v_xy = speed * math.cos(alpha)
            if v_xy != 0.0:
                lift_xy = abs(lift * math.sin(alpha)) / v_xy
                fx += lift_xy * u
                fy += lift_xy * v
    mz -= np.sign(rr) * 0.5 * p[P_RHO] * rr * rr * p[P3_CQ]
    # Translational: body forces to earth (R^T), plus gravity along +z.
    m = p[P_MASS]
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = (r00 * fx + r10 * fy + r20 * fz) / m
    out[4] = (r01 * fx + r11 * fy + r21 * fz) / m
    out[5] = (r02 * fx + r12 * fy + r22 * fz) / m + p[P_G]
    # Quaternion kinematics q_dot = 1/2 W(q)^T omega (get_wb).
    out[6] = 0.5 * (-q1 * pr - q2 * qr - q3 * rr)
    out[7] = 0.5 * (q0 * pr - q3 * qr + q2 * rr)
    out[8] = 0.5 * (q3 * pr + q0 * qr - q1 * rr)
    out[9] = 0.5 * (-q2 * pr + q1 * qr + q0 * rr)
    # Euler's rigid-body equations, I omega_dot = M - omega x I omega, I diagonal.
    ixx, iyy, izz = p[P3_IXX], p[P_IYY], p[P3_IZZ]
    out[10] = (mx - qr * rr * (izz - iyy)) / ixx
    out[11] = (my - rr * pr * (ixx - izz)) / iyy
    out[12] = (mz - pr * qr * (iyy - ixx)) / izz


@numba.njit(cache=True)
def derivative_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Compiled ds/dt, shape (13,), for state (13,), action (4,) and packed parameters (22,)."""
    w1, w2, w3, w4 = _mix(a, p)
    out = np.empty(13)
    _derivative_at(s, w1, w2, w3, w4, p, out)
    return out


@numba.njit(cache=True)
def _step_into(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    # get_next_state: normalise (preprocess), integrate with the held rotor speeds, normalise
    # again (postprocess).
    w1, w2, w3, w4 = _mix(a, p)
    dt = p[P_DT]
    s0 = s.copy()
    normalize_quaternion_at(s0, Q0)
    k1 = np.empty(13)
    _derivative_at(s0, w1, w2, w3, w4, p, k1)
    out = np.empty(13)
    if p[P_RK4] == 0.0:
        euler_into(s0, k1, dt, out)
    else:
        k2 = np.empty(13)
        k3 = np.empty(13)
        k4 = np.empty(13)
        tmp = np.empty(13)
        euler_into(s0, k1, 0.5 * dt, tmp)
        _derivative_at(tmp, w1, w2, w3, w4, p, k2)
        euler_into(s0, k2, 0.5 * dt, tmp)
        _derivative_at(tmp, w1, w2, w3, w4, p, k3)
        euler_into(s0, k3, dt, tmp)
        _derivative_at(tmp, w1, w2, w3, w4, p, k4)
        rk4_into(s0, k1, k2, k3, k4, dt, out)
    normalize_quaternion_at(out, Q0)
    return out


@numba.njit(cache=True)
def step_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], p: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Compiled next 13-state after one control step p[P_DT] (quaternion normalised)."""
    return _step_into(s, a, p)


@numba.njit(cache=True)
def _to_quaternion_state(s: NDArray[np.float64], euler: bool) -> NDArray[np.float64]:
    # The 12-state [x, y, z, xdot, ydot, zdot, phi, theta, psi, p, q, r] as the 13-state.
    if not euler:
        return s
    out = np.empty(13)
    out[:6] = s[:6]
    euler_to_quaternion_into(s[6], s[7], s[8], out, Q0)
    out[10:] = s[9:]
    return out


@numba.njit(cache=True)
def _from_quaternion_state(s: NDArray[np.float64], euler: bool) -> NDArray[np.float64]:
    if not euler:
        return s
    out = np.empty(12)
    out[:6] = s[:6]
    quaternion_to_euler_into(s, Q0, out, 6)
    out[9:] = s[10:]
    return out


@numba.njit(cache=True)
def _checked_clipped(
    s: NDArray[np.float64],
    a: NDArray[np.float64],
    tp: NDArray[np.float64],
    euler: bool,
    a_exec: NDArray[np.float64],
) -> int:
    # 0: fine; 1: a non-finite state; 2: a non-finite action; 3: a zero quaternion.
    for i in range(s.shape[0]):
        if not math.isfinite(s[i]):
            return 1
    for j in range(4):
        if not math.isfinite(a[j]):
            return 2
        a_exec[j] = min(max(a[j], tp[P3_A_LOW + j]), tp[P3_A_HIGH + j])
    if not euler and s[6] == 0.0 and s[7] == 0.0 and s[8] == 0.0 and s[9] == 0.0:
        return 3
    return 0


@numba.njit(cache=True)
def transition_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], tp: NDArray[np.float64], euler: bool
) -> tuple[NDArray[np.float64], int]:
    """Compiled environment transition: checks, action clipping, one control step.

    ``s`` is the 13-state, or with ``euler`` the 12-state with (phi, theta, psi) in place of
    the quaternion (converted to it before the step and back after it, as the original's 2D plant
    does with its pitch). ``tp`` is the packed parameters (22,) followed by the action Box low
    (4,) and high (4,). Returns ``(s_next, status)``, status as in :func:`env_step_kernel`.
    """
    a_exec = np.empty(4)
    status = _checked_clipped(s, a, tp, euler, a_exec)
    if status != 0:
        return np.empty(0), status
    s13 = _step_into(_to_quaternion_state(s, euler), a_exec, tp)
    return _from_quaternion_state(s13, euler), 0


@numba.njit(cache=True)
def env_step_kernel(
    s: NDArray[np.float64], a: NDArray[np.float64], tp: NDArray[np.float64], euler: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], int]:
    """Compiled ``transition_kernel`` that also returns the executed action and rotor speeds.

    Returns ``(s_next, a_exec (4,), omega (4,) [RPM], status)``: status 0 on success, 1 for a
    non-finite state, 2 for a non-finite action, 3 for a quaternion of zero norm.
    """
    a_exec = np.empty(4)
    status = _checked_clipped(s, a, tp, euler, a_exec)
    if status != 0:
        return np.empty(0), a_exec, np.empty(4), status
    s13 = _step_into(_to_quaternion_state(s, euler), a_exec, tp)
    omega = rotor_speeds_kernel(a_exec, tp)
    return _from_quaternion_state(s13, euler), a_exec, omega, 0


# ------------------------------------------------------------------------------------------------
# Public pure functions (validated wrappers of the kernels).
# ------------------------------------------------------------------------------------------------
def _state(s: ArrayLike) -> NDArray[np.float64]:
    arr = as_finite(s, "s", 13)
    if not np.any(arr[Q0 : Q0 + 4] != 0.0):
        raise ValueError(
            "The 's' parameter must hold a quaternion of non-zero norm in s[6:10]. "
            f"Got {arr[Q0 : Q0 + 4].tolist()} instead."
        )
    return arr


def rotor_speeds(
    a: ArrayLike, params: Quadrotor3DParams | NDArray[np.float64]
) -> NDArray[np.float64]:
    """Rotor speeds omega_1..4 (front, right, rear, left) [RPM] for action (a1, a2, a3, a4).

    The action is not clipped to the environment's Box here; only the rotors saturate.
    """
    return rotor_speeds_kernel(
        as_finite(a, "a", 4), as_packed(params, Quadrotor3DParams, N3_PACKED)
    )


def derivative(
    s: ArrayLike, a: ArrayLike, params: Quadrotor3DParams | NDArray[np.float64]
) -> NDArray[np.float64]:
    """State derivative ds/dt, shape (13,), of the 13-state ``s`` under action ``a`` (4,).

    The quaternion is used as given (the original normalises it only around a step).
    """
    return derivative_kernel(
        _state(s), as_finite(a, "a", 4), as_packed(params, Quadrotor3DParams, N3_PACKED)
    )


def step(
    s: ArrayLike, a: ArrayLike, params: Quadrotor3DParams | NDArray[np.float64]
) -> NDArray[np.float64]:
    """Next 13-state after one control step ``params.dt`` by ``params.integrator``.

    The action (4,) is held over the step and not clipped (rotor speeds saturate); the
    quaternion is normalised before and after the step, as in the original.
    """
    return step_kernel(
        _state(s), as_finite(a, "a", 4), as_packed(params, Quadrotor3DParams, N3_PACKED)
    )


def state_from_2d(s2d: ArrayLike) -> NDArray[np.float64]:
    """The 13-state of the 2D state [x, z, xdot, zdot, theta, thetadot]: y = 0, no roll or yaw.

    The original 2D plant's ``preprocess_state_action``: the quaternion of (0, theta, 0).
    """
    s = as_finite(s2d, "s2d", 6)
    out = np.zeros(13)
    out[[0, 2, 3, 5, 11]] = s[[0, 1, 2, 3, 5]]
    euler_to_quaternion_into(0.0, s[4], 0.0, out, Q0)
    return out


def state_to_2d(s: ArrayLike) -> NDArray[np.float64]:
    """The 2D state [x, z, xdot, zdot, theta, q] of a 13-state, as the original 2D plant reads it.

    ``postprocess_next_state``: theta = arcsin(2 (q0 q2 - q3 q1)) of the normalised quaternion
    of (q0, 0, q2, 0), normalised (so theta is in [-pi/2, pi/2]), q the body pitch rate; y,
    roll and yaw are dropped.
    """
    arr = _state(s)
    # As the original, the pitch is read from (q0, 0, q2, 0): roll and yaw parts are dropped.
    planar = np.array([arr[Q0], 0.0, arr[Q0 + 2], 0.0])
    euler = np.empty(3)
    quaternion_to_euler_into(planar, 0, euler, 0)
    return np.array([arr[0], arr[2], arr[3], arr[5], euler[1], arr[11]])
