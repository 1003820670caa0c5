"""The one place for the gantry's numbers and names.

Units: metres [m], radians [rad], kilograms [kg], seconds [s], newtons [N], newton-metres [N m].
Source: the ENPM662 "Gantry Robot" project report (7:1 scale model), its numbers restated in ``docs/robot.md``.
The MJCF in ``assets/`` is written from these numbers; ``tests/test_model.py`` proves the two agree
(body placement, joint ranges, masses, actuator limits), and ``tests/test_kinematics.py`` proves the
analytic kinematics equal MuJoCo's at random configurations.
"""

from __future__ import annotations

import numpy as np

# --------------------------------------------------------------------------------------------
# Names (joints, actuators, sites, bodies, files). Code looks elements up by these, never by index.
# --------------------------------------------------------------------------------------------
GANTRY_JOINTS: tuple[str, ...] = ("girder_x", "crab_y")
ARM_JOINTS: tuple[str, ...] = ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6")
JOINTS: tuple[str, ...] = GANTRY_JOINTS + ARM_JOINTS  # the 8 DOF, in the order of q
FINGER_JOINTS: tuple[str, ...] = ("finger_left", "finger_right")
ACTUATORS: tuple[str, ...] = JOINTS  # position actuators named after their joints
GRIPPER_ACTUATOR = "gripper"

SITE_ARM_BASE = "arm_base"  # DH frame 0
SITE_WRIST = "wrist"  # DH frame 6 (the wrist centre)
SITE_TCP = "tcp"  # gripper centre point between the fingertips
SITE_TARGET = "target"  # goal marker (visual only)

BODY_GIRDER = "girder"
BODY_CRAB = "crab"
BODY_OBJECT = "object"  # the box of pick-and-place (added to the scene by its task)
GEOM_OBJECT = "object"
SITE_OBJECT = "object"
PAD_GEOMS: tuple[str, ...] = ("finger_left_pad", "finger_right_pad")  # the fingertip pads
JOINT_OBJECT = "object_free"
KEYFRAME_HOME = "home"
CAMERA_OVERVIEW = "overview"  # fixed, the whole gantry
CAMERA_FOLLOW = "follow"  # rides on the crab and looks at the gripper: the default of evaluation videos
FOLLOW_CAMERA_OFFSET = (0.55, -0.55, 0.45)  # [m] from the crab frame (world-aligned, z from the floor)
GRIPPER_BODY = "gripper"

ASSETS_DIR_NAME = "assets"
GANTRY_XML = "gantry.xml"  # the robot alone
SCENE_XML = "scene.xml"  # robot + floor, lights, cameras, goal marker
GANTRY_V1_XML = "gantry_v1.xml"  # the robot with collisions like the real machine (v1 envs)
SCENE_V1_XML = "scene_v1.xml"  # scene.xml with gantry_v1.xml

# --------------------------------------------------------------------------------------------
# The frame (static structure), report table: height 642.86 mm, runway 2142.86 mm, girder 1430 mm.
# World origin: on the floor, at the centre of the frame; x along the runway beams.
# --------------------------------------------------------------------------------------------
FRAME_HEIGHT = 0.64286  # [m] floor to top of the runway beams
RUNWAY_LENGTH = 2.14286  # [m] along x
GIRDER_LENGTH = 1.430  # [m] along y (distance between runway beam centre lines)
POST_SIZE = 0.06  # [m] square section of the corner posts
BEAM_SIZE = 0.06  # [m] square section of runway and cross beams
GIRDER_SECTION = (0.08, 0.06)  # [m] girder width (x) and height (z)

# Gantry travel [m]: the spans less the clearances that posts, cross beams and the crab need.
GIRDER_X_RANGE = (-0.95, 0.95)  # [m]
CRAB_Y_RANGE = (-0.60, 0.60)  # [m]

