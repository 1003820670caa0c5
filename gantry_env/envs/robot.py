"""The robot: action spaces, its part of the observation, and the mapping from an action to the servos' targets.

Control types (the table :data:`ACTION_SIZES`, by robot version):

- ``"ee"``: a Cartesian displacement of the ``tcp`` (x, y, z in the world, up to ``MAX_EE_STEP`` =
  40 mm per 40 ms step), in v1 also a turn of the gripper about the vertical (up to ``MAX_YAW_STEP``
  per step), and the gripper. The displacement moves the tcp of the *reference* configuration (the
  servos' targets); one step of whole-gantry differential IK
  (:func:`gantry_env.kinematics.differential_ik_step`: weighted damped least squares on the 6-D
  error, the gripper kept pointing down (v0: at its home yaw; v1: at the commanded yaw), the gantry
  axes preferred for horizontal motion and a null-space posture term pulling the arm towards
  ``home``) turns it into the 8 joint targets, so gantry and arm move together.
- ``"ee_pose"`` (v1): the displacement and a rotation-vector change of the tcp orientation (world
  frame, up to ``MAX_ROT_STEP`` per step), for approaches from any direction.
- ``"joints"``: displacements of the 8 joint targets, up to each axis's velocity limit times the
  control period, and the gripper.

The gripper number (always last), v0 and v1: absolute, -1 closes (fingers' target 0 mm), +1 opens
(40 mm per finger); its target moves at most ``GRIPPER_VELOCITY_LIMIT`` x 40 ms per step. v2: a
two-state gripper, as pneumatic ones are: a positive number opens it fully, any other closes it, and
its target moves at ``GRIPPER_VELOCITY_LIMIT_V2`` (10 mm per step): any action holds it open or
closed, so a policy (or random actions) that keeps the sign of one number keeps the gripper open,
where v1's absolute number left it half closed, narrower than the box, for every action near 0. Every target is
clipped to the joint ranges and rate-limited at ``VELOCITY_LIMIT`` (MuJoCo has no velocity limit of
its own: the command interface is where the limit lives).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from gantry_env.envs.observation import ObsField, ObsLayout
from gantry_env.envs.sim import GantrySim
from gantry_env.errors import GantryValueError
from gantry_env.kinematics.forward import fk_and_jacobian
from gantry_env.kinematics.ik import Q_HOME, R_WORLD_TCP_DOWN, differential_ik_step
from gantry_env.model import constants as C
from gantry_env.rotations import exp as so3_exp
from gantry_env.rotations import rot_z

FloatArray = NDArray[np.float64]

#: robot version -> control type -> action size: the one table of control types and action sizes
ACTION_SIZES: dict[int, dict[str, int]] = {
    0: {"ee": 4, "joints": 9},
    1: {"ee": 5, "ee_pose": 7, "joints": 9},
    2: {"ee": 5, "ee_pose": 7, "joints": 9},  # v2: v1 with the two-state gripper
}
ROBOT_VERSIONS: tuple[int, ...] = tuple(ACTION_SIZES)

HOLD_NORMAL = 0.2  # a contact normal component beyond this blocks a gantry axis's motion against it (v1)
MAX_YAW_STEP = 0.1  # [rad] largest turn of the gripper about the vertical per control step (v1 "ee")
MAX_ROT_STEP = 0.1  # [rad] largest rotation-vector change of the tcp per control step ("ee_pose")


def check_version(version: int) -> int:
    """``version`` if the robot has it, else a GantryValueError listing the versions."""
    if isinstance(version, bool) or not isinstance(version, int | np.integer) or int(version) not in ACTION_SIZES:
        raise GantryValueError(f"version must be one of {ROBOT_VERSIONS}; got {version!r}")
    return int(version)


#: the control type an env, a robot and a scripted policy take when none is given (a task that cannot be
#: solved with it registers its own first one: ``Task.control_types``)
DEFAULT_CONTROL_TYPE = "ee"


def checked_actions(actions: Any, shape: tuple[int, ...] | None, control_type: str) -> FloatArray:
    """``actions`` as float64, checked: one action of ``shape`` (n,), or a batch (num_envs, n) of them
    (the vector env's), every number finite; else a GantryValueError saying what is wrong (the caller
    changes nothing)."""
    a = np.asarray(actions, dtype=np.float64)
    batch = shape is not None and len(shape) == 2
    if a.shape != shape:
        what = "actions must have shape {} (num_envs, action size)" if batch else "action must have shape {}"
        raise GantryValueError(f"{what.format(shape)} for control_type={control_type!r}; got shape {a.shape}")
    if not np.isfinite(a).all():
        if batch:
            bad = sorted({int(i) for i in np.argwhere(~np.isfinite(a))[:, 0]})
            raise GantryValueError(f"actions must be finite; NaN or inf in the actions of world(s) {bad}")
        raise GantryValueError(f"action must be finite; got NaN or inf in {a.tolist()}")
    return a


def control_types(version: int = 0) -> tuple[str, ...]:
    """The control types of robot ``version``, in order."""
    return tuple(ACTION_SIZES[check_version(version)])


def check_control_type(control_type: str, version: int = 0) -> str:
    """``control_type`` if robot ``version`` has it, else a GantryValueError listing the valid ones."""
    valid = control_types(version)
    if not isinstance(control_type, str) or control_type not in valid:
        raise GantryValueError(f"control_type must be one of {valid} (version {version}); got {control_type!r}")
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
        ObsField(
            "tcp_pos", 3, -WORLD_BOUND, WORLD_BOUND, "m", "tcp position (forward kinematics: v0 analytic, v1 MuJoCo's)"
        ),
        ObsField("tcp_vel", 3, -MAX_TCP_SPEED, MAX_TCP_SPEED, "m/s", "tcp velocity (Jacobian × q̇)"),
        ObsField("gripper_opening", 1, -0.01, 2 * C.FINGER_RANGE[1] + 0.01, "m", "distance between the pads"),
        ObsField("q_ref", 8, C.Q_LOWER, C.Q_UPPER, "m, rad", "servo targets of the 8 axes (what the actions move)"),
        ObsField("gripper_ref", 1, C.FINGER_RANGE[0], C.FINGER_RANGE[1], "m", "gripper servo target"),
    ]
)

#: v1 adds the tcp orientation, continuous: the first two columns of R_world_tcp (the third is their
#: cross product)
ROBOT_OBS_V1 = ROBOT_OBS + ObsLayout(
    [ObsField("tcp_rot", 6, -1.0, 1.0, "", "tcp orientation: columns x and y of R_world_tcp")]
)
_ROBOT_OBS_BY_VERSION = {0: ROBOT_OBS, 1: ROBOT_OBS_V1, 2: ROBOT_OBS_V1}


def robot_obs(version: int = 0) -> ObsLayout:
    """The robot's part of the observation of robot ``version``."""
    return _ROBOT_OBS_BY_VERSION[check_version(version)]


