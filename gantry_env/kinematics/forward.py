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

Implementation
--------------
Two implementations of the same DH chain live here:

- the *reference* one (:func:`dh_transforms`, ``_chain``): 4x4 link matrices multiplied in turn,
  the textbook form; :func:`arm_fk_all` uses it;
- the *fast* one (``_frames``): the chain written on the axes and origins of the frames, each a
  3-tuple of components, each component a Python float (one configuration) or a numpy array of
  shape ``(N,)`` (a batch). A DH step ``R_i = R_{i-1} Rz(theta_i) Rx(alpha_i)`` then costs two
  linear combinations of columns, and the twists of this arm (0, +-90 deg) and its zero ``a``/``d``
  entries skip whole terms (decided once, from the DH table in ``constants``, not hard-coded).
  One configuration runs on floats with :mod:`math` (no small-array overhead), a batch on
  ``(N,)`` arrays (no ``...`` fancy indexing, no 4x4 temporaries).

``tests/test_kinematics.py`` proves that both agree with each other and with MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gantry_env.errors import GantryValueError
from gantry_env.model.constants import (
    ARM_BASE_HEIGHT,
    DH_A,
    DH_ALPHA,
    DH_D,
    DH_THETA_OFFSET,
    R_WORLD_ARMBASE,
    TOOL_LENGTH,
)

FloatArray = NDArray[np.float64]

_CA = np.cos(DH_ALPHA)  # (6,)
_SA = np.sin(DH_ALPHA)  # (6,)
_CA[np.abs(_CA) < 1e-15] = 0.0  # exact zeros for the +-90 deg twists
_SA[np.abs(_SA) < 1e-15] = 0.0
_CA.setflags(write=False)
_SA.setflags(write=False)


def _check_q(q: ArrayLike, n: int, name: str = "q") -> FloatArray:
    """``q`` as a float64 array of shape (..., n); ValueError if the shape is wrong or it is not finite."""
    if isinstance(q, np.ndarray) and q.dtype.kind not in "biuf":
        raise GantryValueError(
            f"{name} must be real numbers (joint values [m] or [rad]) of shape (..., {n}); got dtype {q.dtype}"
        )
    try:
        arr = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise GantryValueError(
            f"{name} must be an array of real numbers of shape (..., {n}) (joint values [m] or [rad]); "
            f"could not convert {type(q).__name__}: {exc}"
        ) from None
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise GantryValueError(f"{name} must have shape (..., {n}) (joint values [m] or [rad]); got shape {arr.shape}")
    finite = np.isfinite(arr)
    if not finite.all():
        bad = np.argwhere(~finite)
        raise GantryValueError(
            f"{name} must be finite; got {len(bad)} NaN/inf value(s) of {arr.size}, the first at index "
            f"{tuple(int(i) for i in bad[0])}: {arr[tuple(bad[0])]}"
        )
    return arr


# ----------------------------------------------------------------------------------------------
# Reference implementation: 4x4 link transforms multiplied in turn
# ----------------------------------------------------------------------------------------------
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


def _T_world_armbase(q_gantry: FloatArray) -> FloatArray:
    """World pose of frame 0 for gantry axes (..., 2): (..., 4, 4)."""
    T = np.zeros(q_gantry.shape[:-1] + (4, 4))
    T[..., :3, :3] = R_WORLD_ARMBASE
    T[..., 0, 3] = q_gantry[..., 0]
    T[..., 1, 3] = q_gantry[..., 1]
    T[..., 2, 3] = ARM_BASE_HEIGHT
    T[..., 3, 3] = 1.0
    return T


