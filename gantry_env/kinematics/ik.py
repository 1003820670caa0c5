"""Inverse kinematics of the gantry: the report's Jacobian method, damped least squares, closed form.

Units: metres [m] and radians [rad]. Frames as in :mod:`gantry_env.kinematics` (frame 0 = DH frame 0
under the crab, z0 pointing down; frame 6 = the wrist centre; ``tcp`` = frame 6 moved
``TOOL_LENGTH`` along z6; world z up).

What is here
------------
- :func:`arm_ik` -- the 6-DOF arm alone (frame 6 in frame 0), two methods:

  * ``method="report"``: the report's method, ``q <- q + J^-1 dx`` with the *plain* inverse, along a
    straight path from the start pose to the target (``path_steps`` points, one closed-loop step
    each), then Newton steps at the target. No damping, no joint limits while iterating (the report
    had none); the result counts as converged only if it is within the joint ranges. For a position
    target (3,) the plain inverse is that of the 3x3 block of joints 1-3: frame 6's origin is on the
    axes of joints 4, 5 and 6, so their linear-velocity columns are exactly zero and ``J_v = [A 0]``.
    For a pose target (4, 4) it is the full 6x6 ``J``, which is singular wherever ``theta5 = 0``
    (joints 4 and 6 aligned) -- the report's own start pose is such a point.
  * ``method="dls"`` (default): damped least squares (Levenberg-Marquardt damping
    ``lambda^2 = lambda0^2 + |e|^2``, step capped, joints clamped to their ranges with saturated joints
    dropped from the step), stable at singularities. With ``init="analytic"`` (default) it starts
    from the closed-form solution nearest ``q0`` (below) and only polishes; with ``init="q0"`` it is a
    pure Jacobian solver iterating from ``q0``.

- Closed form of the arm (:func:`arm_ik_analytic`): the arm has a spherical wrist, and the DH table
  reduces to ``R06 = Rz(q1) Ry(q2+q3) Rz(q4+pi/2) Ry(-q5) Rz(q6)`` and
  ``o6 = Rz(q1) (px, d2+d3, 0) + (0, 0, d1 + h)`` with ``px = a2 sin q2 + d4 sin(q2+q3)``,
  ``h = a2 cos q2 + d4 cos(q2+q3)``. Joints 1-3 follow from the wrist centre (an offset planar 2R
  arm: 2 x 2 branches), joints 4-6 from ZYZ Euler angles of ``(R03)^T R06`` (2 branches); only
  branches inside the joint ranges are returned. ``theta5`` within +-90 deg means the forearm axis z3
  must not point away from the tool axis z6 (``cos q5 = z3 . z6 >= 0``).

- :func:`gantry_ik` -- all 8 joints, target = world pose (4, 4) or position (3,) of ``tcp``.
  Redundancy (8 joints, 6 constraints) is resolved by a posture cost: the gantry axes carry the long
  moves and the arm stays as close as it can to ``q0`` and, with weight ``posture_weight``, to home.
  Method: a vectorised closed-form search. Candidate shoulder/elbow configurations (joint 1 on a
  grid plus the values of ``q0``, home and the tool's heading; joint 3, or the forearm angle
  ``q2+q3``, on a grid plus ``q0``'s and home's; joint 2 then solved for the wrist height, which the
  gantry cannot change) are checked for joint ranges, the wrist condition ``z3 . z6 >= 0`` and the
  gantry's travel (the gantry takes the rest of the horizontal offset). Where a preferred candidate
  would drive the gantry past its travel, the gantry is clamped to its range and the arm solved in
  closed form for what is left (the arm then reaches out). The cheapest valid candidate gets its
  wrist in closed form, and the result is checked with :func:`gantry_env.kinematics.fk` and polished
  by weighted DLS (8 DOF) when needed. Fallbacks: DLS from ``q0`` with a null-space posture term,
  then DLS from seeded random in-range restarts.

- :func:`differential_ik_step` -- one weighted-DLS step per control period, the law of the envs'
  Cartesian control: the gantry axes are cheap in the joint metric (they carry the long moves), a
  null-space term pulls the arm towards home, axes at a limit that the step would push further out
  are frozen.

Every Jacobian step above is the one damped-least-squares law of :mod:`gantry_env.kinematics.dls`,
with the parameters named there, and keeps the joints within their ranges the one way named there
(:func:`gantry_env.kinematics.dls.dls_step_within_limits`: the joints a limit stops are frozen and the
step solved again); rotations come from :mod:`gantry_env.rotations`.

Every solver checks its final answer with :mod:`gantry_env.kinematics` (``arm_fk`` / ``fk``):
``IKResult.converged`` is true only if the position error is at most ``tol_pos``, the rotation error
at most ``tol_rot`` and ``q`` is within the joint ranges.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gantry_env import rotations as so3
from gantry_env.errors import GantryValueError
from gantry_env.kinematics import dls, forward
from gantry_env.model.constants import (
    ARM_BASE_HEIGHT,
    ARM_LOWER,
    ARM_UPPER,
    DH_A,
    DH_D,
    HOME_QPOS,
    Q_LOWER,
    Q_UPPER,
    TOOL_LENGTH,
)
from gantry_env.rotations import rotation_error, rotation_error_components, rotation_error_vector

FloatArray = NDArray[np.float64]
#: q -> (p_ee (3,), R_ee (3, 3), J_ee (6, n)): the solved point's pose and Jacobian (see _dls_iterate)
_PoseJacobian = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]

__all__ = [
    "differential_ik_step",
    "rotation_error_vector",
    "IKResult",
    "Q_HOME",
    "R_WORLD_TCP_DOWN",
    "arm_ik",
    "arm_ik_analytic",
    "arm_ik_track",
    "gantry_ik",
    "rotation_error",
]

# ----------------------------------------------------------------------------------------------
# Constants
# ----------------------------------------------------------------------------------------------
Q_HOME: FloatArray = np.array(HOME_QPOS, dtype=np.float64)  # (8,) home pose [m, m, rad x 6]
Q_HOME.setflags(write=False)
# World orientation of the tcp at home: gripper pointing straight down (z_tcp = -z_world), exact.
R_WORLD_TCP_DOWN: FloatArray = np.diag([-1.0, 1.0, -1.0])  # (3, 3)
R_WORLD_TCP_DOWN.setflags(write=False)

# The arm's DH numbers the closed form uses (the rest of the table is zero: spherical wrist).
_D1 = float(DH_D[0])  # [m] frame 0 -> shoulder along z0
_DY = float(DH_D[1] + DH_D[2])  # [m] constant offset of the wrist from joint 1's axis (11.5 mm)
_A2 = float(DH_A[1])  # [m] upper arm
_D4 = float(DH_D[3])  # [m] forearm (elbow -> wrist centre)
_HALF_PI = 0.5 * math.pi
_ARM_LO = np.asarray(ARM_LOWER, dtype=np.float64)  # (6,)
_ARM_HI = np.asarray(ARM_UPPER, dtype=np.float64)  # (6,)
_Q_LO = np.asarray(Q_LOWER, dtype=np.float64)  # (8,)
_Q_HI = np.asarray(Q_UPPER, dtype=np.float64)  # (8,)
_ARM_LO_T = tuple(float(v) for v in _ARM_LO)
_ARM_HI_T = tuple(float(v) for v in _ARM_HI)
_RANGE_TOL = 1e-10  # [rad] a closed-form branch this far past a limit is clipped, not dropped
_FLIP = np.array([1.0, -1.0, -1.0])  # R_WORLD_ARMBASE = diag(_FLIP)


@dataclass(frozen=True)
class IKResult:
    """Outcome of an IK solve.

    Attributes:
        q: joint values, (6,) for :func:`arm_ik`, (8,) for :func:`gantry_ik` [m, rad]; always within
            the joint ranges for ``method="dls"`` and :func:`gantry_ik`.
        converged: True only if the final errors, recomputed with the forward kinematics, are within
            the tolerances and ``q`` is within the joint ranges.
        pos_error: distance between reached and target position [m].
        rot_error: angle of the rotation from reached to target orientation [rad]; 0.0 for a
            position-only target (orientation free).
        iterations: Jacobian iterations used (0 when the closed-form seed was already within
            tolerance).
    """

    q: FloatArray
    converged: bool
    pos_error: float
    rot_error: float
    iterations: int


# ----------------------------------------------------------------------------------------------
# Input checks
# ----------------------------------------------------------------------------------------------
def _as_vector(x: ArrayLike, n: int, name: str, what: str) -> FloatArray:
    try:
        arr = np.array(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise GantryValueError(f"{name} must be a sequence of {n} numbers ({what}); got {x!r}") from exc
    if arr.shape != (n,):
        raise GantryValueError(f"{name} must have shape ({n},) ({what}); got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise GantryValueError(f"{name} must be finite; got NaN or inf in {arr.tolist()!r}")
    return arr


def _check_target(target: ArrayLike, name: str = "target") -> tuple[FloatArray, FloatArray | None]:
    """(position (3,), rotation (3, 3) or None) from a 3-vector or a 4x4 homogeneous pose."""
    try:
        arr = np.array(target, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise GantryValueError(
            f"{name} must be a position (3,) [m] or a homogeneous pose (4, 4); got {target!r}"
        ) from exc
    if arr.shape not in ((3,), (4, 4)):
        raise GantryValueError(
            f"{name} must be a position (3,) [m] or a homogeneous pose (4, 4); got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise GantryValueError(f"{name} must be finite; got NaN or inf")
    if arr.shape == (3,):
        return arr, None
    if np.abs(arr[3] - (0.0, 0.0, 0.0, 1.0)).max() > 1e-9:
        raise GantryValueError(f"{name}'s last row must be [0, 0, 0, 1]; got {arr[3].tolist()}")
    return arr[:3, 3].copy(), so3.as_rotation(arr[:3, :3].copy(), f"{name}[:3, :3]")


def _check_tol(x: float, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise GantryValueError(f"{name} must be a positive number; got {x!r}") from exc
    if not (math.isfinite(v) and v > 0.0):
        raise GantryValueError(f"{name} must be a positive finite number; got {x!r}")
    return v


def _check_int(x: int, name: str, lo: int = 0) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or int(x) < lo:
        raise GantryValueError(f"{name} must be an integer >= {lo}; got {x!r}")
    return int(x)


def _errors(p: FloatArray, R: FloatArray, p_t: FloatArray, R_t: FloatArray | None) -> tuple[float, float]:
    pos = float(np.linalg.norm(p_t - p))
    rot = 0.0 if R_t is None else so3.log(R_t @ R.T)[1]
    return pos, rot


def _in_range(q: FloatArray, lo: FloatArray, hi: FloatArray) -> bool:
    return bool(np.all(q >= lo) and np.all(q <= hi))


# ----------------------------------------------------------------------------------------------
# Closed form of the arm
# ----------------------------------------------------------------------------------------------
def _wrist_solutions(
    q1: float, s: float, R06: FloatArray, q456_ref: tuple[float, float, float]
) -> list[tuple[float, float, float]]:
    """(q4, q5, q6) with Rz(q4+pi/2) Ry(-q5) Rz(q6) = Ry(-s) Rz(-q1) R06, |q5| <= pi/2 (0-2 branches)."""
    c1, s1 = math.cos(q1), math.sin(q1)
    cs, ss = math.cos(s), math.sin(s)
    # M = Ry(-s) Rz(-q1) R06
    r0, r1, r2 = R06[0], R06[1], R06[2]
    a0 = c1 * r0 + s1 * r1  # row 0 of Rz(-q1) R06
    a1 = -s1 * r0 + c1 * r1  # row 1
    m0 = cs * a0 - ss * r2  # row 0 of M
    m2 = ss * a0 + cs * r2  # row 2 of M
    m1 = a1
    m22 = float(m2[2])
    if m22 < -1e-12:  # |q5| would exceed 90 deg
        return []
    st = math.hypot(float(m0[2]), float(m1[2]))  # sin(theta), theta = -q5 in [0, pi/2]
    theta = math.atan2(st, m22)
    out: list[tuple[float, float, float]] = []
    if st < 1e-9:  # wrist singular (q5 ~ 0): only q4 + q6 is defined; keep q4 of the reference
        total = math.atan2(float(m1[0]), float(m0[0]))  # phi + psi
        q4 = q456_ref[0]
        out.append((q4, -theta, so3.wrap_angle(total - (q4 + _HALF_PI))))
        return out
    phi = math.atan2(float(m1[2]), float(m0[2]))
    psi = math.atan2(float(m2[1]), -float(m2[0]))
    out.append((so3.wrap_angle(phi - _HALF_PI), -theta, so3.wrap_angle(psi)))
    out.append((so3.wrap_angle(phi + _HALF_PI), theta, so3.wrap_angle(psi + math.pi)))
    return out


def _arm_position_branches(p: FloatArray) -> list[tuple[float, float, float]]:
    """(q1, q2, q3) placing frame 6's origin at p (3,) in frame 0, within the ranges (0-4 branches)."""
    x, y, z = float(p[0]), float(p[1]), float(p[2])
    h = z - _D1
    r2 = x * x + y * y - _DY * _DY
    if r2 < -1e-15:
        return []
    px = math.sqrt(max(r2, 0.0))
    out: list[tuple[float, float, float]] = []
    base = math.atan2(y, x)
    lo, hi = _ARM_LO_T, _ARM_HI_T
    for px1 in (px, -px) if px > 0.0 else (0.0,):
        q1 = so3.wrap_angle(base - math.atan2(_DY, px1))
        c3 = (px1 * px1 + h * h - _A2 * _A2 - _D4 * _D4) / (2.0 * _A2 * _D4)
        if abs(c3) > 1.0 + 1e-12:
            continue
        a3 = math.acos(min(1.0, max(-1.0, c3)))
        for q3 in (a3, -a3) if a3 > 0.0 else (0.0,):
            q2 = so3.wrap_angle(math.atan2(px1, h) - math.atan2(_D4 * math.sin(q3), _A2 + _D4 * math.cos(q3)))
            qs = (q1, q2, q3)
            if all(lo[i] - _RANGE_TOL <= qs[i] <= hi[i] + _RANGE_TOL for i in range(3)):
                out.append((min(hi[0], max(lo[0], q1)), min(hi[1], max(lo[1], q2)), min(hi[2], max(lo[2], q3))))
    return out