def gripper_yaw(R_world_tcp: FloatArray) -> float:
    """Turn [rad] of the gripper about the vertical from its home orientation: R = Rz(yaw) R_down when it
    points down (for a tilted gripper, the turn of its x axis projected on the floor)."""
    # R_down maps tcp x to -world x: yaw = angle of -x_tcp in the floor plane
    return math.atan2(-float(R_world_tcp[1, 0]), -float(R_world_tcp[0, 0]))


def tcp_rotation(layout: ObsLayout, obs: FloatArray) -> FloatArray:
    """(3, 3) R_world_tcp from an observation vector: its ``tcp_rot`` field (v1), else pointing down at
    the home yaw (v0, where ``ee`` control keeps it there)."""
    if "tcp_rot" not in layout:
        return R_WORLD_TCP_DOWN
    x0, x1, x2, y0, y1, y2 = (float(v) for v in layout.get(obs, "tcp_rot"))  # columns x and y
    return np.array(  # (3, 3) the third column z = x cross y (written out: np.cross costs ~15 us)
        [[x0, y0, x1 * y2 - x2 * y1], [x1, y1, x2 * y0 - x0 * y2], [x2, y2, x0 * y1 - x1 * y0]]
    )


def tcp_rotations(layout: ObsLayout, obs: FloatArray) -> FloatArray:
    """(..., 3, 3) R_world_tcp of a batch of observation vectors (..., size) of a v1 ``layout``: its
    ``tcp_rot`` field (columns x and y) and z = x cross y; :func:`tcp_rotation` of each row."""
    rot = layout.get(obs, "tcp_rot")
    x, y = rot[..., :3], rot[..., 3:6]
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def down_at_yaw(yaw: float) -> FloatArray:
    """(3, 3) R_world_tcp of the gripper pointing down, turned by ``yaw`` [rad] about the vertical."""
    return rot_z(yaw) @ R_WORLD_TCP_DOWN