def _reference_fk_and_jacobian(q: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """fk_and_jacobian by 4x4 matrix products (the reference the fast path is tested against)."""
    qq = _check_q(q, 8)
    T0 = _chain(qq[..., 2:])  # (..., 6, 4, 4) in frame 0
    T06 = T0[..., 5, :, :]
    p_tcp0 = T06[..., :3, 3] + TOOL_LENGTH * T06[..., :3, 2]  # (..., 3) in frame 0
    J_arm0 = _jacobian_of_point(T0, p_tcp0)  # (..., 6, 6) in frame 0
    T = _T_world_armbase(qq[..., :2]) @ T06
    T[..., :3, 3] += TOOL_LENGTH * T[..., :3, 2]
    J = np.zeros(qq.shape[:-1] + (6, 8))
    J[..., 0, 0] = 1.0  # girder_x moves the tcp along world x
    J[..., 1, 1] = 1.0  # crab_y along world y
    J[..., :3, 2:] = R_WORLD_ARMBASE @ J_arm0[..., :3, :]
    J[..., 3:, 2:] = R_WORLD_ARMBASE @ J_arm0[..., 3:, :]
    return T, J


# ----------------------------------------------------------------------------------------------
# Fast implementation: the chain on frame axes/origins as 3-tuples of floats or (N,) arrays
# ----------------------------------------------------------------------------------------------
Vec = tuple[Any, Any, Any]  # 3 components, each a float or an (N,) array

# One DH step per joint: (cos alpha, sin alpha, a, d) as Python floats, exact 0/+-1 for the twists.
_STEPS: tuple[tuple[float, float, float, float], ...] = tuple(
    (float(_CA[i]), float(_SA[i]), float(DH_A[i]), float(DH_D[i])) for i in range(6)
)
_OFFSETS: tuple[float, ...] = tuple(float(x) for x in DH_THETA_OFFSET)
_TOOL = float(TOOL_LENGTH)
_BASE_Z = float(ARM_BASE_HEIGHT)
# Frame 0 in the world: its axes (columns of R_WORLD_ARMBASE) as tuples of floats.
_R_WA: tuple[Vec, Vec, Vec] = tuple(  # type: ignore[assignment]
    tuple(float(R_WORLD_ARMBASE[r, c]) for r in range(3)) for c in range(3)
)
_IDENTITY: tuple[Vec, Vec, Vec] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_ORIGIN: Vec = (0.0, 0.0, 0.0)


def _frames(c: Sequence[Any], s: Sequence[Any], axes0: tuple[Vec, Vec, Vec], o0: Vec) -> tuple[list, list]:
    """Axes and origins of frames 0..6 from cos/sin of theta_1..6, frame 0 given by axes0, o0.

    Returns ``(axes, origins)``: ``axes[i] = (x_i, y_i, z_i)``, ``origins[i] = o_i``, each a Vec in
    the frame that ``axes0``/``o0`` are expressed in (frame 0 itself, or the world).
    """
    X, Y, Z = axes0
    org = o0
    axes = [axes0]
    origins = [org]
    for i in range(6):
        ct, st = c[i], s[i]
        ca, sa, a, d = _STEPS[i]
        if d != 0.0:  # o_i = o_{i-1} + d_i z_{i-1} + a_i x_i
            org = (org[0] + d * Z[0], org[1] + d * Z[1], org[2] + d * Z[2])
        # Rz(theta): x' = ct x + st y, y' = ct y - st x; then Rx(alpha): y = ca y' + sa z, z = ca z - sa y'
        x = (ct * X[0] + st * Y[0], ct * X[1] + st * Y[1], ct * X[2] + st * Y[2])
        u = (ct * Y[0] - st * X[0], ct * Y[1] - st * X[1], ct * Y[2] - st * X[2])
        if sa == 0.0 and ca == 1.0:
            y, z = u, Z
        elif ca == 0.0 and sa == 1.0:
            y, z = Z, (-u[0], -u[1], -u[2])
        elif ca == 0.0 and sa == -1.0:
            y, z = (-Z[0], -Z[1], -Z[2]), u
        else:  # any other twist
            y = (ca * u[0] + sa * Z[0], ca * u[1] + sa * Z[1], ca * u[2] + sa * Z[2])
            z = (ca * Z[0] - sa * u[0], ca * Z[1] - sa * u[1], ca * Z[2] - sa * u[2])
        if a != 0.0:
            org = (org[0] + a * x[0], org[1] + a * x[1], org[2] + a * x[2])
        X, Y, Z = x, y, z
        axes.append((X, Y, Z))
        origins.append(org)
    return axes, origins


def _jac_columns(axes: list, origins: list, p: Vec) -> list[tuple[Vec, Vec]]:
    """Geometric Jacobian columns of point p for joints 1..6: [(z_{i-1} x (p - o_{i-1}), z_{i-1})]."""
    cols = []
    for i in range(6):
        z = axes[i][2]
        o = origins[i]
        r0, r1, r2 = p[0] - o[0], p[1] - o[1], p[2] - o[2]
        cols.append(((z[1] * r2 - z[2] * r1, z[2] * r0 - z[0] * r2, z[0] * r1 - z[1] * r0), z))
    return cols


def _trig(q_arm: Sequence[Any], cos: Callable, sin: Callable) -> tuple[list, list]:
    theta = [q_arm[i] + _OFFSETS[i] for i in range(6)]
    return [cos(t) for t in theta], [sin(t) for t in theta]


def _pose_flat(x: Vec, y: Vec, z: Vec, p: Vec) -> list:
    """Row-major entries of the 4x4 pose [[x y z p]; [0 0 0 1]]."""
    return [x[0], y[0], z[0], p[0], x[1], y[1], z[1], p[1], x[2], y[2], z[2], p[2], 0.0, 0.0, 0.0, 1.0]


def _jac_flat(cols: list[tuple[Vec, Vec]], lead: list[list[float]] | None) -> list:
    """Row-major entries of [v; w] (6 rows); ``lead``: constant leading columns per row (gantry axes)."""
    vx, vy, vz = zip(*[col[0] for col in cols], strict=True)  # each: 6 components, one per joint
    wx, wy, wz = zip(*[col[1] for col in cols], strict=True)
    if lead is None:
        return [*vx, *vy, *vz, *wx, *wy, *wz]
    l0, l1, l2, l3, l4, l5 = lead
    return [*l0, *vx, *l1, *vy, *l2, *vz, *l3, *wx, *l4, *wy, *l5, *wz]


# d p_tcp / d (girder_x, crab_y): world x and world y; no rotation.
_GANTRY_COLUMNS = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]


