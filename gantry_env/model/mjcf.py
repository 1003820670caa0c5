"""Writes the MJCF of the gantry (``assets/*.xml``) from :mod:`gantry_env.constants`.

The numbers live once, in ``constants``; this module turns them into MuJoCo Menagerie-style XML.
``python -m gantry_env.model.mjcf`` rewrites ``assets/``; ``tests/test_model.py`` fails when the committed
files differ from what this module writes. Two robot models come from the one builder: v0
(``gantry.xml``, ``scene.xml``) and v1 with collisions like the real machine (``gantry_v1.xml``,
``scene_v1.xml``: ``gantry_xml(collisions=True)``, ``scene_xml(collisions=True)``; docs/collisions.md).

Body frames of the arm: body ``link<i>`` sits at DH frame i-1 turned by the DH theta offset about z,
so that its hinge (local z) reads the report's joint variable theta'_i, 0 at the DH zero pose. The
next body is placed by Tz(d_i) Tx(a_i) Rx(alpha_i) Rz(offset_{i+1}).
"""

# ruff: noqa: E501  (the XML templates below keep one element per line)
from __future__ import annotations

import sys
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import NamedTuple

import numpy as np

from gantry_env.fileio import write_atomic
from gantry_env.model import constants as C
from gantry_env.model.assets import SOURCE_ASSETS
from gantry_env.rotations import quat_from_matrix, rot_x, rot_z, zero_tiny


class Servo(NamedTuple):
    """One axis kind's position servo: u = kp (ctrl - q) - kv qdot, clipped to the force limit.

    ``armature`` is the drive's reflected rotor inertia, ``damping`` its viscous friction: both are
    physical (joint) numbers; ``kp``/``kv`` are the servo's gains (actuator). Chosen for a critically
    damped loop (zeta ~ 1 with armature + damping) at the home pose, natural frequency ``wn``:
    kp = wn^2 I, kv = 2 zeta wn I - damping, I the axis's inertia at home (armature included).
    """

    kp: float  # [N/m] or [N m/rad]
    kv: float  # [N s/m] or [N m s/rad]
    armature: float  # [kg] or [kg m^2]
    damping: float  # [N s/m] or [N m s/rad]


# Axis kind -> servo. Inertias at home (armature included), wn, zeta: see docs/kinematics.md / tests/test_model.py.
SERVOS: dict[str, Servo] = {
    # girder_x moves girder + crab + arm = 111.7 kg (+5 kg rotor): wn 30 rad/s.
    "axis_girder": Servo(kp=105_000.0, kv=6_900.0, armature=5.0, damping=100.0),
    # crab_y moves crab + arm = 31.7 kg (+2 kg rotor): wn 40 rad/s.
    "axis_crab": Servo(kp=54_000.0, kv=2_660.0, armature=2.0, damping=40.0),
    # joints 1-3: 0.13 .. 0.21 kg m^2 at home with 0.1 kg m^2 armature: wn ~ 55 rad/s.
    "axis_arm_large": Servo(kp=550.0, kv=19.5, armature=0.1, damping=0.5),
    # joints 4-6: ~0.022 kg m^2 at home with 0.02 kg m^2 armature: wn ~ 60 rad/s.
    "axis_arm_small": Servo(kp=80.0, kv=2.5, armature=0.02, damping=0.1),
    # gripper tendon (mean finger travel), both fingers 0.16 kg: wn ~ 110 rad/s.
    "axis_finger": Servo(kp=2_000.0, kv=36.0, armature=0.01, damping=2.0),
}
ARM_JOINT_CLASS = ("axis_arm_large",) * 3 + ("axis_arm_small",) * 3  # class of joint1..joint6
AXIS_CLASS = ("axis_girder", "axis_crab") + ARM_JOINT_CLASS  # class of each of the 8 axes (JOINTS)


def servo_lag_time() -> np.ndarray:
    """(8,) [s] ramp lag of each axis's servo per unit speed: (kv + damping) / kp.

    MuJoCo's position servo damps the joint's velocity, not the error's, so a target moving at v
    is followed ``v * servo_lag_time()`` behind. A command interface that also knows the target's
    velocity v removes the lag with ``ctrl = q_ref + servo_lag_time() * v`` (then the servo is the
    PD law kp (q_ref - q) + (kv + damping) (v - qdot)).
    """
    return np.array([(SERVOS[c].kv + SERVOS[c].damping) / SERVOS[c].kp for c in AXIS_CLASS])


def _f(x: float) -> str:
    s = f"{x:.10g}"
    return "0" if s in ("-0", "0") else s


def _v(xs) -> str:  # noqa: ANN001
    return " ".join(_f(float(x)) for x in xs)


def child_offset(i: int) -> tuple[np.ndarray, np.ndarray]:
    """Position and quaternion of body link<i+2> in body link<i+1> (0-based i, i in 0..4)."""
    R = zero_tiny(rot_x(C.DH_ALPHA[i]) @ rot_z(C.DH_THETA_OFFSET[i + 1]))
    pos = np.array([C.DH_A[i], 0.0, C.DH_D[i]])
    return pos, quat_from_matrix(R)


