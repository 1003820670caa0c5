"""The robot: action spaces and the mapping from an action to the servos' targets.

Two control types:

- ``"ee"`` (4 numbers in [-1, 1]): a Cartesian displacement of the ``tcp`` (x, y, z in the world,
  up to ``MAX_EE_STEP`` = 40 mm per 40 ms step) and the gripper. The displacement moves the tcp of
  the *reference* configuration (the servos' targets); one step of whole-gantry differential IK
  (:func:`gantry_env.ik.differential_ik_step`: weighted damped least squares on the 6-D error, the
  gripper kept pointing down, the gantry axes preferred for horizontal motion and a null-space
  posture term pulling the arm towards ``home``) turns it into the 8 joint targets, so gantry and arm
  move together.
- ``"joints"`` (9 numbers): displacements of the 8 joint targets, up to each axis's velocity limit
  times the control period, and the gripper.

The gripper number is absolute: -1 closes (fingers' target 0 mm), +1 opens (40 mm per finger); its
target moves at most ``GRIPPER_VELOCITY_LIMIT`` x 40 ms per step. Every target is clipped to the
joint ranges and rate-limited at ``VELOCITY_LIMIT`` (MuJoCo has no velocity limit of its own: the
command interface is where the limit lives).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from gantry_env.envs.observation import ObsField, ObsLayout
from gantry_env.envs.sim import GantrySim
from gantry_env.errors import GantryValueError
from gantry_env.kinematics.forward import fk_and_jacobian
from gantry_env.kinematics.ik import Q_HOME, R_WORLD_TCP_DOWN, differential_ik_step
from gantry_env.model import constants as C

FloatArray = NDArray[np.float64]

#: control type -> action size: the one list of control types
ACTION_SIZES: dict[str, int] = {"ee": 4, "joints": 9}
CONTROL_TYPES: tuple[str, ...] = tuple(ACTION_SIZES)


def check_control_type(control_type: str) -> str:
    """``control_type`` if it is one of :data:`CONTROL_TYPES`, else a GantryValueError listing them."""
    if not isinstance(control_type, str) or control_type not in ACTION_SIZES:
        raise GantryValueError(f"control_type must be one of {CONTROL_TYPES}; got {control_type!r}")
    return control_type


# Finite bounds of the observation (physically generous: nothing in a sane simulation reaches them).
WORLD_BOUND = 5.0  # [m] positions
MAX_JOINT_SPEED = 50.0  # [m/s, rad/s]
MAX_TCP_SPEED = 20.0  # [m/s]
_Q_SLACK = np.array([0.05, 0.05] + [0.2] * 6)  # (8,) past the joint ranges (soft limits)

#: The robot's part of every observation. The servo targets are part of the state (the actions move
#: them), so observing them keeps the observation Markov.
ROBOT_OBS = ObsLayout(
    [
        ObsField(
            "q",
            8,
            np.asarray(C.Q_LOWER) - _Q_SLACK,
            np.asarray(C.Q_UPPER) + _Q_SLACK,
            "m, rad",
            "joint positions `girder_x`, `crab_y`, `joint1`…`joint6`",
        ),
        ObsField("qd", 8, -MAX_JOINT_SPEED, MAX_JOINT_SPEED, "m/s, rad/s", "joint velocities"),
        ObsField("tcp_pos", 3, -WORLD_BOUND, WORLD_BOUND, "m", "tcp position (analytic FK)"),
        ObsField("tcp_vel", 3, -MAX_TCP_SPEED, MAX_TCP_SPEED, "m/s", "tcp velocity (analytic Jacobian × q̇)"),
        ObsField("gripper_opening", 1, -0.01, 2 * C.FINGER_RANGE[1] + 0.01, "m", "distance between the pads"),
        ObsField("q_ref", 8, C.Q_LOWER, C.Q_UPPER, "m, rad", "servo targets of the 8 axes (what the actions move)"),
        ObsField("gripper_ref", 1, C.FINGER_RANGE[0], C.FINGER_RANGE[1], "m", "gripper servo target"),
    ]
)

TARGET_MARGIN = np.array([0.005, 0.005, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03])  # (8,) [m, m, rad x 6]
MAX_LEAD_STEPS = 3.0  # targets stay within 3 control steps at full speed of the measured joints
Q_REF_LOWER = np.asarray(C.Q_LOWER) + TARGET_MARGIN  # (8,) range of the servo targets
Q_REF_UPPER = np.asarray(C.Q_UPPER) - TARGET_MARGIN  # (8,)


class GantryRobot:
    """Action space and action -> servo targets for one :class:`GantrySim`."""

    def __init__(self, sim: GantrySim, control_type: str = "ee") -> None:
        self.sim = sim
        self.control_type = check_control_type(control_type)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(ACTION_SIZES[control_type],), dtype=np.float32)
        self.q_home = Q_HOME  # (8,) posture of the differential IK's null-space term
        self.R_down = R_WORLD_TCP_DOWN  # (3, 3) gripper pointing down: the home orientation
        self.dq_max = C.VELOCITY_LIMIT * C.CONTROL_DT  # (8,) [m, rad] per control step
        self.max_lead = MAX_LEAD_STEPS * self.dq_max  # (8,) largest target - position
        # Targets stay TARGET_MARGIN inside the joint ranges: a servo braking from full speed at a
        # range end overshoots its target by up to ~0.015 rad (random-action fuzz), and the joint
        # itself must stay inside its range.
        self.q_low = Q_REF_LOWER
        self.q_high = Q_REF_UPPER
        self.finger_step = C.GRIPPER_VELOCITY_LIMIT * C.CONTROL_DT  # [m] per control step
        self.finger_low, self.finger_high = C.FINGER_RANGE
        self.ws_low = np.asarray(C.TCP_WORKSPACE_LOW)
        self.ws_high = np.asarray(C.TCP_WORKSPACE_HIGH)
        self._p_des = np.empty(3)

    def reset(self) -> None:
        """Robot to the ``home`` keyframe (qpos, qvel and ctrl)."""
        self.sim.reset_home()

    def apply_action(self, action: FloatArray) -> None:
        """Set the servos' targets from a finite action already clipped to [-1, 1]."""
        sim = self.sim
        q_ref = sim.q_ref.copy()  # (8,)
        if self.control_type == "ee":
            T_ref, J_ref = fk_and_jacobian(q_ref)
            p_des = self._p_des
            np.multiply(action[:3], C.MAX_EE_STEP, out=p_des)
            p_des += T_ref[:3, 3]
            np.minimum(np.maximum(p_des, self.ws_low, out=p_des), self.ws_high, out=p_des)
            dq = differential_ik_step(q_ref, T_ref, J_ref, p_des, self.R_down, self.q_home, self.q_low, self.q_high)
        else:
            dq = action[:8] * self.dq_max
        # rate limit (keeping the direction of the step), then the joint ranges
        scale = float((np.abs(dq) / self.dq_max).max())
        if scale > 1.0:
            dq /= scale
        q_new = q_ref + dq
        # anti-windup: a blocked axis does not let its target run away (then snap free)
        q = sim.q
        np.minimum(np.maximum(q_new, q - self.max_lead, out=q_new), q + self.max_lead, out=q_new)
        np.minimum(np.maximum(q_new, self.q_low, out=q_new), self.q_high, out=q_new)
        sim.set_q_ref(q_new)
        f_target = self.finger_low + 0.5 * (float(action[-1]) + 1.0) * (self.finger_high - self.finger_low)
        f_ref = sim.gripper_ref
        f_ref += min(max(f_target - f_ref, -self.finger_step), self.finger_step)
        sim.set_gripper_ref(f_ref)

    def gripper_opening(self) -> float:
        """Distance between the fingertip pads [m]."""
        f = self.sim.finger_q
        return float(f[0] + f[1])
