"""Analytic kinematics of the gantry: DH forward kinematics and geometric Jacobians.

Pure numpy, no MuJoCo. Metres and radians. Every function is batched over any leading dimensions:
``q`` of shape ``(..., n)`` gives results of shape ``(..., 4, 4)`` or ``(..., 6, n)``.

Frames
------
- frame 0 (``arm_base``): DH frame 0, on joint 1's axis under the crab, z0 pointing straight down.
- frame 6 (``wrist``): DH frame 6, the wrist centre (frames 4, 5 and 6 share this origin).
- ``tcp``: frame 6 moved ``TOOL_LENGTH`` along z6, the gripper's centre point between the fingertips.
- world: on the floor at the centre of the frame, z up, x along the runway beams.

Joint vector of the whole robot (``JOINTS``): ``[girder_x, crab_y, joint1 .. joint6]``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gantry_env.constants import (
    ARM_BASE_HEIGHT,
    DH_A,
    DH_ALPHA,
    DH_D,
    DH_THETA_OFFSET,
    R_WORLD_ARMBASE,
    TOOL_LENGTH,
)
from gantry_env.errors import GantryValueError

FloatArray = NDArray[np.float64]

_CA = np.cos(DH_ALPHA)  # (6,)
_SA = np.sin(DH_ALPHA)  # (6,)
_CA[np.abs(_CA) < 1e-15] = 0.0  # exact zeros for the +-90 deg twists
_SA[np.abs(_SA) < 1e-15] = 0.0


def _check_q(q: ArrayLike, n: int, name: str = "q") -> FloatArray:
    """``q`` as a float64 array of shape (..., n); ValueError if the shape is wrong or it is not finite."""
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise GantryValueError(
            f"{name} must have shape (..., {n}) (joint values [m] or [rad]); got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise GantryValueError(f"{name} must be finite; got NaN or inf in {arr.tolist()!r}")
    return arr


def dh_transforms(q_arm: FloatArray) -> FloatArray:
    """The six link transforms T(i-1 -> i): (..., 6) -> (..., 6, 4, 4). No input checks."""
    theta = q_arm + DH_THETA_OFFSET
    ct = np.cos(theta)
    st = np.sin(theta)
    T = np.zeros(q_arm.shape + (4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * _CA
    T[..., 0, 2] = st * _SA
    T[..., 0, 3] = DH_A * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * _CA
    T[..., 1, 2] = -ct * _SA
    T[..., 1, 3] = DH_A * st
    T[..., 2, 1] = _SA
    T[..., 2, 2] = _CA
    T[..., 2, 3] = DH_D
    T[..., 3, 3] = 1.0
    return T


def _chain(q_arm: FloatArray) -> FloatArray:
    """Cumulative transforms T0i for i = 1..6: (..., 6) -> (..., 6, 4, 4)."""
    T = dh_transforms(q_arm)
    out = np.empty_like(T)
    out[..., 0, :, :] = T[..., 0, :, :]
    for i in range(1, 6):
        out[..., i, :, :] = out[..., i - 1, :, :] @ T[..., i, :, :]
    return out


def _jacobian_of_point(T0: FloatArray, p: FloatArray) -> FloatArray:
    """Geometric Jacobian [v; w] (frame 0) of point p (..., 3) given T01..T06 (..., 6, 4, 4): (..., 6, 6)."""
    batch = p.shape[:-1]
    z = np.empty(batch + (6, 3))  # z_{i-1}, (..., 6, 3)
    o = np.empty(batch + (6, 3))  # o_{i-1}
    z[..., 0, :] = (0.0, 0.0, 1.0)
    o[..., 0, :] = 0.0
    z[..., 1:, :] = T0[..., :5, :3, 2]
    o[..., 1:, :] = T0[..., :5, :3, 3]
    r = p[..., None, :] - o  # (..., 6, 3)
    J = np.empty(batch + (6, 6))
    J[..., 0, :] = z[..., 1] * r[..., 2] - z[..., 2] * r[..., 1]
    J[..., 1, :] = z[..., 2] * r[..., 0] - z[..., 0] * r[..., 2]
    J[..., 2, :] = z[..., 0] * r[..., 1] - z[..., 1] * r[..., 0]
    J[..., 3:, :] = np.swapaxes(z, -1, -2)
    return J


# ----------------------------------------------------------------------------------------------
# The arm alone (the report's frames 0..6)
# ----------------------------------------------------------------------------------------------
def arm_fk(q: ArrayLike) -> FloatArray:
    """T06, the pose of frame 6 (wrist centre) in frame 0: (..., 6) [rad] -> (..., 4, 4) [m]."""
    qa = _check_q(q, 6)
    return _chain(qa)[..., 5, :, :]


def arm_fk_all(q: ArrayLike) -> FloatArray:
    """T01 .. T06: (..., 6) [rad] -> (..., 6, 4, 4) [m]."""
    return _chain(_check_q(q, 6))


def arm_jacobian(q: ArrayLike) -> FloatArray:
    """Geometric Jacobian [v; w] of frame 6's origin in frame 0 (the report's eq. 2): (..., 6) -> (..., 6, 6)."""
    qa = _check_q(q, 6)
    T0 = _chain(qa)
    return _jacobian_of_point(T0, T0[..., 5, :3, 3])


# ----------------------------------------------------------------------------------------------
# The whole gantry (8 DOF) in the world
# ----------------------------------------------------------------------------------------------
def _T_world_armbase(q_gantry: FloatArray) -> FloatArray:
    """World pose of frame 0 for gantry axes (..., 2): (..., 4, 4)."""
    T = np.zeros(q_gantry.shape[:-1] + (4, 4))
    T[..., :3, :3] = R_WORLD_ARMBASE
    T[..., 0, 3] = q_gantry[..., 0]
    T[..., 1, 3] = q_gantry[..., 1]
    T[..., 2, 3] = ARM_BASE_HEIGHT
    T[..., 3, 3] = 1.0
    return T


def T_world_armbase(q: ArrayLike) -> FloatArray:
    """World pose of DH frame 0 (site ``arm_base``): (..., 8) -> (..., 4, 4)."""
    return _T_world_armbase(_check_q(q, 8)[..., :2])


def fk_and_jacobian(q: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """World pose of ``tcp`` and its world-frame geometric Jacobian: (..., 8) -> ((..., 4, 4), (..., 6, 8))."""
    qq = _check_q(q, 8)
    T0 = _chain(qq[..., 2:])  # (..., 6, 4, 4) in frame 0
    T06 = T0[..., 5, :, :]
    p_tcp0 = T06[..., :3, 3] + TOOL_LENGTH * T06[..., :3, 2]  # (..., 3) in frame 0
    J_arm0 = _jacobian_of_point(T0, p_tcp0)  # (..., 6, 6) in frame 0

    T = np.empty(qq.shape[:-1] + (4, 4))
    T[..., :3, :3] = R_WORLD_ARMBASE @ T06[..., :3, :3]
    T[..., :3, 3] = p_tcp0 @ R_WORLD_ARMBASE.T
    T[..., 0, 3] += qq[..., 0]
    T[..., 1, 3] += qq[..., 1]
    T[..., 2, 3] += ARM_BASE_HEIGHT
    T[..., 3, :] = (0.0, 0.0, 0.0, 1.0)

    J = np.zeros(qq.shape[:-1] + (6, 8))
    J[..., 0, 0] = 1.0  # girder_x moves the tcp along world x
    J[..., 1, 1] = 1.0  # crab_y along world y
    J[..., :3, 2:] = R_WORLD_ARMBASE @ J_arm0[..., :3, :]
    J[..., 3:, 2:] = R_WORLD_ARMBASE @ J_arm0[..., 3:, :]
    return T, J


def fk(q: ArrayLike) -> FloatArray:
    """T_world_tcp, the world pose of ``tcp``: (..., 8) -> (..., 4, 4)."""
    qq = _check_q(q, 8)
    T06 = _chain(qq[..., 2:])[..., 5, :, :]
    T = _T_world_armbase(qq[..., :2]) @ T06
    T[..., :3, 3] += TOOL_LENGTH * T[..., :3, 2]
    return T


def jacobian(q: ArrayLike) -> FloatArray:
    """World-frame geometric Jacobian [v; w] of ``tcp``: (..., 8) -> (..., 6, 8)."""
    return fk_and_jacobian(q)[1]


def tcp_position(q: ArrayLike) -> FloatArray:
    """World position of ``tcp``: (..., 8) -> (..., 3) [m]."""
    return fk(q)[..., :3, 3]