def _lookat_xyaxes(pos, target) -> str:  # noqa: ANN001
    pos, target = np.asarray(pos, float), np.asarray(target, float)
    fwd = target - pos
    fwd /= np.linalg.norm(fwd)
    x = np.cross(fwd, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, fwd)
    return _v(np.r_[x, y].round(6))


PAD_FRICTION = (1.5, 0.05, 0.001)  # sliding, torsional, rolling
PAD_SOLREF = (0.01, 1.0)  # [s] contact time constant (>= 2 timesteps), damping ratio
PAD_SOLIMP = (0.9, 0.95, 0.001)  # MuJoCo's default: v0's pads have it, v1's keep it (the same grasp)


# Joint limits stiffer than MuJoCo's default (0.02 s): the fuzz pressed the pads on the box hard
# enough to push the fingers 15 mm past their range; time constant >= 2 timesteps.
LIMIT_SOLREF = (0.005, 1.0)
LIMIT_SOLIMP = (0.99, 0.999, 0.001)

# --------------------------------------------------------------------------------------------
# Contacts of v1 (gantry_v1.xml): docs/collisions.md. MuJoCo tests a geom pair when
# (contype_1 & conaffinity_2) | (contype_2 & conaffinity_1) is non-zero; the bits are in constants.
# --------------------------------------------------------------------------------------------
_WORLD, _OBJ, _FRAME, _CRAB, _ARM, _BEAMS = (
    C.CONTACT_BIT_WORLD,
    C.CONTACT_BIT_OBJECT,
    C.CONTACT_BIT_FRAME,
    C.CONTACT_BIT_CRAB,
    C.CONTACT_BIT_ARM,
    C.CONTACT_BIT_BEAMS,
)
#: (contype, conaffinity) of each v1 collision class.
V1_CONTACT_BITS: dict[str, tuple[int, int]] = {
    # link4, link5, link6, the gripper's mount and palm: meet the posts, the crab, the rest of the arm
    # and the objects; the floor is out of their reach (only the fingers reach below 0.03 m).
    "collision": (_ARM | _OBJ, _FRAME | _CRAB | _ARM),
    # base column, link1, link2, link3: as above but the crab, which they never reach (they stay
    # below 0.40 m, the crab's plate is at 0.465 m).
    "collision_proximal": (_ARM | _OBJ, _FRAME | _ARM),
    # finger plates and pads: as the arm, the floor (the world bit meets the floor and the objects)
    # and the runway and cross beams.
    "collision_hand": (_ARM | _WORLD, _FRAME | _BEAMS | _CRAB | _ARM),
    # posts: the arm and the objects, never the floor, the girder or one another.
    "collision_frame": (_FRAME | _OBJ, 0),
    # runway and cross beams (0.583 m and up): the fingers (the only part of the arm above 0.58 m)
    # and the objects.
    "collision_beam": (_BEAMS | _OBJ, 0),
    # the crab's hangers and plate: the arm and the objects, never the frame or the floor. The girder
    # and the crab's top plate have no collision geometry: they are above everything that moves
    # under the frame (the fingertips, the arm's highest point, reach 0.61 m; a box held there stays
    # below 0.64 m; the girder's underside is at the frame height, 0.643 m).
    "collision_crab": (_CRAB | _OBJ, 0),
}
#: v1 floor (scene_v1.xml): meets the world bit only, so the arm links (no world bit) skip it.
V1_FLOOR_BITS = (_WORLD, _WORLD)
#: Body pairs whose collision geoms always touch (they share a joint, or the link between them is
#: too short to part them): excluded by name in v1. MuJoCo's parent filter (on by default) skips
#: parent-child pairs anyway; the list names them too, so that it says what is not tested whatever
#: that flag (tests/test_collisions.py checks it with the filter off). Bodies welded together are one
#: rigid body to MuJoCo and never tested: the crab and the base column, link6 and the gripper.
V1_EXCLUDES: tuple[tuple[str, str], ...] = (
    ("base_column", "link1"),  # joint1
    ("base_column", "link2"),  # the shoulder hub tucks under the column: link1 is 26 mm
    ("link1", "link2"),  # joint2
    ("link2", "link3"),  # joint3
    ("link2", "link4"),  # the upper arm's end and the forearm's start: the elbow link3 is 17.5 mm
    ("link3", "link4"),  # joint4
    ("link4", "link5"),  # joint5
    ("link4", "link6"),  # the forearm's end and the flange: link5 has no length (joints 5 and 6 meet)
    ("link5", "link6"),  # joint6
    (C.GRIPPER_BODY, "link5"),  # the gripper is rigid on link6
    (C.GRIPPER_BODY, "finger_left_link"),  # finger slides
    (C.GRIPPER_BODY, "finger_right_link"),
)
# Every v1 robot and frame contact is as stiff as MuJoCo allows at this timestep (time constant 2
# timesteps, impedance 0.99 .. 0.999 within 1 mm), the joint limits' values: the 2 kN girder drive
# running the arm into a post at full speed presses nothing more than 4.3 mm into anything over 300
# random arm poses (docs/collisions.md; MuJoCo's defaults, 0.02 s and 0.9 .. 0.95, let it sink 22 mm).
# The frame and the crab have priority 2, so their values also rule their contacts with the pads
# (priority 1, v0's values: the grasp is v0's) and with objects; the fingers' plates have priority 1,
# so theirs rule their contacts with the floor (whose values are MuJoCo's defaults).
ROBOT_CONTACT_SOLREF = LIMIT_SOLREF
ROBOT_CONTACT_SOLIMP = LIMIT_SOLIMP
FRAME_PRIORITY = 2
# v1 arm joints: the limit constraint engages 0.02 rad before the range end (a stop's cushion). A wrist
# joint spun to ~17 rad/s by a blow on the gripper crosses 0.04 rad in one timestep, past its range
# before a limit without margin engages; the command interface keeps targets 0.03 rad inside the
# ranges (gantry_env.envs.robot.TARGET_MARGIN), so commanded motion never meets the cushion.
ARM_LIMIT_MARGIN_V1 = 0.02  # [rad]


