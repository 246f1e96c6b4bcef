"""Attitude quaternions and 3-2-1 Euler angles, as the original implementation converts them.

The 3D plant stores its attitude as a unit quaternion q = (q0, q1, q2, q3), scalar first, body to
earth; the Euler angles (phi roll, theta pitch, psi yaw; aerospace 3-2-1 order, z down) are what
an agent is given when it asks for them. Both conversions follow ``euler2quat`` and
``quat2euler`` of the original (amchelmer/FHDP, ``lib/tools/math_tools.py``):

    q0 = c(phi/2) c(theta/2) c(psi/2) + s(phi/2) s(theta/2) s(psi/2)
    q1 = s(phi/2) c(theta/2) c(psi/2) - c(phi/2) s(theta/2) s(psi/2)
    q2 = c(phi/2) s(theta/2) c(psi/2) + s(phi/2) c(theta/2) s(psi/2)
    q3 = c(phi/2) c(theta/2) s(psi/2) - s(phi/2) s(theta/2) c(psi/2)

    phi   = atan2(2 (q0 q1 + q2 q3), q0^2 + q3^2 - q1^2 - q2^2)
    theta = arcsin(2 (q0 q2 - q3 q1))
    psi   = atan2(2 (q0 q3 + q1 q2), q0^2 + q1^2 - q2^2 - q3^2)

so theta lies in [-pi/2, pi/2] and phi, psi in [-pi, pi]: a vehicle pitched past the vertical is
read back as pitched less than 90 degrees, rolled and yawed by pi (the same rotation). The
original's 2D plant reads its pitch this way, which is the fold of ``Quadrotor2DParams.pitch``.
Both conversions normalise the quaternion first, as the original does. The arcsin argument is
clipped to [-1, 1]: rounding can put it a few ulp outside at the vertical, where the original
retried with a perturbed quaternion instead.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp.envs._arguments import as_finite

__all__ = ["euler_to_quaternion", "quaternion_to_euler"]


@numba.njit(cache=True)
def euler_to_quaternion_into(
    phi: float, theta: float, psi: float, out: NDArray[np.float64], at: int
) -> None:
    """Compiled: write the unit quaternion of (phi, theta, psi) into ``out[at:at + 4]``."""
    cphi, ctheta, cpsi = math.cos(phi / 2.0), math.cos(theta / 2.0), math.cos(psi / 2.0)
    sphi, stheta, spsi = math.sin(phi / 2.0), math.sin(theta / 2.0), math.sin(psi / 2.0)
    q0 = cphi * ctheta * cpsi + sphi * stheta * spsi
    q1 = sphi * ctheta * cpsi - cphi * stheta * spsi
    q2 = cphi * stheta * cpsi + sphi * ctheta * spsi
    q3 = cphi * ctheta * spsi - sphi * stheta * cpsi
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    out[at] = q0 / n
    out[at + 1] = q1 / n
    out[at + 2] = q2 / n
    out[at + 3] = q3 / n


@numba.njit(cache=True)
def normalize_quaternion_at(s: NDArray[np.float64], at: int) -> None:
    """Compiled: divide ``s[at:at + 4]`` by its Euclidean norm, in place."""
    n = math.sqrt(s[at] ** 2 + s[at + 1] ** 2 + s[at + 2] ** 2 + s[at + 3] ** 2)
    for i in range(at, at + 4):
        s[i] = s[i] / n


@numba.njit(cache=True)
def quaternion_to_euler_into(
    q: NDArray[np.float64], at: int, out: NDArray[np.float64], out_at: int
) -> None:
    """Compiled: write (phi, theta, psi) of the quaternion ``q[at:at + 4]`` into ``out``."""
    n = math.sqrt(q[at] ** 2 + q[at + 1] ** 2 + q[at + 2] ** 2 + q[at + 3] ** 2)
    qw, qx, qy, qz = q[at] / n, q[at + 1] / n, q[at + 2] / n, q[at + 3] / n
    out[out_at] = math.atan2(2.0 * (qw * qx + qy * qz), qw**2 + qz**2 - qx**2 - qy**2)
    out[out_at + 1] = math.asin(min(max(2.0 * (qw * qy - qz * qx), -1.0), 1.0))
    out[out_at + 2] = math.atan2(2.0 * (qw * qz + qx * qy), qw**2 + qx**2 - qy**2 - qz**2)


def euler_to_quaternion(euler: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion (q0, q1, q2, q3), shape (4,), of the Euler angles (phi, theta, psi) [rad]."""
    e = as_finite(euler, "euler", 3)
    out = np.empty(4)
    euler_to_quaternion_into(e[0], e[1], e[2], out, 0)
    return out


def quaternion_to_euler(q: ArrayLike) -> NDArray[np.float64]:
    """Euler angles (phi, theta, psi) [rad], shape (3,), of the quaternion ``q`` (normalised first).

    Raises ``ValueError`` for a quaternion of zero norm, which has no attitude.
    """
    arr = as_finite(q, "q", 4)
    if not np.any(arr != 0.0):
        raise ValueError(
            f"The 'q' parameter must be a quaternion of non-zero norm. Got {arr.tolist()} instead."
        )
    out = np.empty(3)
    quaternion_to_euler_into(arr, 0, out, 0)
    return out