def _arm_closed_form(p: FloatArray, R06: FloatArray | None, q_ref: FloatArray) -> list[tuple[float, ...]]:
    """All in-range closed-form arm solutions (tuples of 6) for frame 6 at p (3,), R06 (3, 3) or None."""
    ref456 = (float(q_ref[3]), float(q_ref[4]), float(q_ref[5]))
    lo, hi = _ARM_LO_T, _ARM_HI_T
    sols: list[tuple[float, ...]] = []
    for q1, q2, q3 in _arm_position_branches(p):
        if R06 is None:
            sols.append((q1, q2, q3) + ref456)
            continue
        for w in _wrist_solutions(q1, q2 + q3, R06, ref456):
            if all(lo[i + 3] - _RANGE_TOL <= w[i] <= hi[i + 3] + _RANGE_TOL for i in range(3)):
                sols.append((q1, q2, q3) + tuple(min(hi[i + 3], max(lo[i + 3], w[i])) for i in range(3)))
    return sols


def arm_ik_analytic(target: ArrayLike, q_ref: ArrayLike | None = None) -> FloatArray:
    """Every closed-form arm solution within the joint ranges, nearest ``q_ref`` first.

    Args:
        target: frame 6 in frame 0, a position (3,) [m] or a pose T_0_6 (4, 4).
        q_ref: (6,) [rad], defaults to home's arm joints; sets the order of the solutions and, for a
            position target, the wrist joints 4-6 (which do not move frame 6's origin).

    Returns:
        (k, 6) array [rad], k = 0 (unreachable within the ranges) up to 8 (4 for a position target).
    """
    p_0_6, R_0_6 = _check_target(target)
    qr = Q_HOME[2:].copy() if q_ref is None else _as_vector(q_ref, 6, "q_ref", "arm joints [rad]")
    sols = np.array(_arm_closed_form(p_0_6, R_0_6, qr), dtype=np.float64).reshape(-1, 6)
    if len(sols):
        sols = sols[np.argsort(((sols - qr) ** 2).sum(axis=1), kind="stable")]
    return sols