def _collision_defaults(collisions: bool) -> str:
    """The collision classes: v0's (pads, palm, two links, posts) or v1's (every body, bitmasks)."""
    if not collisions:
        return f"""      <!-- Contact bits: 1 = the world (floor, box), 2 = the robot's moving parts, 4 = the frame's posts.
           Moving parts touch the world, not one another (no self-collision). The posts stop the
           box only: an arm driven into a post by the 2 kN girder drive would be crushed past its
           joint limits (soft constraints), which no controller here would allow on a real machine. -->
      <default class="collision">
        <geom group="3" contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001" material="collision"/>
        <default class="pad">
          <geom type="box" condim="4" friction="{_v(PAD_FRICTION)}" solref="{_v(PAD_SOLREF)}" priority="1"/>
        </default>
        <default class="collision_frame">
          <geom contype="4" conaffinity="1"/>
        </default>
      </default>"""
    bits = V1_CONTACT_BITS
    ct, ca = bits["collision"]
    pct, pca = bits["collision_proximal"]
    hct, hca = bits["collision_hand"]
    fct, fca = bits["collision_frame"]
    bct, bca = bits["collision_beam"]
    gct, gca = bits["collision_crab"]
    return f"""      <!-- Contact bits (docs/collisions.md): {_WORLD} world (the floor; every object's contype), {_OBJ} objects
           (in every object's conaffinity), {_FRAME} posts, {_BEAMS} runway and cross beams, {_CRAB} crab, {_ARM} arm. An object
           added by a task takes contype="{C.OBJECT_CONTYPE}" conaffinity="{C.OBJECT_CONAFFINITY}": it meets the floor, the frame, the
           crab, the arm and every other object. The frame never tests the floor or itself, the crab
           never the frame or the floor; only the fingers test the floor and the beams, only link4 to
           the fingers the crab. The girder is out of everything's reach: no collision geometry. -->
      <default class="collision">
        <geom group="3" contype="{ct}" conaffinity="{ca}" condim="3" friction="1 0.005 0.0001" solref="{_v(ROBOT_CONTACT_SOLREF)}" solimp="{_v(ROBOT_CONTACT_SOLIMP)}" material="collision"/>
        <default class="pad">
          <geom type="box" contype="{hct}" conaffinity="{hca}" condim="4" friction="{_v(PAD_FRICTION)}" solref="{_v(PAD_SOLREF)}" solimp="{_v(PAD_SOLIMP)}" priority="1"/>
        </default>
        <default class="collision_proximal">
          <geom contype="{pct}" conaffinity="{pca}"/>
        </default>
        <default class="collision_hand">
          <geom contype="{hct}" conaffinity="{hca}" priority="1"/>
        </default>
        <default class="collision_frame">
          <geom contype="{fct}" conaffinity="{fca}" priority="{FRAME_PRIORITY}" density="0"/>
        </default>
        <default class="collision_beam">
          <geom contype="{bct}" conaffinity="{bca}" priority="{FRAME_PRIORITY}" density="0"/>
        </default>
        <default class="collision_crab">
          <geom contype="{gct}" conaffinity="{gca}" priority="{FRAME_PRIORITY}"/>
        </default>
      </default>"""