# --------------------------------------------------------------------------------------------
# The arm: DH table (Spong): T(i-1 -> i) = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i),
# theta_i = q_i + DH_THETA_OFFSET[i].
# --------------------------------------------------------------------------------------------
DH_D = np.array([0.026, 0.029, -0.0175, 0.14249, 0.0, 0.0])  # [m]
DH_A = np.array([0.0, 0.10252, 0.0, 0.0, 0.0, 0.0])  # [m]
DH_ALPHA = np.array([-np.pi / 2, 0.0, np.pi / 2, np.pi / 2, -np.pi / 2, 0.0])  # [rad]
DH_THETA_OFFSET = np.array([0.0, -np.pi / 2, np.pi / 2, np.pi / 2, 0.0, 0.0])  # [rad]
for _a in (DH_D, DH_A, DH_ALPHA, DH_THETA_OFFSET):
    _a.setflags(write=False)

ARM_LOWER = np.array([-np.pi, -np.pi / 2, -np.pi / 2, -np.pi, -np.pi / 2, -np.pi])  # [rad]
ARM_UPPER = -ARM_LOWER  # [rad]
Q_LOWER = np.concatenate([[GIRDER_X_RANGE[0], CRAB_Y_RANGE[0]], ARM_LOWER])  # (8,) [m, m, rad...]
Q_UPPER = np.concatenate([[GIRDER_X_RANGE[1], CRAB_Y_RANGE[1]], ARM_UPPER])  # (8,)
for _a in (ARM_LOWER, ARM_UPPER, Q_LOWER, Q_UPPER):
    _a.setflags(write=False)

# Mounting. Total arm length 450 mm = base column + DH chain at zero pose (271.01 mm) + gripper.
ARM_TOTAL_LENGTH = 0.450  # [m]
DH_ZERO_LENGTH = 0.27101  # [m] |o6| at the zero pose, along z0
TOOL_LENGTH = 0.095  # [m] frame 6 origin -> tcp, along z6
BASE_COLUMN_LENGTH = ARM_TOTAL_LENGTH - DH_ZERO_LENGTH - TOOL_LENGTH  # [m] 0.08399
TCP_ZERO_CLEARANCE = 0.015  # [m] tcp height above the floor at the zero pose (arm straight down)
ARM_BASE_HEIGHT = TCP_ZERO_CLEARANCE + TOOL_LENGTH + DH_ZERO_LENGTH  # [m] world z of DH frame 0
CRAB_BOTTOM_HEIGHT = ARM_BASE_HEIGHT + BASE_COLUMN_LENGTH  # [m] underside of the crab
# DH frame 0 in the crab's frame: z0 points straight down, x0 along world +x, y0 along world -y.
R_WORLD_ARMBASE = np.diag([1.0, -1.0, -1.0])  # (3, 3)
R_WORLD_ARMBASE.setflags(write=False)

# --------------------------------------------------------------------------------------------
# The ``home`` keyframe: the one nominal pose for reset and for the IK controller. Gantry centred,
# arm bent with joint4 = 90 deg so that joint5 = -(joint2 + joint3) keeps the gripper pointing down;
# tcp 0.12 m above the floor, 0.2 m in +x of the crab; fingers open.
HOME_QPOS = (0.0, 0.0, 0.0, 0.9, 0.1, np.pi / 2, -1.0, 0.0)  # (8,) [m, m, rad x 6]
HOME_FINGER = 0.035  # [m] each finger's opening at home

# --------------------------------------------------------------------------------------------
# Masses [kg]: arm 5.7 kg (links, base column and gripper), gantry 406 kg (frame, girder, crab).
# --------------------------------------------------------------------------------------------
MASS_FRAME = 300.0
MASS_GIRDER = 80.0
MASS_CRAB = 26.0
MASS_GANTRY = MASS_FRAME + MASS_GIRDER + MASS_CRAB  # 406
ARM_LINK_MASSES = {  # sums to 5.7
    "base_column": 0.9,
    "link1": 0.9,
    "link2": 1.3,
    "link3": 0.8,
    "link4": 0.7,
    "link5": 0.4,
    "link6": 0.2,
    "gripper": 0.36,
    "finger_left_link": 0.07,
    "finger_right_link": 0.07,
}
MASS_ARM = sum(ARM_LINK_MASSES.values())

