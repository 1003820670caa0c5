"""The weighted damped-least-squares (DLS) law of every Jacobian step, and its constants.

One law, used by the iterative solvers (:func:`gantry_env.kinematics.ik.arm_ik`, ``gantry_ik``: many
steps until the error is below tolerance) and by the per-step differential IK of the envs' Cartesian
control (:func:`gantry_env.kinematics.ik.differential_ik_step`: one step per control period):

    dq = W^-1 J^T (J W^-1 J^T + lambda^2 I)^-1 (e - J dq0) + dq0

``J`` (m, n) are the task rows of the Jacobian (m = 3 for a position, 6 for a pose, orientation rows
scaled by :data:`ROT_WEIGHT`), ``e`` (m,) the task error in the same units, ``W^-1`` (n,) the inverse
joint weights (a large entry makes a joint cheap, 0 freezes it), ``lambda^2`` the damping and ``dq0``
(n,) a posture step: the law is ``min |dq - dq0|_W`` subject to ``J dq ~ e``, so ``dq0`` acts only in
the null space of the task (``dq = J# e + (I - J# J) dq0``).

The parameters of each user are named here, once. They differ on purpose:

- the controller (``CONTROL_*``) takes one step per control period with a constant damping: its
  steps stay smooth near singularities, and its errors are small (the target moves a little each
  step). Its numbers set the envs' behaviour and every scripted-controller result: they stay as they are;
- the solvers (``SOLVER_*``) use Levenberg-Marquardt damping ``lambda^2 = SOLVER_DAMPING + |e|^2``
  (large far from the goal, tiny near it) so that they converge to 1e-9 .. 1e-6 in few iterations.
  The controller's numbers would make them converge less often and in more iterations: its constant
  damping slows the last steps, its 5:1 joint weights move the arm more than the solvers' 20:1
  (``benchmarks/ik_benchmark.py`` measures the solvers; docs/performance.md has the numbers).

Both users keep the joints within their ranges the same way, with :func:`dls_step_within_limits`: take
the step, freeze (inverse weight 0) the joints that a limit stops and take the step again without them.
Each user names which joints a limit stops (the controller: a joint at a limit that the step pushes
further out; the solvers: a joint that the step would carry past a limit).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

__all__ = [
    "CONTROL_DAMPING",
    "CONTROL_JOINT_WEIGHT_INV",
    "CONTROL_POSTURE_GAIN",
    "ROT_WEIGHT",
    "SOLVER_DAMPING",
    "SOLVER_LOCAL_JOINT_WEIGHT_INV",
    "SOLVER_MAX_DQ",
    "dls_step",
    "dls_step_within_limits",
]

# Both users: orientation rows of the task (Jacobian and error) are scaled by this, so that 1 rad of
# orientation error counts like 0.1 m of position error.
ROT_WEIGHT = 0.1  # [m/rad]

# The controller (differential_ik_step): the arm's joints cost 5x the gantry's (inverse weights 1 and
# 0.2), so horizontal motion goes to the gantry; constant damping; each step removes this share of the
# arm's distance to the posture (home), in the null space of the task.
CONTROL_JOINT_WEIGHT_INV = np.array([1.0, 1.0, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2])  # (8,) [-]
CONTROL_JOINT_WEIGHT_INV.setflags(write=False)
CONTROL_DAMPING = 1e-4  # lambda^2 [m^2] (task units)
CONTROL_POSTURE_GAIN = 0.1  # [-] per step

# The solvers (arm_ik, gantry_ik): base damping of the Levenberg-Marquardt rule, largest joint step of
# one iteration (|dq|_inf, the whole step is scaled down); all joints weigh 1, except in gantry_ik's
# mode="local", where the gantry axes are 20x cheaper so that they carry the long moves.
SOLVER_DAMPING = 1e-6  # lambda0^2 [m^2]; lambda^2 = SOLVER_DAMPING + |e|^2
SOLVER_MAX_DQ = 0.4  # [rad] or [m]
SOLVER_LOCAL_JOINT_WEIGHT_INV = np.array([20.0, 20.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])  # (8,) [-]
SOLVER_LOCAL_JOINT_WEIGHT_INV.setflags(write=False)


def dls_step(
    J: FloatArray,  # (m, n) task rows of the Jacobian, orientation rows scaled by ROT_WEIGHT
    e: FloatArray,  # (m,) task error [m] (orientation entries scaled by ROT_WEIGHT)
    w_inv: FloatArray,  # (n,) inverse joint weights [-]; 0 freezes a joint (it then moves by dq0 alone)
    damping: float,  # lambda^2 [m^2], > 0
    dq0: FloatArray | None = None,  # (n,) posture step [m, rad], projected into the task's null space
) -> FloatArray:
    """The weighted DLS step dq (n,) = W^-1 J^T (J W^-1 J^T + damping I)^-1 (e - J dq0) + dq0.

    Allocation-light (a few small temporaries, MuJoCo's Cholesky on the m x m system): the controller
    runs it every control step.
    """
    JW = J * w_inv  # (m, n) = J W^-1
    A = JW @ J.T  # (m, m), symmetric positive definite once damped
    A.flat[:: A.shape[0] + 1] += damping
    y = e - J @ dq0 if dq0 is not None else np.array(e, dtype=np.float64)  # (m,)
    mujoco.mju_cholFactor(A, 0.0)
    mujoco.mju_cholSolve(y, A, y.copy())
    dq = JW.T @ y  # (n,)
    if dq0 is not None:
        dq += dq0
    return dq


def dls_step_within_limits(
    J: FloatArray,  # (m, n) task rows of the Jacobian, as for dls_step
    e: FloatArray,  # (m,) task error, as for dls_step
    w_inv: FloatArray,  # (n,) inverse joint weights [-]
    damping: float,  # lambda^2 [m^2], > 0
    stopped: Callable[[FloatArray], BoolArray] | None,  # dq (n,) -> (n,) joints a limit stops; None: no limits
    *,
    dq0: FloatArray | None = None,  # (n,) posture step [m, rad]
    solves: int = 1,  # most solves of the law, >= 1 (the first one included)
    max_dq: float | None = None,  # [rad] or [m] largest |dq|_inf: a larger step is scaled down as a whole
    posture_of_stopped: bool = True,  # False: a stopped joint loses its posture step too (it stays put)
) -> FloatArray:
    """The DLS step dq (n,) of :func:`dls_step` with the joints a limit stops left out.

    Solves the law, scales the step down to ``max_dq`` if given, and asks ``stopped(dq)`` which joints
    a limit stops. Those still free are frozen (inverse weight 0; with ``posture_of_stopped=False``
    their posture step is dropped as well) and the law solved again, at most ``solves`` times in all.
    The last step is returned, even if ``stopped`` still names joints in it.
    """
    for solve in range(1, solves + 1):
        dq = dls_step(J, e, w_inv, damping, dq0)
        if max_dq is not None:
            _cap(dq, max_dq)
        if stopped is None or solve == solves:
            break
        newly = stopped(dq) & (w_inv > 0.0)
        if not newly.any():
            break
        w_inv = w_inv * ~newly
        if dq0 is not None and not posture_of_stopped:
            dq0 = np.where(newly, 0.0, dq0)
    return dq


def _cap(dq: FloatArray, max_dq: float) -> None:
    """Scale ``dq`` (in place) down so that its largest entry is ``max_dq`` in magnitude, if it is larger."""
    big = float(np.abs(dq).max())
    if big > max_dq:
        dq *= max_dq / big