def _axis_defaults(collisions: bool = False) -> str:
    """One default class per axis kind: the joint's physics and the servo's gains (v1: limit margins)."""
    joint_extra = {
        "axis_girder": 'type="slide" axis="1 0 0"',
        "axis_crab": 'type="slide" axis="0 1 0"',
        "axis_arm_large": 'type="hinge" axis="0 0 1" actuatorgravcomp="true"',
        "axis_arm_small": 'type="hinge" axis="0 0 1" actuatorgravcomp="true"',
        "axis_finger": f'type="slide" axis="0 1 0" range="{_v(C.FINGER_RANGE)}" actuatorgravcomp="true"',
    }
    out = []
    for cls, sv in SERVOS.items():
        margin = f' margin="{_f(ARM_LIMIT_MARGIN_V1)}"' if collisions and cls in ARM_JOINT_CLASS else ""
        out.append(
            f'      <default class="{cls}">\n'
            f'        <joint {joint_extra[cls]} armature="{_f(sv.armature)}" damping="{_f(sv.damping)}"\n'
            f'               solreflimit="{_v(LIMIT_SOLREF)}" solimplimit="{_v(LIMIT_SOLIMP)}"{margin}/>\n'
            f'        <position kp="{_f(sv.kp)}" kv="{_f(sv.kv)}"/>\n'
            f"      </default>"
        )
    return "\n".join(out)


