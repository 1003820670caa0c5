"""Rotations (SO(3)): exp and log maps, rotation errors, elementary rotations, quaternions, yaws.

Radians [rad] throughout; rotation matrices are (3, 3) float64 arrays that map vectors of the rotated
frame into the reference frame (``v_ref = R @ v_local``); a rotation vector ``w`` (3,) is
``axis * angle``; quaternions are (4,) in MuJoCo's order ``(w, x, y, z)``.

Numpy and MuJoCo only, nothing else of ``gantry_env`` but its error type: the one home of the rotation
helpers, below the model builder (:mod:`gantry_env.model.mjcf`), the kinematics, the robot and the tasks,
which all import it (and nothing of theirs is imported here: no cycle).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from gantry_env.errors import GantryValueError

FloatArray = NDArray[np.float64]

__all__ = [
    "as_rotation",
    "box_yaw",
    "exp",
    "hat",
    "log",
    "quat_from_matrix",
    "quat_from_yaw",
    "quarter_turn",
    "rot_x",
    "rot_z",
    "rotation_error",
    "rotation_error_vector",
    "wrap_angle",
    "zero_tiny",
]

_TWO_PI = 2.0 * math.pi
_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def wrap_angle(a: float) -> float:
    """Angle ``a`` [rad] wrapped into [-pi, pi] (returned unchanged when already inside)."""
    if -math.pi <= a <= math.pi:
        return a
    return (a + math.pi) % _TWO_PI - math.pi


def hat(w: FloatArray) -> FloatArray:
    """Skew matrix [w] (3, 3) of a vector w (3,): ``hat(w) @ v == cross(w, v)``."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp(w: FloatArray) -> FloatArray:
    """Rotation matrix exp([w]) (3, 3) of a rotation vector w (3,) [rad] (Rodrigues' formula)."""
    w0, w1, w2 = np.asarray(w, dtype=np.float64).tolist()
    th = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)  # [rad]
    if th < 1e-300:
        return np.eye(3)
    x, y, z = w0 / th, w1 / th, w2 / th  # unit axis
    s, v = math.sin(th), 1.0 - math.cos(th)  # I + s [a] + v [a]^2, with [a]^2 = a a^T - I written out
    return np.array(
        [
            [1.0 - v * (y * y + z * z), v * x * y - s * z, v * x * z + s * y],
            [v * x * y + s * z, 1.0 - v * (x * x + z * z), v * y * z - s * x],
            [v * x * z - s * y, v * y * z + s * x, 1.0 - v * (x * x + y * y)],
        ]
    )


def log(R: FloatArray) -> tuple[FloatArray, float]:
    """Rotation vector w (3,) [rad] and its angle [rad] in [0, pi] with exp([w]) = R (3, 3).

    Accurate near 0 (from the skew part) and near pi (axis from the symmetric part, sign from the skew
    part); at exactly pi either of the two opposite axes is a valid answer.
    """
    v = 0.5 * np.array((R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]))  # (3,) sin(angle) * axis
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)  # cos(angle)
    s = math.sqrt(float(v @ v))  # sin(angle)
    angle = math.atan2(s, c)
    if s < 1e-300:
        if c > 0.0:
            return np.zeros(3), 0.0
    elif c > -0.99:
        return v * (angle / s), angle
    # near pi: axis from the symmetric part, sign from v
    B = 0.5 * (R + R.T) - c * _EYE3  # (3, 3) = (1 - c) a a^T
    i = int(np.argmax(np.diag(B)))
    col = B[:, i]  # (3,) = (1 - c) a_i a, the largest column
    axis = col / math.sqrt(max(float(col @ col), 1e-300))  # unit axis, sign still open
    if float(axis @ v) < 0.0:
        axis = -axis
    return axis * angle, angle


def rotation_error(R_target: ArrayLike, R: ArrayLike) -> float:
    """Angle [rad] in [0, pi] of the rotation that takes ``R`` (3, 3) onto ``R_target`` (3, 3)."""
    Rt = np.asarray(R_target, dtype=np.float64)
    Rc = np.asarray(R, dtype=np.float64)
    if Rt.shape != (3, 3) or Rc.shape != (3, 3):
        raise GantryValueError(f"rotation_error needs two (3, 3) matrices; got {Rt.shape} and {Rc.shape}")
    return log(Rt @ Rc.T)[1]


def rotation_error_vector(R: FloatArray, R_des: FloatArray) -> FloatArray:
    """(3,) world-frame rotation error taking R (3, 3) towards R_des (3, 3): axis * sin(angle) [rad].

    The axial vector of the skew part of ``R_des R^T`` (equal to 0.5 * sum_i r_i x rd_i): a smooth,
    cheap error for a feedback law (its length saturates at 1 for 90 deg and falls again beyond; use
    :func:`log` where the angle itself is needed).
    """
    return np.array(rotation_error_components(R, R_des))


def rotation_error_components(R: FloatArray, R_des: FloatArray) -> tuple[float, float, float]:
    """:func:`rotation_error_vector` as three Python floats (for the per-step controller's hot path)."""
    m = (R_des @ R.T).ravel().tolist()
    return 0.5 * (m[7] - m[5]), 0.5 * (m[2] - m[6]), 0.5 * (m[3] - m[1])


def as_rotation(R: FloatArray, name: str) -> FloatArray:
    """R (3, 3) if it is a rotation within 1e-6; re-orthonormalised (SVD) when off by more than 1e-12.

    Raises GantryValueError (naming ``name``) if R is not orthonormal within 1e-6 or its determinant is
    not +1.
    """
    dev = float(np.abs(R.T @ R - _EYE3).max())
    det = float(R[0] @ np.cross(R[1], R[2])) if dev <= 1e-6 else float(np.linalg.det(R))
    if dev > 1e-6 or det <= 0.0:
        raise GantryValueError(
            f"{name} must be a rotation matrix (orthonormal within 1e-6, det +1); "
            f"got max|R^T R - I| = {dev:.3g}, det = {det:.6g}"
        )
    if dev > 1e-12:
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    return R


def rot_x(t: float) -> FloatArray:
    """Rotation (3, 3) by ``t`` [rad] about x."""
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(t: float) -> FloatArray:
    """Rotation (3, 3) by ``t`` [rad] about z."""
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def zero_tiny(M: FloatArray, tol: float = 1e-15) -> FloatArray:
    """Copy of M with the entries of magnitude below ``tol`` set to exactly 0 (e.g. cos(90 deg))."""
    M = np.array(M, dtype=np.float64)
    M[np.abs(M) < tol] = 0.0
    return M


def quat_from_matrix(R: FloatArray) -> FloatArray:
    """Unit quaternion (4,) ``(w, x, y, z)`` of the rotation R (3, 3), with ``w >= 0``.

    Components below 1e-15 in magnitude are set to exactly 0 (clean numbers for the MJCF).
    """
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    if q[0] < 0:
        q = -q
    return zero_tiny(q)


def box_yaw(quat: FloatArray) -> float:
    """Turn [rad] about the vertical of a quaternion (w, x, y, z): a box's yaw (exact for a box resting on
    a face, i.e. a turn about the vertical only)."""
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_from_yaw(yaw: float) -> FloatArray:
    """(4,) quaternion (w, x, y, z) of a turn ``yaw`` [rad] about the vertical."""
    return np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])


def quarter_turn(angle: float) -> float:
    """``angle`` [rad] wrapped into [-pi/4, pi/4): the shortest of the four equivalent turns of a square box."""
    q = 0.5 * math.pi
    return angle - q * round(angle / q)