# ----------------------------------------------------------------------------------------------
# Jacobian iterations (shared by the arm and the gantry)
# ----------------------------------------------------------------------------------------------
# "ee" below is the point a solver places: frame 6 in frame 0 for the arm, the tcp in the world for
# the gantry.
_ROW_SCALE = np.array([1.0, 1.0, 1.0, dls.ROT_WEIGHT, dls.ROT_WEIGHT, dls.ROT_WEIGHT])[:, None]  # (6, 1)


def _arm_pose_jac(q_arm: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Frame 6 in frame 0 at the arm's q (6,): position (3,), rotation (3, 3), Jacobian J_0_6 (6, 6)."""
    T_0_6 = forward.arm_fk(q_arm)
    return T_0_6[:3, 3], T_0_6[:3, :3], forward.arm_jacobian(q_arm)


def _gantry_pose_jac(q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The tcp in the world at q (8,): position (3,), rotation (3, 3), world Jacobian J_tcp (6, 8)."""
    T_world_tcp, J_tcp = forward.fk_and_jacobian(q)
    return T_world_tcp[:3, 3], T_world_tcp[:3, :3], J_tcp


def _task_rows(J_ee: FloatArray) -> FloatArray:
    """The Jacobian (6, n) in the task's units: its orientation rows scaled by ``dls.ROT_WEIGHT``."""
    return J_ee * _ROW_SCALE


def _task(
    p_ee: FloatArray, R_ee: FloatArray, J_ee: FloatArray, p_t: FloatArray, R_t: FloatArray | None
) -> tuple[FloatArray, FloatArray, float, float]:
    """Weighted task error e and Jacobian rows J_task for the current pose, plus (pos, rot) errors."""
    e_p = p_t - p_ee
    pos = float(np.linalg.norm(e_p))
    if R_t is None:
        return e_p, J_ee[:3], pos, 0.0
    w, rot = so3.log(R_t @ R_ee.T)
    return np.concatenate((e_p, dls.ROT_WEIGHT * w)), _task_rows(J_ee), pos, rot


def _solver_step(
    q: FloatArray, lo: FloatArray, hi: FloatArray, J_task: FloatArray, e: FloatArray, w_inv: FloatArray,
    dq0: FloatArray | None,
) -> FloatArray:  # fmt: skip
    """One solver step dq from q: the DLS law with Levenberg-Marquardt damping.

    Damping ``lambda^2 = SOLVER_DAMPING + |e|^2`` (large far away, small near the goal), |dq|_inf capped
    at ``SOLVER_MAX_DQ``; a joint that the step would carry past [lo, hi] is frozen and the step solved
    again (3 solves at most).
    """

    def past_a_limit(dq: FloatArray) -> NDArray[np.bool_]:
        q_new = q + dq
        return (q_new < lo) | (q_new > hi)

    damping = dls.SOLVER_DAMPING + float(e @ e)
    return dls.dls_step_within_limits(
        J_task, e, w_inv, damping, past_a_limit, dq0=dq0, solves=3, max_dq=dls.SOLVER_MAX_DQ
    )


def _dls_iterate(
    pose_jac: _PoseJacobian,
    q: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    p_t: FloatArray,
    R_t: FloatArray | None,
    *,
    tol_pos: float,
    tol_rot: float,
    max_iters: int,
    joint_weight_inv: FloatArray | None = None,
    q_posture: FloatArray | None = None,
    posture_gain: float = 0.0,
) -> tuple[FloatArray, int]:
    """Damped-least-squares iterations from q (clamped to [lo, hi]); returns (q, iterations).

    Each iteration is one :func:`_solver_step`, the new q clamped to [lo, hi]. With q_posture, the
    posture step ``posture_gain (q_posture - q)`` is added in the task's null space while the weighted
    error ``pos + ROT_WEIGHT rot`` is above 1e-4. Stops within half the tolerances, after 12 iterations
    without a 0.1 % gain on the best error, or after ``max_iters``; returns the best q seen.
    """
    q = np.clip(q, lo, hi)
    w_inv = np.ones(q.shape[0]) if joint_weight_inv is None else joint_weight_inv
    best_q, best_err = q.copy(), math.inf
    stall = 0
    it = 0
    for it in range(1, max_iters + 1):  # noqa: B007
        p_ee, R_ee, J_ee = pose_jac(q)
        e, J_task, pos, rot = _task(p_ee, R_ee, J_ee, p_t, R_t)
        err = pos + dls.ROT_WEIGHT * rot
        if pos <= 0.5 * tol_pos and rot <= 0.5 * tol_rot:
            return q, it - 1
        if err < best_err * (1.0 - 1e-3):
            best_q, best_err, stall = q.copy(), err, 0
        else:
            stall += 1
            if stall >= 12:
                break
        dq0 = posture_gain * (q_posture - q) if q_posture is not None and posture_gain > 0.0 and err > 1e-4 else None
        q = np.clip(q + _solver_step(q, lo, hi, J_task, e, w_inv, dq0), lo, hi)
    p_ee, R_ee, _ = pose_jac(q)
    pos, rot = _errors(p_ee, R_ee, p_t, R_t)
    if pos + dls.ROT_WEIGHT * rot < best_err:
        best_q = q
    return best_q, it


def _report_iterate(
    q: FloatArray,
    p_t: FloatArray,
    R_t: FloatArray | None,
    *,
    tol_pos: float,
    tol_rot: float,
    max_iters: int,
    path_steps: int,
) -> tuple[FloatArray, int]:
    """The report's method: q <- q + J^-1 dx (plain inverse) along a straight path, then Newton steps."""
    q = q.copy()
    T_0_6_start = forward.arm_fk(q)
    p_start = T_0_6_start[:3, 3].copy()
    w0 = None
    if R_t is not None:
        w0, _ = so3.log(R_t @ T_0_6_start[:3, :3].T)  # path in orientation: R(s) = exp(s [w0]) R0
    it = 0
    for k in range(1, path_steps + max_iters + 1):
        sfrac = min(1.0, k / max(path_steps, 1))
        p_k = p_start + sfrac * (p_t - p_start)
        R_k = None
        if R_t is not None:
            assert w0 is not None
            R_k = so3.exp(sfrac * w0) @ T_0_6_start[:3, :3] if sfrac < 1.0 else R_t
        p_0_6, R_0_6, J_0_6 = _arm_pose_jac(q)
        if sfrac >= 1.0:
            pos, rot = _errors(p_0_6, R_0_6, p_t, R_t)
            if pos <= 0.5 * tol_pos and rot <= 0.5 * tol_rot:
                return q, it
        dx = p_k - p_0_6
        try:
            if R_k is None:
                J_v123 = J_0_6[:3, :3]  # joints 4-6 do not move frame 6's origin: J_v = [J_v123 0]
                if np.linalg.cond(J_v123) > 1e12:
                    break
                q[:3] += np.linalg.solve(J_v123, dx)
            else:
                if np.linalg.cond(J_0_6) > 1e12:
                    break
                q += np.linalg.solve(J_0_6, np.concatenate((dx, so3.log(R_k @ R_0_6.T)[0])))
        except np.linalg.LinAlgError:
            break
        it += 1
        if not np.isfinite(q).all() or np.abs(q).max() > 1e6:
            break
    return q, it


def _wrap_revolute_full(q_arm: FloatArray) -> FloatArray:
    """Joints 1, 4, 6 (range +-pi) wrapped into [-pi, pi]; joints 2, 3, 5 left as they are."""
    out = q_arm.copy()
    for i in (0, 3, 5):
        out[i] = so3.wrap_angle(float(out[i]))
    return out


# ----------------------------------------------------------------------------------------------
# The arm
# ----------------------------------------------------------------------------------------------
def _checked_result(
    q: FloatArray,
    p_t: FloatArray,
    R_t: FloatArray | None,
    tol_pos: float,
    tol_rot: float,
    iterations: int,
    fk_fn: Any,
    lo: FloatArray,
    hi: FloatArray,
) -> IKResult:
    """The result, with ``converged`` decided by a final forward-kinematics check (never the solver's word)."""
    if not np.isfinite(q).all():
        return IKResult(q, False, math.inf, math.inf, iterations)
    T_reached = fk_fn(q)  # the final check, independent of the solver
    pos, rot = _errors(T_reached[:3, 3], T_reached[:3, :3], p_t, R_t)
    ok = pos <= tol_pos and rot <= tol_rot and _in_range(q, lo, hi)
    q = q.copy()
    q.setflags(write=False)
    return IKResult(q, bool(ok), pos, rot, int(iterations))


def _arm_result(
    q: FloatArray, p_t: FloatArray, R_t: FloatArray | None, tol_pos: float, tol_rot: float, iterations: int
) -> IKResult:
    return _checked_result(q, p_t, R_t, tol_pos, tol_rot, iterations, forward.arm_fk, _ARM_LO, _ARM_HI)


def arm_ik(
    target: ArrayLike,
    q0: ArrayLike,
    *,
    method: Literal["dls", "report"] = "dls",
    tol_pos: float = 1e-6,
    tol_rot: float = 1e-6,
    max_iters: int = 100,
    init: Literal["analytic", "q0"] = "analytic",
    path_steps: int = 20,
) -> IKResult:
    """Inverse kinematics of the 6-DOF arm: joint values that put frame 6 at ``target`` in frame 0.

    Args:
        target: position (3,) [m] of frame 6's origin (the wrist centre) in frame 0, or its pose
            T_0_6 (4, 4). For a position target the orientation is free.
        q0: (6,) [rad] start configuration (clipped to the ranges for ``method="dls"``).
        method: ``"dls"`` (damped least squares, joint ranges respected) or ``"report"`` (the
            report's plain-inverse Jacobian method along a straight path from ``fk(q0)``).
        tol_pos: position tolerance [m]. tol_rot: orientation tolerance [rad].
        max_iters: most Jacobian iterations (``"report"``: after the ``path_steps`` path points).
        init: ``"dls"`` only: ``"analytic"`` starts from the in-range closed-form solution nearest
            ``q0`` (falls back to ``q0`` when there is none); ``"q0"`` iterates from ``q0``.
        path_steps: ``"report"`` only: points of the straight path from the start to the target.

    Returns:
        IKResult with q (6,); ``converged`` says whether ``arm_fk(q)`` is really within tolerance
        and ``q`` within the joint ranges. Unreachable targets give the closest ``q`` found and
        ``converged=False``.
    """
    p_t, R_t = _check_target(target)
    qs = _as_vector(q0, 6, "q0", "arm joint values joint1..joint6 [rad]")
    tol_pos = _check_tol(tol_pos, "tol_pos")
    tol_rot = _check_tol(tol_rot, "tol_rot")
    max_iters = _check_int(max_iters, "max_iters")
    if method == "report":
        path_steps = _check_int(path_steps, "path_steps", 1)
        q, it = _report_iterate(
            qs, p_t, R_t, tol_pos=tol_pos, tol_rot=tol_rot, max_iters=max_iters, path_steps=path_steps
        )
        if np.isfinite(q).all():
            q = _wrap_revolute_full(q)
        return _arm_result(q, p_t, R_t, tol_pos, tol_rot, it)
    if method != "dls":
        raise GantryValueError(f"method must be 'dls' or 'report'; got {method!r}")
    if init not in ("analytic", "q0"):
        raise GantryValueError(f"init must be 'analytic' or 'q0'; got {init!r}")
    qs = np.clip(qs, _ARM_LO, _ARM_HI)
    q = qs
    if init == "analytic":
        sols = _arm_closed_form(p_t, R_t, qs)
        if sols:
            arr = np.array(sols)
            q = arr[int(np.argmin(((arr - qs) ** 2).sum(axis=1)))]
    q, it = _dls_iterate(
        _arm_pose_jac, q, _ARM_LO, _ARM_HI, p_t, R_t, tol_pos=tol_pos, tol_rot=tol_rot, max_iters=max_iters
    )
    return _arm_result(q, p_t, R_t, tol_pos, tol_rot, it)


def arm_ik_track(
    targets: ArrayLike,
    q0: ArrayLike,
    *,
    method: Literal["dls", "report"] = "dls",
    tol_pos: float = 1e-9,
    max_iters_per_point: int = 20,
) -> tuple[FloatArray, FloatArray, bool]:
    """Track a path of frame-6 positions (N, 3) [m] in frame 0 with the Jacobian IK, from q0 (6,).

    Each point starts from the previous point's solution and iterates ``q <- q + J^-1 (x_k - x(q))``
    (``"report"``, plain inverse of the 3x3 block of joints 1-3) or DLS steps (``"dls"``, joint
    ranges respected) until the error is at most ``tol_pos``: a closed-loop version of the report's
    ``q <- q + J^-1 dx``, so errors do not accumulate along the path. No closed form is used.

    Returns:
        (q (N, 6) [rad], position error of each point (N,) [m] recomputed with ``arm_fk``,
        all points within tolerance and all q within the joint ranges).
    """
    p_targets = np.array(targets, dtype=np.float64)
    if p_targets.ndim != 2 or p_targets.shape[1] != 3 or len(p_targets) == 0:
        raise GantryValueError(f"targets must have shape (N, 3) [m], N >= 1; got {p_targets.shape}")
    if not np.isfinite(p_targets).all():
        raise GantryValueError("targets must be finite; got NaN or inf")
    q = _as_vector(q0, 6, "q0", "arm joint values [rad]")
    tol_pos = _check_tol(tol_pos, "tol_pos")
    n_it = _check_int(max_iters_per_point, "max_iters_per_point", 1)
    if method not in ("dls", "report"):
        raise GantryValueError(f"method must be 'dls' or 'report'; got {method!r}")
    q_track = np.empty((len(p_targets), 6))
    for k, p_t in enumerate(p_targets):
        if method == "report":
            for _ in range(n_it):
                p_0_6, _, J_0_6 = _arm_pose_jac(q)
                dx = p_t - p_0_6
                if float(np.linalg.norm(dx)) <= 0.5 * tol_pos:
                    break
                q = q.copy()
                q[:3] += np.linalg.solve(J_0_6[:3, :3], dx)  # plain inverse (joints 4-6 do not move o6)
        else:
            q, _ = _dls_iterate(
                _arm_pose_jac, q, _ARM_LO, _ARM_HI, p_t, None, tol_pos=tol_pos, tol_rot=1.0, max_iters=n_it
            )
        q_track[k] = q
    err = np.linalg.norm(forward.arm_fk(q_track)[:, :3, 3] - p_targets, axis=1)
    ok = bool((err <= tol_pos).all() and (q_track >= _ARM_LO).all() and (q_track <= _ARM_HI).all())
    return q_track, err, ok


# ----------------------------------------------------------------------------------------------
# The whole gantry (8 DOF)
# ----------------------------------------------------------------------------------------------
_GRID_Q1 = np.linspace(-math.pi, math.pi, 16, endpoint=False)  # joint 1 candidates [rad]
_GRID_Q3 = np.linspace(-_HALF_PI, _HALF_PI, 13)  # joint 3 candidates [rad]
_GRID_S = np.linspace(-math.pi, math.pi, 25)  # forearm angle q2 + q3 candidates [rad]
# World-frame tilts tried, in this order, for position-only gantry targets: 45, 90, 135 deg about
# +-x and +-y, then 180 deg about x.
_TILTS = [
    so3.exp(np.array(axis) * ang)
    for ang in (math.pi / 4, math.pi / 2, 3 * math.pi / 4)
    for axis in ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0))
] + [so3.exp(np.array((math.pi, 0.0, 0.0)))]
_DENSE_Q3 = np.linspace(-_HALF_PI, _HALF_PI, 721)  # 0.25 deg
_DENSE_S = np.linspace(-math.pi, math.pi, 1441)  # 0.25 deg


