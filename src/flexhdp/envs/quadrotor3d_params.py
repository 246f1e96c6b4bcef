"""Parameters of the 3D AR.Drone 2.0 plant, and their packed layout.

:class:`Quadrotor3DParams` is :class:`~flexhdp.envs.quadrotor2d_params.AirframeParams` (the fields
the 2D plant has, with the same defaults and checks) plus the terms that act only outside the x-z
plane: the roll and yaw inertias, the rotor reaction torque and the fuselage yaw damping of the
original ``QuadRotor3DPlant`` (amchelmer/FHDP, ``lib/plants/quad_rotor_plant/
quad_rotor_3d_plant.py``). The compiled kernels of :mod:`flexhdp.envs.quadrotor3d_dynamics` read
it as one float array (:meth:`Quadrotor3DParams.as_array`); its first ``N_SHARED`` slots are the
2D layout's, the ``P3_*`` constants give the rest.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from numpy.typing import NDArray

from flexhdp._validation import check_real
from flexhdp.envs.quadrotor2d_params import N_SHARED, AirframeParams

__all__ = ["Quadrotor3DParams"]

# Slots after the shared ones (0..N_SHARED-1, the 2D layout's P_* constants).
P3_IXX = N_SHARED
P3_IZZ = N_SHARED + 1
P3_CP = N_SHARED + 2
P3_QFACTOR = N_SHARED + 3
P3_CQ = N_SHARED + 4
N3_PACKED = N_SHARED + 5
# The environment appends its action Box (4 low, 4 high) for its transition kernels.
P3_A_LOW, P3_A_HIGH = N3_PACKED, N3_PACKED + 4
N3_TASK_PACKED = N3_PACKED + 8


@dataclasses.dataclass(frozen=True)
class Quadrotor3DParams(AirframeParams):
    """Physical and numerical parameters of the 3D AR.Drone 2.0 plant.

    Every field of :class:`~flexhdp.envs.quadrotor2d_params.Quadrotor2DParams` but ``pitch`` (the 3D
    attitude is a quaternion; there is no pitch representation to choose), with the same
    defaults and checks, and:

    Parameters
    ----------
    inertia_xx : float, default 2.25e-3
        Roll moment of inertia I_xx [kg m^2] (2 * 0.05 kg * l^2, as I_yy).
    inertia_zz : float, default 4.5e-3
        Yaw moment of inertia I_zz [kg m^2] (4 * 0.05 kg * l^2, all four arms).
    rotor_torque_factor : float, default 0.5
        Rotor reaction torque Q_i = factor * P_i / omega_i [N m per W/RPM], P_i = c_P omega_i^3
        (the original's ``tau_engine = 0.5 * P / omega``).
    torque_coefficient : float, default 0.005
        Fuselage yaw damping M_z = -sign(r) 1/2 rho r^2 * coefficient (the original's
        ``_TORQUE_COEFFICIENT``) [m^5].
    """

    inertia_xx: float = 2.25e-3
    inertia_zz: float = 4.5e-3
    rotor_torque_factor: float = 0.5
    torque_coefficient: float = 0.005

    def _check_subclass_fields(self, owner: str) -> None:
        for name in ("inertia_xx", "inertia_zz"):
            value = check_real(getattr(self, name), name, owner, low=0.0, low_inclusive=False)
            object.__setattr__(self, name, value)
        for name in ("rotor_torque_factor", "torque_coefficient"):
            object.__setattr__(self, name, check_real(getattr(self, name), name, owner, low=0.0))

    @functools.cached_property
    def _packed(self) -> NDArray[np.float64]:
        p = self._pack_shared(N3_PACKED)
        p[P3_IXX] = self.inertia_xx
        p[P3_IZZ] = self.inertia_zz
        p[P3_CP] = self.power_coefficient
        p[P3_QFACTOR] = self.rotor_torque_factor
        p[P3_CQ] = self.torque_coefficient
        p.setflags(write=False)
        return p

    def as_array(self) -> NDArray[np.float64]:
        """Parameters packed for the compiled kernels, shape (22,), read-only and cached.

        Slots 0..16 are laid out as in ``Quadrotor2DParams.as_array()`` (the ``P_*`` constants of
        :mod:`flexhdp.envs.quadrotor2d_params`), slots 17..21 by this module's ``P3_*``.
        """
        return self._packed