def _assemble(flat: list, n: int) -> FloatArray:
    """Stack ``flat`` (floats or (n,) arrays) into an (n, len(flat)) array."""
    out = np.zeros((n, len(flat)))
    for k, v in enumerate(flat):
        if not (isinstance(v, float) and v == 0.0):  # zeros are there already
            out[:, k] = v
    return out


def _eval(q: ArrayLike, ndof: int, build: Callable[..., tuple[list, ...]], shapes: tuple) -> tuple:
    """Check q (..., ndof), run ``build(components, cos, sin)`` and shape its flat outputs."""
    arr = _check_q(q, ndof)
    if arr.ndim == 1:
        flats = build(arr.tolist(), math.cos, math.sin)
        return tuple(np.array(f).reshape(sh) for f, sh in zip(flats, shapes, strict=True))
    batch = arr.shape[:-1]
    flat_q = arr.reshape(-1, ndof)
    n = flat_q.shape[0]
    comps = list(np.ascontiguousarray(flat_q.T))  # ndof arrays of shape (n,)
    flats = build(comps, np.cos, np.sin)
    return tuple(_assemble(f, n).reshape(batch + sh) for f, sh in zip(flats, shapes, strict=True))


def _build_arm_fk(qa: Sequence[Any], cos: Callable, sin: Callable) -> tuple[list]:
    c, s = _trig(qa, cos, sin)
    axes, origins = _frames(c, s, _IDENTITY, _ORIGIN)
    return (_pose_flat(axes[6][0], axes[6][1], axes[6][2], origins[6]),)


