"""Forward kinematics and Jacobians, closed-form and numerical IK, the per-step differential IK.

Rotation helpers (exp, log, rotation errors, elementary rotations, quaternions): :mod:`gantry_env.rotations`.
"""

from gantry_env.kinematics.forward import (
    T_world_armbase,
    arm_fk,
    arm_fk_all,
    arm_jacobian,
    dh_transforms,
    fk,
    fk_and_jacobian,
    jacobian,
    tcp_position,
)
from gantry_env.kinematics.ik import (
    Q_HOME,
    R_WORLD_TCP_DOWN,
    IKResult,
    arm_ik,
    arm_ik_analytic,
    arm_ik_track,
    differential_ik_step,
    gantry_ik,
)

__all__ = [
    "Q_HOME",
    "R_WORLD_TCP_DOWN",
    "IKResult",
    "T_world_armbase",
    "arm_fk",
    "arm_fk_all",
    "arm_ik",
    "arm_ik_analytic",
    "arm_ik_track",
    "arm_jacobian",
    "dh_transforms",
    "differential_ik_step",
    "fk",
    "fk_and_jacobian",
    "gantry_ik",
    "jacobian",
    "tcp_position",
]