def _pairs_for_height(h: float, q3s: FloatArray, ss: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(q2, q3) pairs (k,), (k,) within the ranges with a2 cos q2 + d4 cos(q2+q3) = h."""
    # family 1: q3 given -> R cos(q2 + beta) = h
    A = _A2 + _D4 * np.cos(q3s)
    B = _D4 * np.sin(q3s)
    c = h / np.hypot(A, B)
    ok1 = np.abs(c) <= 1.0
    ac = np.arccos(np.clip(c, -1.0, 1.0))
    beta = np.arctan2(B, A)
    q2_1 = np.concatenate((ac - beta, -ac - beta))
    q3_1 = np.concatenate((q3s, q3s))
    ok1 = np.concatenate((ok1, ok1))
    # family 2: s = q2 + q3 given -> a2 cos q2 = h - d4 cos s
    c2 = (h - _D4 * np.cos(ss)) / _A2
    ok2 = np.abs(c2) <= 1.0
    ac2 = np.arccos(np.clip(c2, -1.0, 1.0))
    q2_2 = np.concatenate((ac2, -ac2))
    q3_2 = np.concatenate((ss, ss)) - q2_2
    ok2 = np.concatenate((ok2, ok2))
    q2 = np.concatenate((q2_1, q2_2))
    q3 = np.concatenate((q3_1, q3_2))
    ok = np.concatenate((ok1, ok2))
    ok &= (np.abs(q2) <= _HALF_PI) & (np.abs(q3) <= _HALF_PI)
    return q2[ok], q3[ok]


class _GantryProblem:
    """A gantry target turned into frame-0 terms: wrist height, R06, z6 and the box of arm offsets."""

    def __init__(self, p_t: FloatArray, R_t: FloatArray) -> None:
        self.p_t, self.R_t = p_t, R_t
        self.p_wc = p_t - TOOL_LENGTH * R_t[:, 2]  # (3,) world wrist centre
        self.R06 = _FLIP[:, None] * R_t  # (3, 3) = R_world_armbase^T R_world_tcp
        self.z6 = self.R06[:, 2].copy()  # tool axis in frame 0
        self.z0 = ARM_BASE_HEIGHT - float(self.p_wc[2])  # wrist height in frame 0 (z0 down)
        self.h = self.z0 - _D1
        # frame-0 horizontal offset (x0, y0) of the wrist from frame 0: gantry = (pwx - x0, pwy + y0)
        self.x_lo = float(self.p_wc[0] - _Q_HI[0])
        self.x_hi = float(self.p_wc[0] - _Q_LO[0])
        self.y_lo = float(_Q_LO[1] - self.p_wc[1])
        self.y_hi = float(_Q_HI[1] - self.p_wc[1])

    def gantry_for(self, x0: float, y0: float) -> tuple[float, float]:
        return float(self.p_wc[0] - x0), float(self.p_wc[1] + y0)


class _Candidates(NamedTuple):
    """Shoulder/elbow candidates of the closed-form search: n1 values of joint 1 by k (q2, q3) pairs."""

    q1s: FloatArray  # (n1,) joint 1 [rad]
    q2: FloatArray  # (k,) joint 2 [rad]
    q3: FloatArray  # (k,) joint 3 [rad]
    x0: FloatArray  # (n1, k) [m] the wrist's horizontal offset in frame 0
    y0: FloatArray  # (n1, k) [m]
    ok_arm: NDArray[np.bool_]  # (n1, k) the wrist condition z3 . z6 >= 0 holds
    ok_box: NDArray[np.bool_]  # (n1, k) the gantry's travel covers the rest of the offset
    cost: FloatArray  # (n1, k) posture cost of joints 1-3


def _gantry_closed_form(
    prob: _GantryProblem, q0: FloatArray, qh: FloatArray, wp: float, dense: bool
) -> FloatArray | None:
    """Best closed-form 8-DOF solution (8,) or None (see the module docstring).

    ``dense=False``: joint 1 on a 22.5 deg grid plus 4 special values, joint 3 on a 15 deg grid and
    the forearm angle on a 15 deg grid (plus q0's and home's values). ``dense=True`` (used when that
    finds nothing): joint 3 and the forearm angle on 0.25 deg grids, joint 1 at its 4 special values
    (q0's, home's, and the two headings that make the forearm lean towards the tool axis).
    """
    cands = _shoulder_candidates(prob, q0, qh, wp, dense)
    if cands is None:
        return None
    best_c, best_q = _best_within_travel(prob, cands, q0, qh, wp)
    return _best_with_gantry_clamped(prob, cands, q0, qh, wp, best_c, best_q)


def _shoulder_candidates(
    prob: _GantryProblem, q0: FloatArray, qh: FloatArray, wp: float, dense: bool
) -> _Candidates | None:
    """Joint 1 on its grid by the (q2, q3) pairs that reach the wrist's height, checked and costed.

    None where no (q2, q3) pair reaches the height within the ranges.
    """
    z6 = prob.z6
    heading = math.atan2(float(z6[1]), float(z6[0]))
    q1s = np.array([q0[2], qh[2], heading, so3.wrap_angle(heading + math.pi)])
    q3s = np.array([q0[4], qh[4]])
    ss = np.array([q0[3] + q0[4], qh[3] + qh[4]])
    if dense:
        q3s = np.concatenate((q3s, _DENSE_Q3))
        ss = np.concatenate((ss, _DENSE_S))
    else:
        q1s = np.concatenate((q1s, _GRID_Q1))
        q3s = np.concatenate((q3s, _GRID_Q3))
        ss = np.concatenate((ss, _GRID_S))
    q2, q3 = _pairs_for_height(prob.h, q3s, ss)
    if q2.size == 0:
        return None
    s = q2 + q3
    px1 = _A2 * np.sin(q2) + _D4 * np.sin(s)  # (k,)
    c1 = np.cos(q1s)[:, None]  # (n1, 1)
    s1 = np.sin(q1s)[:, None]
    x0 = c1 * px1 - s1 * _DY  # (n1, k) wrist offset in frame 0
    y0 = s1 * px1 + c1 * _DY
    wrist = np.sin(s) * (c1 * z6[0] + s1 * z6[1]) + np.cos(s) * z6[2]  # = cos(q5), must be >= 0
    ok_arm = wrist >= 1e-9
    ok_box = (x0 >= prob.x_lo) & (x0 <= prob.x_hi) & (y0 >= prob.y_lo) & (y0 <= prob.y_hi)
    # posture cost, separable in joint 1 and joints 2-3: distance to q0 plus wp x distance to home
    cost = ((q1s - q0[2]) ** 2 + wp * (q1s - qh[2]) ** 2)[:, None] + (
        (q2 - q0[3]) ** 2 + (q3 - q0[4]) ** 2 + wp * ((q2 - qh[3]) ** 2 + (q3 - qh[4]) ** 2)
    )[None, :]  # (n1, k)
    return _Candidates(q1s, q2, q3, x0, y0, ok_arm, ok_box, cost)


def _best_within_travel(
    prob: _GantryProblem, cands: _Candidates, q0: FloatArray, qh: FloatArray, wp: float
) -> tuple[float, FloatArray | None]:
    """(cost, q (8,)) of the cheapest candidate within the gantry's travel, its wrist in closed form.

    Only candidates that the arm allows count; (inf, None) where there is none or its wrist is out of range.
    """
    valid = cands.ok_arm & cands.ok_box
    if not valid.any():
        return math.inf, None
    cost = cands.cost
    i, j = np.unravel_index(int(np.argmin(np.where(valid, cost, np.inf))), cost.shape)
    gx, gy = prob.gantry_for(float(cands.x0[i, j]), float(cands.y0[i, j]))
    q = _finish_wrist(prob, (float(cands.q1s[i]), float(cands.q2[j]), float(cands.q3[j])), gx, gy, q0)
    if q is None:
        return math.inf, None
    return float(cost[i, j]) + _wrist_cost(q, q0, qh, wp), q


def _best_with_gantry_clamped(
    prob: _GantryProblem, cands: _Candidates, q0: FloatArray, qh: FloatArray, wp: float,
    best_c: float, best_q: FloatArray | None,
) -> FloatArray | None:  # fmt: skip
    """``best_q``, or a cheaper answer found with the gantry clamped to its travel.

    The (at most 3) cheapest arm-feasible candidates cheaper than ``best_c`` that would push the gantry
    past its travel: the gantry is clamped to its range and the arm solved in closed form for the rest
    of the offset (the arm reaches out).
    """
    cost = cands.cost
    cheaper = cands.ok_arm & ~cands.ok_box & (cost < best_c)
    if not cheaper.any():
        return best_q
    flat = np.where(cheaper, cost, np.inf).ravel()
    for idx in np.argsort(flat)[:3]:
        if not math.isfinite(flat[idx]):
            break
        i, j = np.unravel_index(int(idx), cost.shape)
        gx = min(_Q_HI[0], max(_Q_LO[0], float(prob.p_wc[0] - cands.x0[i, j])))
        gy = min(_Q_HI[1], max(_Q_LO[1], float(prob.p_wc[1] + cands.y0[i, j])))
        p0 = np.array((prob.p_wc[0] - gx, gy - prob.p_wc[1], prob.z0))  # wrist in frame 0
        for sol in _arm_closed_form(p0, prob.R06, q0[2:]):
            q = np.array((gx, gy) + sol)
            c = float(
                (q[2] - q0[2]) ** 2
                + (q[3] - q0[3]) ** 2
                + (q[4] - q0[4]) ** 2
                + wp * ((q[2] - qh[2]) ** 2 + (q[3] - qh[3]) ** 2 + (q[4] - qh[4]) ** 2)
            ) + _wrist_cost(q, q0, qh, wp)
            if c < best_c:
                best_c, best_q = c, q
    return best_q


def _wrist_cost(q: FloatArray, q0: FloatArray, qh: FloatArray, wp: float) -> float:
    d0 = q[5:] - q0[5:]
    dh = q[5:] - qh[5:]
    return float(d0 @ d0 + wp * (dh @ dh))


def _finish_wrist(
    prob: _GantryProblem, q123: tuple[float, float, float], gx: float, gy: float, q0: FloatArray
) -> FloatArray | None:
    q1, q2, q3 = q123
    ref = (float(q0[5]), float(q0[6]), float(q0[7]))
    best, best_d = None, math.inf
    for w in _wrist_solutions(q1, q2 + q3, prob.R06, ref):
        if not all(_ARM_LO_T[i + 3] - _RANGE_TOL <= w[i] <= _ARM_HI_T[i + 3] + _RANGE_TOL for i in range(3)):
            continue
        d = sum((w[i] - ref[i]) ** 2 for i in range(3))
        if d < best_d:
            best, best_d = w, d
    if best is None:
        return None
    q = np.array((gx, gy, q1, q2, q3) + tuple(best))
    return np.clip(q, _Q_LO, _Q_HI)


@dataclass(frozen=True)
class _GantryRequest:
    """The checked arguments of one :func:`gantry_ik` call, and the two ways it turns a q into a result."""

    p_t: FloatArray  # (3,) [m] target position of the tcp in the world
    R_t: FloatArray | None  # (3, 3) target orientation of the tcp in the world; None: position only
    q0: FloatArray  # (8,) start / reference configuration, clipped to the ranges
    q_posture: FloatArray  # (8,) posture the arm is drawn to
    posture_weight: float  # >= 0
    tol_pos: float  # [m]
    tol_rot: float  # [rad]
    max_iters: int  # DLS iterations per attempt
    restarts: int  # random in-range restarts of the last fallback
    rng_seed: Any  # seed of those restarts (anything np.random.default_rng takes)

    def result(self, q: FloatArray, iterations: int) -> IKResult:
        """The IKResult of q (8,), ``converged`` decided by :func:`gantry_env.kinematics.fk`."""
        return _checked_result(q, self.p_t, self.R_t, self.tol_pos, self.tol_rot, iterations, forward.fk, _Q_LO, _Q_HI)

    def dls_from(self, q_start: FloatArray, iterations: int, **options: Any) -> IKResult:
        """The result of :func:`_dls_iterate` (8 DOF) from ``q_start``, its iterations added to ``iterations``.

        ``options``: ``joint_weight_inv``, ``q_posture``, ``posture_gain`` of :func:`_dls_iterate`.
        """
        q, it = _dls_iterate(
            _gantry_pose_jac, q_start, _Q_LO, _Q_HI, self.p_t, self.R_t,
            tol_pos=self.tol_pos, tol_rot=self.tol_rot, max_iters=self.max_iters, **options,
        )  # fmt: skip
        return self.result(q, iterations + it)


def _check_gantry_request(
    target: ArrayLike,
    q0: ArrayLike | None,
    q_posture: ArrayLike | None,
    posture_weight: float,
    tol_pos: float,
    tol_rot: float,
    max_iters: int,
    restarts: int,
    rng_seed: int,
    mode: str,
) -> _GantryRequest:
    """:func:`gantry_ik`'s arguments checked (GantryValueError on a bad one), q0 clipped to the ranges."""
    p_t, R_t = _check_target(target)
    what = "joint values girder_x, crab_y [m], joint1..joint6 [rad]"
    qs = np.clip(_as_vector(Q_HOME if q0 is None else q0, 8, "q0", what), _Q_LO, _Q_HI)
    qh = Q_HOME.copy() if q_posture is None else _as_vector(q_posture, 8, "q_posture", "joint values")
    tol_pos = _check_tol(tol_pos, "tol_pos")
    tol_rot = _check_tol(tol_rot, "tol_rot")
    max_iters = _check_int(max_iters, "max_iters")
    restarts = _check_int(restarts, "restarts")
    try:
        wp = float(posture_weight)
    except (TypeError, ValueError) as exc:
        raise GantryValueError(f"posture_weight must be a number >= 0; got {posture_weight!r}") from exc
    if not (math.isfinite(wp) and wp >= 0.0):
        raise GantryValueError(f"posture_weight must be a finite number >= 0; got {posture_weight!r}")
    if mode not in ("global", "local"):
        raise GantryValueError(f"mode must be 'global' or 'local'; got {mode!r}")
    return _GantryRequest(p_t, R_t, qs, qh, wp, tol_pos, tol_rot, max_iters, restarts, rng_seed)


def _gantry_closed_form_start(req: _GantryRequest) -> FloatArray | None:
    """The closed form's configuration (8,) for the request, or None where it finds none.

    A pose target: the coarse search, then the dense one. A position target: the orientation of
    ``fk(q0)``, else the first of :data:`_TILTS` applied to it that the (coarse) closed form reaches.
    """
    q0, qh, wp = req.q0, req.q_posture, req.posture_weight
    if req.R_t is not None:
        prob = _GantryProblem(req.p_t, req.R_t)
        q_cf = _gantry_closed_form(prob, q0, qh, wp, dense=False)
        return q_cf if q_cf is not None else _gantry_closed_form(prob, q0, qh, wp, dense=True)
    R_world_tcp0 = forward.fk(q0)[:3, :3]
    for R_try in [R_world_tcp0] + [R_tilt @ R_world_tcp0 for R_tilt in _TILTS]:
        q_cf = _gantry_closed_form(_GantryProblem(req.p_t, R_try), q0, qh, wp, dense=False)
        if q_cf is not None:
            return q_cf
    return None


def _gantry_from_closed_form(req: _GantryRequest, iterations: int) -> IKResult | None:
    """The closed form's answer, polished by DLS where it misses the tolerances; None if there is none.

    The polish weighs all joints alike and has no posture term (the closed form chose the posture).
    """
    q_cf = _gantry_closed_form_start(req)
    if q_cf is None:
        return None
    res = req.result(q_cf, iterations)
    if res.converged:
        return res
    return req.dls_from(q_cf, iterations)


def _gantry_fallbacks(req: _GantryRequest, iterations: int) -> IKResult:
    """DLS with the null-space posture term from q0, then from ``restarts`` seeded random in-range starts.

    Returns the first that converges, else the one with the least ``pos_error + ROT_WEIGHT rot_error``
    (``converged=False``) with the iterations of all attempts.
    """
    best: IKResult | None = None
    rng = np.random.default_rng(req.rng_seed)
    starts = [req.q0] + [rng.uniform(_Q_LO, _Q_HI) for _ in range(req.restarts)]
    for q_start in starts:
        res = req.dls_from(q_start, iterations, q_posture=req.q_posture, posture_gain=min(req.posture_weight, 1.0))
        iterations = res.iterations
        if res.converged:
            return res
        if best is None or _weighted_error(res) < _weighted_error(best):
            best = res
    assert best is not None
    return IKResult(best.q, False, best.pos_error, best.rot_error, iterations)


def _weighted_error(res: IKResult) -> float:
    """``pos_error + ROT_WEIGHT rot_error`` [m]: how the fallbacks rank their answers."""
    return res.pos_error + dls.ROT_WEIGHT * res.rot_error


def gantry_ik(
    target: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    tol_pos: float = 1e-6,
    tol_rot: float = 1e-6,
    max_iters: int = 100,
    posture_weight: float = 0.1,
    q_posture: ArrayLike | None = None,
    restarts: int = 4,
    rng_seed: int = 0,
    mode: Literal["global", "local"] = "global",
) -> IKResult:
    """Inverse kinematics of all 8 joints: joint values that put the ``tcp`` at ``target`` in the world.

    Args:
        target: world pose T_world_tcp (4, 4), or world position (3,) [m] of the tcp. For a
            position target the orientation of ``fk(q0)`` is kept when it can be, else the first of
            a few tilts of it (45-180 deg about world x or y) that the closed form can reach; the
            DLS fallbacks then work on the position alone.
        q0: (8,) start / reference configuration, defaults to home (:data:`Q_HOME`); clipped to the
            ranges. The arm stays as close to it as the target allows.
        tol_pos: [m], tol_rot: [rad] tolerances of the final check with :func:`kinematics.fk`.
        max_iters: most DLS iterations per attempt (polish, fallback, each restart).
        posture_weight: weight of the arm's distance to ``q_posture`` next to its distance to ``q0``
            in the choice of configuration (and gain of the null-space posture term of the fallback).
        q_posture: (8,) posture the arm is drawn to (its gantry entries are unused), default home.
        restarts: random in-range restarts (seeded by ``rng_seed``) if everything else failed.
        mode: ``"global"`` (default): the closed-form search first. ``"local"``: weighted DLS from
            ``q0`` first (gantry axes cheap, ``dls.SOLVER_LOCAL_JOINT_WEIGHT_INV``; no posture term), the
            global search only if that fails -- for tracking a path point by point (fewer jumps).

    Returns:
        IKResult with q (8,) within the joint ranges; ``converged`` only if ``fk(q)`` is really within
        the tolerances. The gantry axes take the long moves; see the module docstring for the method.
        ``iterations`` counts the DLS iterations of every attempt made.
    """
    req = _check_gantry_request(
        target, q0, q_posture, posture_weight, tol_pos, tol_rot, max_iters, restarts, rng_seed, mode
    )
    iterations = 0
    if mode == "local":
        res = req.dls_from(req.q0, iterations, joint_weight_inv=dls.SOLVER_LOCAL_JOINT_WEIGHT_INV)
        if res.converged:
            return res
        iterations = res.iterations
    res_cf = _gantry_from_closed_form(req, iterations)
    if res_cf is not None:
        if res_cf.converged:
            return res_cf
        iterations = res_cf.iterations
    return _gantry_fallbacks(req, iterations)


# ----------------------------------------------------------------------------------------------
# Differential IK: one step per control period, the law of the env's Cartesian ("ee") control
# ----------------------------------------------------------------------------------------------
_ARM = slice(2, 8)


def differential_ik_step(
    q: FloatArray,  # (8,) configuration the Jacobian was taken at
    T_world_tcp: FloatArray,  # (4, 4) pose of the tcp in the world at q
    J_tcp: FloatArray,  # (6, 8) world Jacobian of the tcp at q
    p_des: FloatArray,  # (3,) [m] desired tcp position
    R_des: FloatArray,  # (3, 3) desired tcp orientation
    q_posture: FloatArray,  # (8,) posture the arm is pulled towards in the null space
    q_low: FloatArray = Q_LOWER,  # type: ignore[assignment]
    q_high: FloatArray = Q_UPPER,  # type: ignore[assignment]
) -> FloatArray:
    """One step of weighted damped-least-squares IK with a null-space posture term: dq (8,).

    Solves ``J dq = [p_des - p; k_r * e_R]`` in the weighted least-squares sense (gantry axes cheap:
    ``min |dq - dq0|_W  s.t.  J dq = e``, damped), where ``dq0`` pulls the arm towards ``q_posture``,
    and re-solves once with an axis frozen (and without its posture step) where it sits at a joint
    limit and the step would push it further out. Allocation-light: it runs every control step of
    ``"ee"`` control.
    """
    # the task error [p_des - p; k_r * e_R] (6,), on Python floats (the same operations as numpy's)
    p0, p1, p2 = np.asarray(p_des, dtype=np.float64).tolist()
    t0, t1, t2 = T_world_tcp[:3, 3].tolist()
    r0, r1, r2 = rotation_error_components(T_world_tcp[:3, :3], R_des)
    k_r = dls.ROT_WEIGHT
    e = np.array([p0 - t0, p1 - t1, p2 - t2, r0 * k_r, r1 * k_r, r2 * k_r])
    dq0 = np.zeros(8)
    np.subtract(q_posture[_ARM], q[_ARM], out=dq0[_ARM])
    dq0[_ARM] *= dls.CONTROL_POSTURE_GAIN
    at_low = q <= q_low + 1e-9
    at_high = q >= q_high - 1e-9

    def pushed_further_out(dq: FloatArray) -> NDArray[np.bool_]:
        return (at_low & (dq < 0)) | (at_high & (dq > 0))

    at_limit = bool(at_low.any() or at_high.any())
    return dls.dls_step_within_limits(
        _task_rows(J_tcp), e, dls.CONTROL_JOINT_WEIGHT_INV, dls.CONTROL_DAMPING,
        pushed_further_out if at_limit else None, dq0=dq0, solves=2, posture_of_stopped=False,
    )  # fmt: skip