def _build_arm_jacobian(qa: Sequence[Any], cos: Callable, sin: Callable) -> tuple[list]:
    c, s = _trig(qa, cos, sin)
    axes, origins = _frames(c, s, _IDENTITY, _ORIGIN)
    return (_jac_flat(_jac_columns(axes, origins, origins[6]), None),)


def _tcp_world(qq: Sequence[Any], cos: Callable, sin: Callable) -> tuple[list, list, Vec]:
    c, s = _trig(qq[2:], cos, sin)
    o0 = (qq[0], qq[1], _BASE_Z)  # frame 0's origin in the world
    axes, origins = _frames(c, s, _R_WA, o0)
    z6, o6 = axes[6][2], origins[6]
    p = (o6[0] + _TOOL * z6[0], o6[1] + _TOOL * z6[1], o6[2] + _TOOL * z6[2])
    return axes, origins, p


def _build_fk(qq: Sequence[Any], cos: Callable, sin: Callable) -> tuple[list]:
    axes, _, p = _tcp_world(qq, cos, sin)
    return (_pose_flat(axes[6][0], axes[6][1], axes[6][2], p),)


def _build_fk_and_jacobian(qq: Sequence[Any], cos: Callable, sin: Callable) -> tuple[list, list]:
    axes, origins, p = _tcp_world(qq, cos, sin)
    return _pose_flat(axes[6][0], axes[6][1], axes[6][2], p), _jac_flat(_jac_columns(axes, origins, p), _GANTRY_COLUMNS)


# ----------------------------------------------------------------------------------------------
# The arm alone (the report's frames 0..6)
# ----------------------------------------------------------------------------------------------
def arm_fk(q: ArrayLike) -> FloatArray:
    """T06, the pose of frame 6 (wrist centre) in frame 0: (..., 6) [rad] -> (..., 4, 4) [m]."""
    return _eval(q, 6, _build_arm_fk, ((4, 4),))[0]


def arm_fk_all(q: ArrayLike) -> FloatArray:
    """T01 .. T06: (..., 6) [rad] -> (..., 6, 4, 4) [m]."""
    return _chain(_check_q(q, 6))


def arm_jacobian(q: ArrayLike) -> FloatArray:
    """Geometric Jacobian [v; w] of frame 6's origin in frame 0 (the report's eq. 2).

    (..., 6) [rad] -> (..., 6, 6); rows: linear [m/rad] then angular [rad/rad] velocity, in frame 0.
    """
    return _eval(q, 6, _build_arm_jacobian, ((6, 6),))[0]


# ----------------------------------------------------------------------------------------------
# The whole gantry (8 DOF) in the world
# ----------------------------------------------------------------------------------------------
def T_world_armbase(q: ArrayLike) -> FloatArray:
    """World pose of DH frame 0 (site ``arm_base``): (..., 8) -> (..., 4, 4)."""
    return _T_world_armbase(_check_q(q, 8)[..., :2])


def fk_and_jacobian(q: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """World pose of ``tcp`` and its world-frame geometric Jacobian, from one pass over the chain.

    (..., 8) -> (T_world_tcp (..., 4, 4), J_world_tcp (..., 6, 8)).
    """
    T, J = _eval(q, 8, _build_fk_and_jacobian, ((4, 4), (6, 8)))
    return T, J


def fk(q: ArrayLike) -> FloatArray:
    """T_world_tcp, the world pose of ``tcp``: (..., 8) -> (..., 4, 4)."""
    return _eval(q, 8, _build_fk, ((4, 4),))[0]


def jacobian(q: ArrayLike) -> FloatArray:
    """World-frame geometric Jacobian [v; w] of ``tcp``: (..., 8) -> (..., 6, 8)."""
    return fk_and_jacobian(q)[1]


def tcp_position(q: ArrayLike) -> FloatArray:
    """World position of ``tcp``: (..., 8) -> (..., 3) [m]."""
    return fk(q)[..., :3, 3]