TARGET_MARGIN = np.array([0.005, 0.005, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03])  # (8,) [m, m, rad x 6]
MAX_LEAD_STEPS = 3.0  # targets stay within 3 control steps at full speed of the measured joints
Q_REF_LOWER = np.asarray(C.Q_LOWER) + TARGET_MARGIN  # (8,) range of the servo targets
Q_REF_UPPER = np.asarray(C.Q_UPPER) - TARGET_MARGIN  # (8,)


class GantryRobot:
    """Action space and action -> servo targets for one :class:`GantrySim`."""

    def __init__(self, sim: GantrySim, control_type: str = DEFAULT_CONTROL_TYPE, version: int = 0) -> None:
        self.sim = sim
        self.version = check_version(version)
        self.control_type = check_control_type(control_type, version)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(ACTION_SIZES[version][control_type],), dtype=np.float32)
        self.obs = robot_obs(version)
        self.q_home = Q_HOME  # (8,) posture of the differential IK's null-space term
        self.R_down = R_WORLD_TCP_DOWN  # (3, 3) gripper pointing down: the home orientation
        self.dq_max = C.VELOCITY_LIMIT * C.CONTROL_DT  # (8,) [m, rad] per control step
        self.max_lead = MAX_LEAD_STEPS * self.dq_max  # (8,) largest target - position
        # Targets stay TARGET_MARGIN inside the joint ranges: a servo braking from full speed at a
        # range end overshoots its target by up to ~0.015 rad (random-action fuzz), and the joint
        # itself must stay inside its range.
        self.q_low = Q_REF_LOWER
        self.q_high = Q_REF_UPPER
        self.binary_gripper = self.version >= 2
        speed = C.GRIPPER_VELOCITY_LIMIT_V2 if self.binary_gripper else C.GRIPPER_VELOCITY_LIMIT
        self.finger_step = speed * C.CONTROL_DT  # [m] per control step
        self.finger_low, self.finger_high = C.FINGER_RANGE
        self.ws_low = np.asarray(C.TCP_WORKSPACE_LOW)
        self.ws_high = np.asarray(C.TCP_WORKSPACE_HIGH)
        # T_world_tcp (4, 4) and its Jacobian (6, 8) at a configuration (8,): v0 the analytic kinematics
        # (as released), v1 MuJoCo's own of the same model (equal to ~1e-15, a third of the cost)
        self.kinematics: Callable[[FloatArray], tuple[FloatArray, FloatArray]] = (
            fk_and_jacobian if self.version == 0 else sim.tcp_pose_and_jacobian
        )
        self._p_des = np.empty(3)
        self._held = np.zeros((2, 2), dtype=bool)  # v1 hold rule: [girder_x, crab_y] x [+, -] blocked
        fields = ("q", "qd", "tcp_pos", "tcp_vel", "gripper_opening", "q_ref", "gripper_ref", "tcp_rot")
        self._obs_slices = [self.obs[f] if f in self.obs else None for f in fields]  # observe's slices, in order

    def reset(self) -> None:
        """Robot to the ``home`` keyframe (qpos, qvel and ctrl)."""
        self.sim.reset_home()
        self._held[:] = False

    def apply_action(self, action: FloatArray) -> None:
        """Set the servos' targets from a finite action already clipped to [-1, 1]."""
        sim = self.sim
        q_ref = sim.q_ref.copy()  # (8,)
        if self.control_type != "joints":
            T_ref, J_ref = self.kinematics(q_ref)
            p_des = self._p_des
            np.multiply(action[:3], C.MAX_EE_STEP, out=p_des)
            p_des += T_ref[:3, 3]
            np.minimum(np.maximum(p_des, self.ws_low, out=p_des), self.ws_high, out=p_des)
            R_des = self._orientation_target(action, T_ref[:3, :3])
            dq = differential_ik_step(q_ref, T_ref, J_ref, p_des, R_des, self.q_home, self.q_low, self.q_high)
            if self.version >= 1:
                # One more step from where the first one lands: the damped step realises ~92 % of a
                # rotation command (its rotation rows weigh 0.1 m/rad), the second brings it to ~99 %.
                q1 = q_ref + dq
                T1, J1 = self.kinematics(q1)
                dq += differential_ik_step(q1, T1, J1, p_des, R_des, self.q_home, self.q_low, self.q_high)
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
        if self.version >= 1:
            self._hold_blocked_axes(q_new, q_new - q_ref)
        sim.set_q_ref(q_new)
        f_target = self.gripper_target(float(action[-1]))
        f_ref = sim.gripper_ref
        f_ref += min(max(f_target - f_ref, -self.finger_step), self.finger_step)
        sim.set_gripper_ref(f_ref)

    def gripper_target(self, command: float) -> float:
        """The fingers' target [m] of a gripper number in [-1, 1]: v0/v1 proportional, v2 open if positive."""
        if self.binary_gripper:
            return self.finger_high if command > 0.0 else self.finger_low
        return self.finger_low + 0.5 * (command + 1.0) * (self.finger_high - self.finger_low)

    def hold_action(self) -> FloatArray:
        """The action that keeps every servo target where it is: no displacement, and the gripper number
        of the gripper's current target (the inverse of :meth:`apply_action`'s gripper mapping; v2: the
        nearer end of the fingers' travel, which a two-state gripper goes on moving to)."""
        hold = np.zeros(self.action_space.shape)
        u = 2.0 * (self.sim.gripper_ref - self.finger_low) / (self.finger_high - self.finger_low) - 1.0
        hold[-1] = (1.0 if u > 0.0 else -1.0) if self.binary_gripper else u
        return hold

    def _hold_blocked_axes(self, q_new: FloatArray, dq: FloatArray) -> None:
        """v1: a gantry axis whose arm touches the frame (or a fixed obstacle) holds where it is.

        Like a real drive's protective stop: the model alone lets the 2 kN girder drive sweep the arm
        aside (its servos give way), so the command interface stops the axis instead. A contact whose
        normal (from the static body to the robot) has a component against +x blocks the girder's +x
        motion, and so on for -x and the crab's +-y; a blocked axis's target is its measured position
        (the servo brakes, it never pushes), latched until a command moves the axis the other way or
        the episode resets. The arm joints and motion away from the contact are free.
        """
        held = self._held  # (2, 2) [axis girder_x / crab_y, direction + / -]
        n = self.sim.static_contact_normals()  # (k, 3)
        if len(n):
            held[:, 0] |= (n[:, :2] < -HOLD_NORMAL).any(axis=0)
            held[:, 1] |= (n[:, :2] > HOLD_NORMAL).any(axis=0)
        if not held.any():
            return
        held[:, 0] &= ~(dq[:2] < 0.0)  # commanded back: released
        held[:, 1] &= ~(dq[:2] > 0.0)
        q = self.sim.q
        for k in range(2):
            if (held[k, 0] and q_new[k] > q[k]) or (held[k, 1] and q_new[k] < q[k]):
                q_new[k] = q[k]

    def _orientation_target(self, action: FloatArray, R_ref: FloatArray) -> FloatArray:
        """(3, 3) desired tcp orientation of a Cartesian action, from the reference orientation R_ref."""
        if self.version == 0:
            return self.R_down  # v0: pointing down at the home yaw
        if self.control_type == "ee":  # pointing down, turned by the commanded yaw step
            return down_at_yaw(gripper_yaw(R_ref) + float(action[3]) * MAX_YAW_STEP)
        return so3_exp(np.asarray(action[3:6]) * MAX_ROT_STEP) @ R_ref  # "ee_pose": world-frame rotation

    def measured_kinematics(self) -> tuple[FloatArray, FloatArray]:
        """(T_world_tcp (4, 4), J (6, 8)) at the measured joint positions."""
        if self.version == 0:
            return fk_and_jacobian(self.sim.q)
        return self.sim.tcp_pose_and_jacobian()  # the data's own state, brought up to date

    def observe(self, obs: FloatArray, q: FloatArray, qd: FloatArray, T: FloatArray, J: FloatArray) -> None:
        """Write the robot's fields into the observation vector (q, qd measured; T, J = measured_kinematics())."""
        s = self._obs_slices
        obs[s[0]] = q
        obs[s[1]] = qd
        obs[s[2]] = T[:3, 3]
        np.matmul(J[:3], qd, out=obs[s[3]])  # tcp velocity
        obs[s[4]] = self.gripper_opening()
        sim = self.sim
        obs[s[5]] = sim.q_ref
        obs[s[6]] = sim.gripper_ref
        if self.version >= 1:
            rot = obs[s[7]]  # (6,) view: column x, then column y; MuJoCo's xmat may round past +-1
            np.clip(T[:3, :2].T.ravel(), -1.0, 1.0, out=rot)

    def gripper_opening(self) -> float:
        """Distance between the fingertip pads [m]."""
        f = self.sim.finger_q
        return float(f[0] + f[1])