def gantry_xml(collisions: bool = False) -> str:
    """The robot alone: static frame, girder, crab, 6-DOF arm and gripper.

    collisions False: v0 (``gantry.xml``), only the pads, palm, two arm links and the posts collide.
    collisions True: v1 (``gantry_v1.xml``), every body collides like the real machine (see
    ``docs/collisions.md``): the frame, girder, crab and every arm body get collision primitives,
    contact bitmasks test only the kinds of pairs that can meet, and the adjacent pairs that always
    touch are excluded by name (:data:`V1_EXCLUDES`).
    """
    L, W, H = C.RUNWAY_LENGTH, C.GIRDER_LENGTH, C.FRAME_HEIGHT
    p, b = C.POST_SIZE / 2, C.BEAM_SIZE / 2
    px, py = L / 2 - p, W / 2
    post_h = (H - C.BEAM_SIZE) / 2
    gw, gh = C.GIRDER_SECTION[0] / 2, C.GIRDER_SECTION[1] / 2
    axis_defaults = _axis_defaults(collisions)
    m = C.ARM_LINK_MASSES
    fl = C.FORCE_LIMIT
    lo, hi = C.Q_LOWER, C.Q_UPPER
    crab_top = H + C.GIRDER_SECTION[1]  # rides on top of the girder
    cb = C.CRAB_BOTTOM_HEIGHT
    col = C.BASE_COLUMN_LENGTH
    t = C.TOOL_LENGTH
    off = [child_offset(i) for i in range(5)]

    def v1(indent: int, *lines: str) -> str:
        """v1 only: ``lines``, each on a new line at ``indent``; v0: nothing (its text stays as it was)."""
        return "".join(f"\n{' ' * indent}{line}" for line in lines) if collisions else ""

    def arm_joint(i: int, cls: str) -> str:
        n = C.ARM_JOINTS[i]
        return (
            f'<joint name="{n}" class="{cls}" range="{_f(lo[2 + i])} {_f(hi[2 + i])}" '
            f'actuatorfrcrange="{_f(-fl[2 + i])} {_f(fl[2 + i])}"/>'
        )

    def body_open(i: int) -> str:
        pos, quat = off[i - 1]
        return f'<body name="link{i + 1}" pos="{_v(pos)}" quat="{_v(quat)}" gravcomp="1">'

    def inertial(name: str, pos=(0, 0, 0), r: float = 0.03) -> str:  # noqa: ANN001
        mass = m[name]
        i = 0.4 * mass * r * r
        return f'<inertial pos="{_v(pos)}" mass="{_f(mass)}" diaginertia="{_v((i, i, i))}"/>'

    a2, d4 = C.DH_A[1], C.DH_D[3]
    fz = 0.06  # [m] finger base along z6
    pad = (0.012, 0.005, 0.012)  # [m] half sizes of a fingertip pad
    finger_len = (t + pad[2] - fz) / 2

    # v1's collision primitives: boxes and capsules over the visual geoms (group 3, named <visual>_collision).
    d1, d2, d3 = C.DH_D[0], C.DH_D[1], C.DH_D[2]
    # The frame's collision boxes: v0, the posts in the frame's body; v1, the posts at each end of the
    # runway in a static body (frame_posts_px, frame_posts_nx) and the four beams in one
    # (frame_beams). MuJoCo's broadphase bounds each body by its geoms' bounding spheres: an arm
    # body is paired with the posts only near a runway end, and the beams (a thin slab, 0.583 ..
    # 0.643 m, that only the fingers reach) cost a box test per finger. With the whole frame in one
    # body every arm body was paired with it every step (3 us per mj_step); with a body per post
    # and beam, the static bodies' own cost (~0.1 us each per mj_step) took much of that gain.
    posts = {
        sx: [(f"post_{sx}_{sy}", (x, y, post_h)) for sy, y in (("py", py), ("ny", -py))]
        for sx, x in (("px", px), ("nx", -px))
    }
    beams = [
        *((f"runway_{sy}", (L / 2, b, b), (0, y, H - b)) for sy, y in (("py", py), ("ny", -py))),
        *((f"cross_{sx}", (b, py - b, b), (x, 0, H - b)) for sx, x in (("px", px), ("nx", -px))),
    ]

    def post_geom(name: str, pos: tuple[float, float, float]) -> str:
        return f'<geom name="{name}_collision" class="collision_frame" size="{_v((p, p, post_h))}" pos="{_v(pos)}"/>'

    if collisions:
        lines = []
        for sx, end in posts.items():
            lines += [
                f'      <body name="frame_posts_{sx}">',
                *(f"        {post_geom(n, pos)}" for n, pos in end),
                "      </body>",
            ]
        lines += ['      <body name="frame_beams">']
        lines += [
            f'        <geom name="{n}_collision" class="collision_beam" size="{_v(size)}" pos="{_v(pos)}"/>'
            for n, size, pos in beams
        ]
        lines += ["      </body>"]
        frame_collision = "\n".join(lines)
    else:
        frame_collision = "\n".join(f"      {post_geom(n, pos)}" for end in posts.values() for n, pos in end)
    link2_class = "collision_proximal" if collisions else "collision"
    crab_v1 = v1(
        8,
        f'<geom name="crab_hanger_px_collision" class="collision_crab" size="0.008 0.07 {_f((crab_top - cb) / 2)}" pos="{_v((gw + 0.012, 0, (crab_top + cb) / 2))}"/>',
        f'<geom name="crab_hanger_nx_collision" class="collision_crab" size="0.008 0.07 {_f((crab_top - cb) / 2)}" pos="{_v((-gw - 0.012, 0, (crab_top + cb) / 2))}"/>',
        f'<geom name="crab_plate_collision" class="collision_crab" size="0.07 0.07 0.01" pos="{_v((0, 0, cb + 0.01))}"/>',
    )
    base_column_v1 = v1(
        10,
        f'<geom name="base_column_collision" class="collision_proximal" size="0.04 0.04 {_f(col / 2)}" pos="0 0 {_f(-col / 2)}"/>',
    )
    link1_v1 = v1(
        12,
        f'<geom name="link1_collision" class="collision_proximal" size="0.035 0.035 {_f(d1 / 2)}" pos="0 0 {_f(d1 / 2)}"/>',
    )
    link2_v1 = v1(
        14,
        f'<geom name="link2_shoulder_collision" class="collision_proximal" size="0.032 0.032 {_f(d2 / 2 + 0.01)}" pos="0 0 {_f(d2 / 2)}"/>',
    )
    link3_v1 = v1(
        16, f'<geom name="link3_collision" class="collision_proximal" size="0.028 0.028 0.022" pos="0 0 {_f(d3 / 2)}"/>'
    )
    link5_v1 = v1(20, '<geom name="link5_collision" class="collision" size="0.02 0.02 0.02"/>')
    link6_v1 = v1(22, '<geom name="link6_collision" class="collision" size="0.02 0.02 0.008" pos="0 0 0.01"/>')
    gripper_v1 = v1(
        24, '<geom name="gripper_mount_collision" class="collision" size="0.016 0.016 0.009" pos="0 0 0.009"/>'
    )
    finger_left_v1 = v1(
        26,
        f'<geom name="finger_left_plate_collision" class="collision_hand" size="0.012 0.004 {_f(finger_len)}" pos="0 {_f(2 * pad[1] + 0.004)} {_f(finger_len)}"/>',
    )
    finger_right_v1 = v1(
        26,
        f'<geom name="finger_right_plate_collision" class="collision_hand" size="0.012 0.004 {_f(finger_len)}" pos="0 {_f(-2 * pad[1] - 0.004)} {_f(finger_len)}"/>',
    )
    excludes_v1 = v1(4, *(f'<exclude name="exclude_{b1}_{b2}" body1="{b1}" body2="{b2}"/>' for b1, b2 in V1_EXCLUDES))
    collision_defaults = _collision_defaults(collisions)
    # v1: one constraint island (the robot and what it touches are one system: MuJoCo's island
    # discovery costs 5 % of a step here and finds nothing to split; solutions agree to ~1e-10)
    option_v1 = '>\n    <flag island="disable"/>\n  </option>' if collisions else "/>"

    xml = f"""<mujoco model="gantry">
  <!-- Generated by `python -m gantry_env.model.mjcf` from gantry_env/model/constants.py and mjcf.py: edit those, not this. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(C.TIMESTEP)}" integrator="implicitfast" cone="elliptic" impratio="10"{option_v1}

  <default>
    <default class="gantry">
      <geom type="box" contype="0" conaffinity="0" group="2" material="steel"/>
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2"/>
      </default>
{collision_defaults}
{axis_defaults}
      <site group="4" rgba="1 0 0 1" size="0.005"/>
    </default>
  </default>

  <asset>
    <material name="steel" rgba="0.30 0.33 0.36 1"/>
    <material name="yellow" rgba="0.95 0.72 0.10 1"/>
    <material name="orange" rgba="0.90 0.40 0.10 1"/>
    <material name="arm" rgba="0.85 0.85 0.88 1"/>
    <material name="dark" rgba="0.12 0.12 0.14 1"/>
    <material name="pad" rgba="0.20 0.20 0.22 1"/>
    <material name="collision" rgba="0.2 0.6 0.9 0.4"/>
  </asset>

  <worldbody>
    <body name="frame" childclass="gantry">
      <inertial pos="0 0 {_f(H / 2)}" mass="{_f(C.MASS_FRAME)}" diaginertia="100 100 100"/>
      <geom name="post_px_py" class="visual" size="{_v((p, p, post_h))}" pos="{_v((px, py, post_h))}" material="yellow"/>
      <geom name="post_px_ny" class="visual" size="{_v((p, p, post_h))}" pos="{_v((px, -py, post_h))}" material="yellow"/>
      <geom name="post_nx_py" class="visual" size="{_v((p, p, post_h))}" pos="{_v((-px, py, post_h))}" material="yellow"/>
      <geom name="post_nx_ny" class="visual" size="{_v((p, p, post_h))}" pos="{_v((-px, -py, post_h))}" material="yellow"/>
      <geom name="runway_py" class="visual" size="{_v((L / 2, b, b))}" pos="{_v((0, py, H - b))}" material="yellow"/>
      <geom name="runway_ny" class="visual" size="{_v((L / 2, b, b))}" pos="{_v((0, -py, H - b))}" material="yellow"/>
      <geom name="cross_px" class="visual" size="{_v((b, py - b, b))}" pos="{_v((px, 0, H - b))}" material="yellow"/>
      <geom name="cross_nx" class="visual" size="{_v((b, py - b, b))}" pos="{_v((-px, 0, H - b))}" material="yellow"/>
{frame_collision}
    </body>

    <body name="{C.BODY_GIRDER}" childclass="gantry">
      <inertial pos="0 0 {_f(H + gh)}" mass="{_f(C.MASS_GIRDER)}" diaginertia="15 1 15"/>
      <joint name="girder_x" class="axis_girder" range="{_f(lo[0])} {_f(hi[0])}"
             actuatorfrcrange="{_f(-fl[0])} {_f(fl[0])}"/>
      <geom name="girder_beam" class="visual" size="{_v((gw, py + b, gh))}" pos="{_v((0, 0, H + gh))}" material="orange"/>
      <geom name="end_truck_py" class="visual" size="{_v((2 * gw, b, gh / 2))}" pos="{_v((0, py, H + gh / 2))}" material="dark"/>
      <geom name="end_truck_ny" class="visual" size="{_v((2 * gw, b, gh / 2))}" pos="{_v((0, -py, H + gh / 2))}" material="dark"/>

      <body name="{C.BODY_CRAB}">
        <inertial pos="0 0 {_f((crab_top + cb) / 2)}" mass="{_f(C.MASS_CRAB)}" diaginertia="0.3 0.3 0.2"/>
        <joint name="crab_y" class="axis_crab" range="{_f(lo[1])} {_f(hi[1])}"
               actuatorfrcrange="{_f(-fl[1])} {_f(fl[1])}"/>
        <geom name="crab_top" class="visual" size="0.09 0.07 0.012" pos="{_v((0, 0, crab_top + 0.012))}" material="dark"/>
        <geom name="crab_hanger_px" class="visual" size="0.008 0.07 {_f((crab_top - cb) / 2)}" pos="{_v((gw + 0.012, 0, (crab_top + cb) / 2))}" material="dark"/>
        <geom name="crab_hanger_nx" class="visual" size="0.008 0.07 {_f((crab_top - cb) / 2)}" pos="{_v((-gw - 0.012, 0, (crab_top + cb) / 2))}" material="dark"/>
        <geom name="crab_plate" class="visual" size="0.07 0.07 0.01" pos="{_v((0, 0, cb + 0.01))}" material="dark"/>{crab_v1}
        <camera name="{C.CAMERA_FOLLOW}" mode="targetbody" target="{C.GRIPPER_BODY}" pos="{_v(C.FOLLOW_CAMERA_OFFSET)}"/>

        <body name="base_column" pos="0 0 {_f(cb)}" gravcomp="1">
          {inertial("base_column", (0, 0, -col / 2), 0.04)}
          <geom name="base_column" class="visual" type="cylinder" size="0.04 {_f(col / 2)}" pos="0 0 {_f(-col / 2)}" material="dark"/>{base_column_v1}
          <site name="{C.SITE_ARM_BASE}" pos="0 0 {_f(-col)}" quat="0 1 0 0"/>

          <body name="link1" pos="0 0 {_f(-col)}" quat="0 1 0 0" gravcomp="1">
            {inertial("link1", (0, 0, C.DH_D[0] / 2), 0.04)}
            {arm_joint(0, ARM_JOINT_CLASS[0])}
            <geom name="link1_housing" class="visual" type="cylinder" size="0.035 {_f(C.DH_D[0] / 2)}" pos="0 0 {_f(C.DH_D[0] / 2)}" material="arm"/>{link1_v1}

            {body_open(1)}
              {inertial("link2", (a2 / 2, 0, C.DH_D[1]), 0.05)}
              {arm_joint(1, ARM_JOINT_CLASS[1])}
              <geom name="link2_shoulder" class="visual" type="cylinder" size="0.032 {_f(C.DH_D[1] / 2 + 0.01)}" pos="0 0 {_f(C.DH_D[1] / 2)}" material="dark"/>
              <geom name="link2_upper_arm" class="visual" type="capsule" size="0.022" fromto="0 0 {_f(C.DH_D[1])} {_f(a2)} 0 {_f(C.DH_D[1])}" material="arm"/>
              <geom name="link2_collision" class="{link2_class}" type="capsule" size="0.022" fromto="0 0 {_f(C.DH_D[1])} {_f(a2)} 0 {_f(C.DH_D[1])}"/>{link2_v1}

              {body_open(2)}
                {inertial("link3", (0, 0, C.DH_D[2] / 2), 0.03)}
                {arm_joint(2, ARM_JOINT_CLASS[2])}
                <geom name="link3_elbow" class="visual" type="cylinder" size="0.028 0.022" pos="0 0 {_f(C.DH_D[2] / 2)}" material="dark"/>{link3_v1}

                {body_open(3)}
                  {inertial("link4", (0, 0, d4 / 2), 0.04)}
                  {arm_joint(3, ARM_JOINT_CLASS[3])}
                  <geom name="link4_forearm" class="visual" type="capsule" size="0.018" fromto="0 0 0.01 0 0 {_f(d4 - 0.025)}" material="arm"/>
                  <geom name="link4_collision" class="collision" type="capsule" size="0.018" fromto="0 0 0.01 0 0 {_f(d4 - 0.025)}"/>

                  {body_open(4)}
                    {inertial("link5", (0, 0, 0), 0.02)}
                    {arm_joint(4, ARM_JOINT_CLASS[4])}
                    <geom name="link5_wrist" class="visual" type="cylinder" size="0.02 0.02" material="dark"/>{link5_v1}

                    <body name="link6" pos="{_v(off[4][0])}" quat="{_v(off[4][1])}" gravcomp="1">
                      {inertial("link6", (0, 0, 0.005), 0.02)}
                      {arm_joint(5, ARM_JOINT_CLASS[5])}
                      <site name="{C.SITE_WRIST}"/>
                      <geom name="link6_flange" class="visual" type="cylinder" size="0.02 0.008" pos="0 0 0.01" material="arm"/>{link6_v1}

                      <body name="{C.GRIPPER_BODY}" pos="0 0 0.018" gravcomp="1">
                        {inertial("gripper", (0, 0, 0.02), 0.03)}
                        <geom name="gripper_mount" class="visual" type="cylinder" size="0.016 0.009" pos="0 0 0.009" material="arm"/>
                        <geom name="gripper_palm" class="visual" size="0.02 0.05 0.012" pos="0 0 0.03" material="dark"/>
                        <geom name="gripper_palm_collision" class="collision" type="box" size="0.02 0.05 0.012" pos="0 0 0.03"/>{gripper_v1}
                        <site name="{C.SITE_TCP}" pos="0 0 {_f(t - 0.018)}" group="4" rgba="0 1 0 1"/>

                        <body name="finger_left_link" pos="0 0 {_f(fz - 0.018)}" gravcomp="1">
                          {inertial("finger_left_link", (0, 0.01, finger_len), 0.01)}
                          <joint name="finger_left" class="axis_finger" axis="0 1 0" actuatorfrcrange="{_f(-C.GRIPPER_FORCE_LIMIT)} {_f(C.GRIPPER_FORCE_LIMIT)}"/>
                          <geom name="finger_left_plate" class="visual" size="0.012 0.004 {_f(finger_len)}" pos="0 {_f(2 * pad[1] + 0.004)} {_f(finger_len)}" material="arm"/>{finger_left_v1}
                          <geom name="finger_left_pad" class="pad" size="{_v(pad)}" pos="0 {_f(pad[1])} {_f(t - fz)}" material="pad"/>
                        </body>
                        <body name="finger_right_link" pos="0 0 {_f(fz - 0.018)}" gravcomp="1">
                          {inertial("finger_right_link", (0, -0.01, finger_len), 0.01)}
                          <joint name="finger_right" class="axis_finger" axis="0 -1 0" actuatorfrcrange="{_f(-C.GRIPPER_FORCE_LIMIT)} {_f(C.GRIPPER_FORCE_LIMIT)}"/>
                          <geom name="finger_right_plate" class="visual" size="0.012 0.004 {_f(finger_len)}" pos="0 {_f(-2 * pad[1] - 0.004)} {_f(finger_len)}" material="arm"/>{finger_right_v1}
                          <geom name="finger_right_pad" class="pad" size="{_v(pad)}" pos="0 {_f(-pad[1])} {_f(t - fz)}" material="pad"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude name="exclude_fingers" body1="finger_left_link" body2="finger_right_link"/>{excludes_v1}
  </contact>

  <tendon>
    <fixed name="gripper_tendon">
      <joint joint="finger_left" coef="0.5"/>
      <joint joint="finger_right" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="finger_coupling" joint1="finger_left" joint2="finger_right" solimp="0.95 0.99 0.001" solref="0.005 1"/>
  </equality>

  <actuator>
    <position name="girder_x" class="axis_girder" joint="girder_x" ctrlrange="{_f(lo[0])} {_f(hi[0])}" forcerange="{_f(-fl[0])} {_f(fl[0])}"/>
    <position name="crab_y" class="axis_crab" joint="crab_y" ctrlrange="{_f(lo[1])} {_f(hi[1])}" forcerange="{_f(-fl[1])} {_f(fl[1])}"/>
"""
    for i, n in enumerate(C.ARM_JOINTS):
        cls = ARM_JOINT_CLASS[i]
        xml += (
            f'    <position name="{n}" class="{cls}" joint="{n}" ctrlrange="{_f(lo[2 + i])} {_f(hi[2 + i])}" '
            f'forcerange="{_f(-fl[2 + i])} {_f(fl[2 + i])}"/>\n'
        )
    xml += f"""    <position name="{C.GRIPPER_ACTUATOR}" class="axis_finger" tendon="gripper_tendon" ctrlrange="{_v(C.FINGER_RANGE)}" forcerange="{_f(-C.GRIPPER_FORCE_LIMIT)} {_f(C.GRIPPER_FORCE_LIMIT)}"/>
  </actuator>

  <keyframe>
    <key name="{C.KEYFRAME_HOME}" qpos="{_v(C.HOME_QPOS)} {_f(C.HOME_FINGER)} {_f(C.HOME_FINGER)}" ctrl="{_v(C.HOME_QPOS)} {_f(C.HOME_FINGER)}"/>
  </keyframe>
</mujoco>
"""
    return xml