# --------------------------------------------------------------------------------------------
# Actuation (the report's URDF had zero limits; these are chosen and documented in docs/kinematics.md).
# Position servos u = kp (q_ref - q) - kv qdot, clipped to +-FORCE_LIMIT. Velocity limits are what
# the command interface (gantry_env.robot) enforces: q_ref moves at most VELOCITY_LIMIT * dt.
# --------------------------------------------------------------------------------------------
FORCE_LIMIT = np.array([2000.0, 1000.0, 60.0, 80.0, 60.0, 15.0, 15.0, 8.0])  # (8,) [N, N, N m ...]
VELOCITY_LIMIT = np.array([1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0])  # (8,) [m/s, m/s, rad/s ...]
FINGER_RANGE = (0.0, 0.04)  # [m] each finger's travel from the centre line (opening 0 .. 80 mm)
GRIPPER_FORCE_LIMIT = 30.0  # [N] squeeze
GRIPPER_VELOCITY_LIMIT = 0.1  # [m/s] of each finger (v0, v1)
GRIPPER_VELOCITY_LIMIT_V2 = 0.25  # [m/s] of each finger, v2's two-state gripper: open to closed in 4 steps
for _a in (FORCE_LIMIT, VELOCITY_LIMIT):
    _a.setflags(write=False)

# --------------------------------------------------------------------------------------------
# Simulation
# --------------------------------------------------------------------------------------------
# 2.5 ms x 16 = 40 ms. Measured (benchmarks/throughput.py): mj_step of the pick-and-place scene costs
# ~15 us whatever the timestep between 2 and 4 ms, so 16 substeps keep the env fast (>3x Fetch) while
# the per-step Python work stays a small share of it; the servos and the grasp are stable at 2.5 ms.
TIMESTEP = 0.0025  # [s] physics step
FRAME_SKIP = 16  # physics steps per control step -> 40 ms control period (25 Hz)
CONTROL_DT = TIMESTEP * FRAME_SKIP  # [s]

# Where the tcp may be commanded in Cartesian ("ee") control [m], world frame: the floor under the
# frame (the gantry travel plus the arm's reach) and, with the gripper pointing down, the heights the
# arm reaches (from just above the floor to ~0.25 m, see gantry_env.workspace).
TCP_WORKSPACE_LOW = np.array([-1.0, -0.66, 0.02])  # (3,) [m]
TCP_WORKSPACE_HIGH = np.array([1.0, 0.66, 0.22])  # (3,) [m]
MAX_EE_STEP = 0.04  # [m] largest tcp displacement per control step in "ee" control (1 m/s)
for _a in (TCP_WORKSPACE_LOW, TCP_WORKSPACE_HIGH):
    _a.setflags(write=False)

# Contact bitmasks of the v1 model (gantry_v1.xml, scene_v1.xml; docs/collisions.md). MuJoCo tests a
# geom pair when (contype_1 & conaffinity_2) | (contype_2 & conaffinity_1) is non-zero.
CONTACT_BIT_WORLD = 1  # the floor's contype and conaffinity, every object's contype
CONTACT_BIT_OBJECT = 2  # in every object's conaffinity: a robot geom with it in contype meets objects, not the floor
CONTACT_BIT_FRAME = 4  # the frame's posts
CONTACT_BIT_CRAB = 8  # the crab's hangers and plate
CONTACT_BIT_ARM = 16  # base column, arm links, gripper, fingers
CONTACT_BIT_BEAMS = 32  # the frame's runway and cross beams
OBJECT_CONTYPE = CONTACT_BIT_WORLD  # what an object added by a task sets (v0 and v1): it meets
OBJECT_CONAFFINITY = CONTACT_BIT_WORLD | CONTACT_BIT_OBJECT  # the floor, the frame, the crab, the arm, objects

# Box of pick-and-place: a 45 mm cube of 100 g.
OBJECT_HALF_SIZE = 0.0225  # [m]
OBJECT_MASS = 0.1  # [kg]