def scene_xml(collisions: bool = False) -> str:
    """Robot + floor, lights, cameras and the goal marker.

    collisions True: v1 (``scene_v1.xml``), the same scene around ``gantry_v1.xml``, the floor's
    bits :data:`V1_FLOOR_BITS` (it meets the fingers and the objects, not the arm links).
    """
    robot = C.GANTRY_V1_XML if collisions else C.GANTRY_XML
    floor_ct, floor_ca = V1_FLOOR_BITS if collisions else (1, 3)
    cam = (1.85, -1.95, 1.25)
    look = (0.0, 0.0, 0.25)
    return f"""<mujoco model="gantry scene">
  <!-- Generated by `python -m gantry_env.model.mjcf`: edit gantry_env/model/mjcf.py, not this. -->
  <include file="{robot}"/>

  <statistic center="0 0 0.3" extent="1.6"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="135" elevation="-25" offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.78" rgb2="0.1 0.1 0.12" width="512" height="512"/>
    <texture name="floor" type="2d" builtin="checker" mark="edge" rgb1="0.42 0.44 0.46" rgb2="0.36 0.38 0.40" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="floor" texture="floor" texuniform="true" texrepeat="4 4" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5"/>
    <light name="spot" pos="1.5 -1.5 2.5" dir="-0.5 0.5 -1" diffuse="0.4 0.4 0.4"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="floor" contype="{floor_ct}" conaffinity="{floor_ca}" condim="3"/>
    <site name="{C.SITE_TARGET}" pos="0 0 0.1" size="0.025" rgba="0.1 0.9 0.2 0.5" group="0"/>
    <camera name="{C.CAMERA_OVERVIEW}" pos="{_v(cam)}" xyaxes="{_lookat_xyaxes(cam, look)}"/>
    <camera name="side" pos="0 -2.6 0.5" xyaxes="{_lookat_xyaxes((0, -2.6, 0.5), (0, 0, 0.3))}"/>
  </worldbody>
</mujoco>
"""


#: file name -> the function that writes it (no arguments).
FILES: dict[str, Callable[[], str]] = {
    C.GANTRY_XML: gantry_xml,
    C.SCENE_XML: scene_xml,
    C.GANTRY_V1_XML: partial(gantry_xml, collisions=True),
    C.SCENE_V1_XML: partial(scene_xml, collisions=True),
}


def write_assets(directory: Path | None = None) -> list[Path]:
    """Write every MJCF file into ``directory`` (default: the source tree's ``assets/``)."""
    d = Path(directory) if directory else SOURCE_ASSETS
    return [write_atomic(d / name, fn()) for name, fn in FILES.items()]


if __name__ == "__main__":
    for p in write_assets(Path(sys.argv[1]) if len(sys.argv) > 1 else None):
        print(p)
