"""Rack: take a 45 mm box out of a slot of a storage rack to the floor (retrieve), or put one into a slot (store).

This file is the whole task family: the rack it adds to the scene (a static shelving unit, 3 levels x
2 bays, moved to a random place and yaw at every reset), the box (with its pad-box contacts), the
observation fields, goal sampling and reset options, the reward terms, the success rule and the
scripted expert. v1 and later (collisions, orientation control).

The dense reward, v1: reach, grasp, extract, carry, place, released (see ``Rack.compute_terms``). v2
(``staged_weights``): staged, each term bounded in [0, its weight] and full once a later stage is
reached, "in place" meaning the box within the threshold of its goal, at its height, and let go:

- ``reach`` 0.2: closeness(|box - tcp|, 0.1 m), full while the box is held or in place;
- ``grasp`` 0.2: while held (or in place);
- ``extract`` 0.2: while held, the fraction of 10 cm (``EXTRACT_DISTANCE``) the box has left its start
  (retrieve: pulled out of its slot; store: lifted off the floor), full in place;
- ``place`` 0.2: while held, closeness(|box - goal|, 0.2 m) (carried to the floor goal / pushed into
  the slot), full in place;
- ``success`` 0.2: on success (in place and at rest).

``closeness(d, scale) = 1 - (2/pi) atan(d / scale)`` (tasks.base). The reward lies in [0, 1]: below
0.2 before the grasp, at least 0.4 while held, 0.8 once let go in place, 1 on success, so every stage
of the expert's way (reach, grasp, extract, carry, release, rest) scores above the one before it.

The rack's frame: origin on the floor at the centre of its footprint, x pointing into the rack
through its open face (the approach direction), y along the face, z up. Its yaw is the angle of
its x axis in the floor plane. A slot's clear height is 12 mm more than the box, so a box on any
level can only be reached through the open face, under the shelf above (see ``docs/rack.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
from numpy.typing import NDArray

from gantry_env.envs.observation import ObsField, ObsLayout
from gantry_env.envs.robot import ROBOT_OBS_V1, WORLD_BOUND, gripper_yaw, tcp_rotation
from gantry_env.envs.tasks.base import FloatArray, Task, closeness, info_column
from gantry_env.envs.tasks.pick_and_place import (
    APPROACH_HEIGHT,
    DONE_TOLERANCE,
    FLOOR_HIGH,
    FLOOR_LOW,
    PICK_AND_PLACE_FIELDS,
    PLACE_SCALE,
    REACH_SCALE,
    add_box,
    grasp_from_obs,
    observe_box,
)
from gantry_env.errors import GantryValueError
from gantry_env.kinematics.forward import fk
from gantry_env.model import constants as C
from gantry_env.policies.scripted import ScriptedPolicy
from gantry_env.rotations import box_yaw, quarter_turn, quat_from_yaw
from gantry_env.rotations import log as so3_log

H = C.OBJECT_HALF_SIZE

# --- the rack's geometry (rack frame, [m]) ----------------------------------------------------------
N_LEVELS = 3
N_BAYS = 2
RACK_DEPTH = 0.085  # along x: the open face at x = -RACK_DEPTH / 2, a back panel at +RACK_DEPTH / 2
BAY_WIDTH = 0.15  # clear width of a bay along y (the open gripper spans 116 mm)
UPRIGHT = 0.015  # thickness of the three uprights (they stand on the floor: the legs of the lowest level)
SHELF = 0.008  # thickness of a shelf, the roof and the back panel
CLEAR_HEIGHT = 0.057  # between a shelf and the underside of the one above: the box (45 mm) + 12 mm
PITCH = CLEAR_HEIGHT + SHELF  # level to level
LEVEL0_CENTRE = 0.08  # box-centre height on the lowest level (its shelf on the uprights, 57.5 mm up)
#: (3,) box-centre heights of the levels [m]: 0.08, 0.145, 0.21 (the tcp is commanded up to 0.22 m)
LEVEL_CENTRES = LEVEL0_CENTRE + PITCH * np.arange(N_LEVELS)
SHELF_TOPS = LEVEL_CENTRES - H  # (3,) top faces of the shelves
RACK_HEIGHT = float(SHELF_TOPS[-1] + CLEAR_HEIGHT + SHELF)  # top of the roof: 0.2525 m
RACK_WIDTH = N_BAYS * BAY_WIDTH + (N_BAYS + 1) * UPRIGHT  # 0.345 m along y
#: box centre of a slot in the rack frame, in the middle of its bay, 16.5 mm behind the shelves' front
#: edge (the box stands out 6 mm): the palm of the gripper tilted into the lowest level stays 8 mm in
#: front of the face
SLOT_X = -RACK_DEPTH / 2 + 0.0165
BAY_Y = (np.arange(N_BAYS) - (N_BAYS - 1) / 2) * (BAY_WIDTH + UPRIGHT)  # (2,) -0.0825, 0.0825
#: the gripper's tilt below the horizontal per level [rad]: the wrist centre cannot come much below
#: 0.11 m (the arm stretched down), so the lowest level is entered pointing 23 deg down
LEVEL_TILT = (0.4, 0.0, 0.0)
RACK_RGBA = (0.55, 0.45, 0.30, 1.0)
BODY_RACK = "rack"

# --- where things are drawn ----------------------------------------------------------------------
RACK_LOW = np.array([-0.6, -0.35, 0.0])  # (3,) region of the rack's footprint centre (on the floor) [m]
RACK_HIGH = np.array([0.8, 0.35, 0.0])
RACK_YAW_RANGE = (-0.5 * math.pi, 0.5 * math.pi)  # [rad] the open face looks back towards -x (the arm's side)
FACE_CLEARANCE = 0.15  # [m] floor points (box, goal) and the arm at home at least this far in front of the face
HOME_ARM_XY = np.array([[-0.05, 0.0], [0.3, 0.0]])  # (2, 2) ends of the arm at home, in the floor plane [m]
GANTRY_MARGIN = 0.04  # [m] the arm base's planned positions stay this far inside the gantry travel
BASE_REACH = 0.3  # [m] the arm base stays up to this far behind the tcp at a slot (measured <= 0.29 m)
MIN_SEPARATION = 0.3  # [m] floor point to slot in the floor plane: the gantry carries the box
BOTTOM_LEVEL_PROBABILITY = 0.5  # the slot (retrieve: the box's, store: the goal) is on the lowest level this often
DISTANCE_THRESHOLD = 0.03  # [m]
REST_SPEED = 0.05  # [m/s] a box slower than this is at rest
REST_HEIGHT = 0.01  # [m] a box at rest this close to its goal's height lies on the goal's floor or shelf
EXTRACT_DISTANCE = 0.10  # [m] how far a box is pulled out of its slot (or lifted off the floor) for the full term
MODES = ("retrieve", "store")


def rack_axes(yaw: float) -> tuple[FloatArray, FloatArray]:
    """(3,) approach direction a (into the rack, horizontal) and (3,) the face's direction l = z x a."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c, s, 0.0]), np.array([-s, c, 0.0])


def slot_position(rack_pos: FloatArray, yaw: float, level: int, bay: int) -> FloatArray:
    """(3,) world position [m] of a box resting in slot (level, bay) of a rack at ``rack_pos`` (3,), ``yaw``."""
    a, lat = rack_axes(yaw)
    return np.array([rack_pos[0], rack_pos[1], LEVEL_CENTRES[level]]) + SLOT_X * a + BAY_Y[bay] * lat


def tool_rotation(approach: FloatArray, pitch: float) -> FloatArray:
    """(3, 3) R_world_tcp of the gripper pointing ``pitch`` [rad] away from straight down towards the
    horizontal ``approach`` (3,): 0 down, pi/2 horizontal into the rack; the pads close along z x approach."""
    y = np.array([-approach[1], approach[0], 0.0])
    z = math.sin(pitch) * approach - math.cos(pitch) * np.array([0.0, 0.0, 1.0])
    x = np.cross(y, z)
    return np.column_stack([x, y, z])


def in_front(points_xy: FloatArray, rack_pos: FloatArray, yaw: float, clearance: float) -> bool:
    """Whether every floor point (n, 2) lies ``clearance`` [m] or more in front of the rack's open face."""
    a, _ = rack_axes(yaw)
    depth = (np.asarray(points_xy) - rack_pos[:2]) @ a[:2]  # (n,) along the approach
    return bool(np.all(depth <= -RACK_DEPTH / 2 - clearance))


def rack_fits(rack_pos: FloatArray, yaw: float) -> str | None:
    """None if a rack at ``rack_pos``, ``yaw`` can be served (in front of the arm at home, every slot's
    approach inside the gantry's travel), else what is wrong."""
    if not in_front(HOME_ARM_XY, rack_pos, yaw, FACE_CLEARANCE):
        return f"the arm at home must stand at least {FACE_CLEARANCE} m in front of the rack's open face"
    a, _ = rack_axes(yaw)
    lo = np.array([C.GIRDER_X_RANGE[0], C.CRAB_Y_RANGE[0]]) + GANTRY_MARGIN
    hi = np.array([C.GIRDER_X_RANGE[1], C.CRAB_Y_RANGE[1]]) - GANTRY_MARGIN
    for level in range(N_LEVELS):
        for bay in range(N_BAYS):
            base = slot_position(rack_pos, yaw, level, bay)[:2] - (STAGE + BASE_REACH) * a[:2]
            if np.any(base < lo) or np.any(base > hi):
                return "the arm base in front of a slot would leave the gantry's travel"
    return None


# --- the scene -----------------------------------------------------------------------------------
def add_rack(spec: mujoco.MjSpec) -> None:
    """Add the rack: one static body (moved at reset) of boxes that meet the arm, the gripper and the box."""
    body = spec.worldbody.add_body(name=BODY_RACK, pos=[0.5, 0.0, 0.0])
    top = RACK_HEIGHT
    half_w = RACK_WIDTH / 2

    def box(name: str, half: tuple[float, float, float], pos: tuple[float, float, float]) -> None:
        body.add_geom(
            name=f"{BODY_RACK}_{name}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(half),
            pos=list(pos),
            rgba=list(RACK_RGBA),
            contype=C.OBJECT_CONTYPE,
            conaffinity=C.OBJECT_CONAFFINITY,
            condim=3,
            friction=[1.0, 0.005, 0.0001],
            solref=[0.005, 1.0],
            solimp=[0.99, 0.999, 0.001, 0.5, 2.0],
            priority=2,
        )

    for k, y in enumerate((-half_w + UPRIGHT / 2, 0.0, half_w - UPRIGHT / 2)):
        box(f"upright_{k}", (RACK_DEPTH / 2, UPRIGHT / 2, top / 2), (0.0, y, top / 2))
    for level in range(N_LEVELS):
        z = float(SHELF_TOPS[level]) - SHELF / 2
        box(f"shelf_{level}", (RACK_DEPTH / 2, half_w, SHELF / 2), (0.0, 0.0, z))
    box("roof", (RACK_DEPTH / 2, half_w, SHELF / 2), (0.0, 0.0, top - SHELF / 2))
    z0 = float(SHELF_TOPS[0])
    box("back", (SHELF / 2, half_w, (top - z0) / 2), (RACK_DEPTH / 2 - SHELF / 2, 0.0, (top + z0) / 2))


# --- observation ---------------------------------------------------------------------------------
RACK_FIELDS = PICK_AND_PLACE_FIELDS + ObsLayout(
    [
        ObsField("rack_pos", 3, -WORLD_BOUND, WORLD_BOUND, "m", "rack footprint centre (on the floor)"),
        ObsField("rack_yaw", 2, -1.0, 1.0, "", "rack yaw: cos, sin of the approach direction into its open face"),
        ObsField("slot_pos", 3, -WORLD_BOUND, WORLD_BOUND, "m", "the slot's box centre (retrieve: start; store: goal)"),
        ObsField("slot_level", 1, 0.0, N_LEVELS - 1, "", "the slot's level (0: the lowest)"),
    ]
)


# --- scripted policy -----------------------------------------------------------------------------
STAGE = 0.20  # [m] tcp this far out of a slot (along the approach) before it turns and enters
PRE = 0.085  # [m] tcp this far out of the slot's box centre: the fingers are clear of the face
LINE_TOL = 0.005  # [m] off the slot's line by less than this: enter the slot along it
CORRIDOR_TOL = 0.015  # [m] off the line by less than this (and out of the slot or in it): on the corridor
STAGE_NEAR = 0.06  # [m] this close to the stage point (in the floor plane), the gripper turns to the slot
ROT_TOL = 0.03  # [rad] orientation error under which the gripper enters or leaves a slot
ROT_CARRY_TOL = 0.08  # [rad] orientation error under which a carried box travels on
IN_STEP = 0.012  # [m] per control step along a slot's line (0.3 m/s)
PULL_OUT = 0.15  # [m] a retrieved box is pulled this far out of its slot before the gripper turns down
CARRY_STEP = 0.025  # [m] per control step carrying a box (0.6 m/s: at 1 m/s a box held in a turned wrist slipped)
TRAVEL_Z = 0.20  # [m] tcp height travelling without a box
CARRY_Z = 0.10  # [m] box-centre height travelling with it
SLOT_LIFT = 0.004  # [m] a box is lifted this much off its shelf before it is pulled out, pushed in this high
DROP = 0.004  # [m] a box is released this much above the floor (the tilted wrist is at its lowest)
XY_ALIGN = 0.006  # [m] horizontal alignment over a box / a floor goal before descending / lowering
NEAR = 0.03  # [m] horizontal distance under which the gripper lines up without going higher
PLACE_TOLERANCE = 0.006  # [m] box to its place on the floor at which it is released
INSERT_TOLERANCE = 0.006  # [m] a box pushed into its slot this close to its place is set down
GRASP_RAISE = 0.0055  # [m] a tilted gripper takes a box off the floor this much above its centre


def _limited(p_ref: FloatArray, target: FloatArray, step: float) -> FloatArray:
    """``target`` (3,) [m] brought within ``step`` [m] of the servo targets' tcp ``p_ref`` (3,)."""
    d = target - p_ref
    n = float(np.linalg.norm(d))
    return target if n <= step else p_ref + d * (step / n)


class _View:
    """What one observation says, as the expert reads it (positions [m], orientations (3, 3))."""

    def __init__(self, layout: ObsLayout, obs: dict[str, FloatArray]) -> None:
        o = obs["observation"]
        self.p = layout.get(o, "tcp_pos")  # (3,) measured tcp
        self.p_ref = fk(layout.get(o, "q_ref"))[:3, 3]  # (3,) tcp of the servo targets: what a step moves
        self.R = tcp_rotation(layout, o)
        self.b = layout.get(o, "object_pos")
        self.rel = self.b - self.p  # (3,) box minus tcp
        self.box_yaw = box_yaw(layout.get(o, "object_quat"))
        self.opening = float(layout.get(o, "gripper_opening")[0])
        self.held = grasp_from_obs(layout, o)
        c, s = (float(v) for v in layout.get(o, "rack_yaw"))
        self.a, self.lat = rack_axes(math.atan2(s, c))
        self.slot = layout.get(o, "slot_pos")
        self.level = int(round(float(layout.get(o, "slot_level")[0])))
        self.tilt = LEVEL_TILT[self.level]
        self.R_slot = tool_rotation(self.a, 0.5 * math.pi - self.tilt)  # pointing into the slot
        self.R_carry = tool_rotation(self.a, -self.tilt)  # pointing down (tilted back): the box level
        self.stage = self.slot - STAGE * self.a  # (3,) where the gripper turns, out of the slot
        self.goal = np.asarray(obs["desired_goal"], dtype=np.float64)
        d_box = self.b - self.slot
        self.box_depth = float(d_box @ self.a)  # box along the slot's line (0 in the slot, < 0 out of it)
        self.box_in_slot = (
            abs(float(d_box @ self.lat)) < 0.04 and abs(float(d_box[2])) < 0.025 and (self.box_depth > -PULL_OUT)
        )
        self.t = float((self.p - self.slot) @ self.a)  # tcp along the slot's line (0 at the box, < 0 out)
        self.off = float(np.linalg.norm(self.p - self.slot - self.t * self.a))  # tcp's distance from the line
        self.in_corridor = -STAGE - 0.03 < self.t < 0.02 and self.off < CORRIDOR_TOL

    def err(self, R: FloatArray) -> float:
        """[rad] from the gripper's orientation to ``R``."""
        return float(so3_log(R @ self.R.T)[1])


Plan = tuple[FloatArray, float, FloatArray]  # tcp target (3,) [m], gripper command, orientation target (3, 3)


class ScriptedRack(ScriptedPolicy):
    """Through the open face: line up STAGE out of the slot at its height, turn the gripper to the slot's
    orientation (horizontal, or tilted down on the lowest level), go in along the line, grasp or release,
    come out along the line. Between the rack and the floor the gripper points down (tilted back by the
    level's tilt, so that the box stays level). Stateless: every decision is a function of the observation
    (the rack's pose, the slot and its level, the box, the tcp)."""

    obs = ROBOT_OBS_V1 + RACK_FIELDS
    mode: ClassVar[str] = "retrieve"

    def _decide(self, obs: dict[str, FloatArray]) -> Plan:
        v = _View(self.obs, obs)
        if self.mode == "retrieve":
            if v.held and v.box_in_slot:
                return self._pull_out(v)
            if v.held:
                return self._carry_to_floor(v)
            if v.box_in_slot:
                return self._reach_into_slot(v)
            if float(np.linalg.norm(v.b - v.goal)) < DONE_TOLERANCE:  # placed: rise, open
                return np.array([v.p[0], v.p[1], max(v.p[2], v.b[2] + APPROACH_HEIGHT)]), 1.0, v.R_carry
            return self._pick_from_floor(v)  # dropped on the way: pick it up again
        if v.held:
            return self._carry_into_slot(v)
        if float(np.linalg.norm(v.b - v.slot)) < DONE_TOLERANCE:  # stored: open, come out along the line
            if v.t > -PRE and v.opening < 2 * H + 0.012:
                return v.p_ref.copy(), 1.0, v.R_slot
            return _limited(v.p_ref, v.stage, IN_STEP), 1.0, v.R_slot
        return self._pick_from_floor(v)

    # --- at the rack -----------------------------------------------------------------------------
    def _to_stage(self, v: _View, z_travel: float, grip: float, carrying: bool) -> Plan:
        """Travel pointing down (at ``z_travel``) to the stage point; near it, turn and go to the slot's height."""
        ref = v.b if carrying else v.p  # what is brought to the stage point
        shift = v.rel if carrying else np.zeros(3)
        R_travel = v.R_carry if carrying else tool_rotation(v.a, 0.0)
        d_xy = float(np.linalg.norm((v.stage - ref)[:2]))
        step = CARRY_STEP if carrying else C.MAX_EE_STEP  # straight lines (the action clips each axis)
        if d_xy > STAGE_NEAR:
            if ref[2] < z_travel - 0.02 and d_xy > STAGE_NEAR + 0.03:  # up first
                return _limited(v.p_ref, np.array([ref[0], ref[1], z_travel]) - shift, step), grip, R_travel
            return _limited(v.p_ref, np.array([v.stage[0], v.stage[1], z_travel]) - shift, step), grip, R_travel
        return _limited(v.p_ref, v.stage - shift, step), grip, v.R_slot

    def _reach_into_slot(self, v: _View) -> Plan:
        """Retrieve: reach the box in its slot along the line through the face (open), grasp it."""
        ready = v.err(v.R_slot) < ROT_TOL
        if v.in_corridor:
            line_here = v.slot + v.t * v.a  # (3,) the line's point at the tcp's depth
            if v.t <= -PRE and (not ready or v.off > LINE_TOL):
                return line_here, 1.0, v.R_slot  # out of the slot: turn and line up where it stands
            if v.t <= -PRE and v.opening < 2 * H - 0.005:
                return line_here, 1.0, v.R_slot  # closed: open before going in
            if v.err(v.R_slot) > ROT_CARRY_TOL:  # turned away in the slot: back out
                return v.p_ref - IN_STEP * v.a, 1.0, v.R_slot
            if float(v.rel @ v.a) > 0.003:
                return _limited(v.p_ref, v.b, IN_STEP), 1.0, v.R_slot
            return v.b.copy(), -1.0, v.R_slot  # at the box: close
        if v.t > -PRE and v.off < 0.08:  # in the slot's mouth, off the line: back out along the approach
            return v.p_ref - IN_STEP * v.a, 1.0, v.R_slot
        return self._to_stage(v, TRAVEL_Z, 1.0, carrying=False)

    def _pull_out(self, v: _View) -> Plan:
        """Retrieve: lift the held box off its shelf, then out along the slot's line."""
        lifted = v.slot + np.array([0.0, 0.0, SLOT_LIFT])
        if v.b[2] < lifted[2] - 0.0015:
            target_b = lifted + v.box_depth * v.a
        else:
            target_b = lifted - (PULL_OUT + 0.02) * v.a
        return _limited(v.p_ref, target_b - v.rel, IN_STEP), -1.0, v.R_slot

    def _carry_into_slot(self, v: _View) -> Plan:
        """Store: lift the box, carry it to the stage point, turn, push it in along the line, set it down."""
        on_corridor = -STAGE - 0.03 < v.box_depth < 0.01 and abs(float((v.b - v.slot) @ v.lat)) < CORRIDOR_TOL
        if not (on_corridor or float(np.linalg.norm((v.b - v.stage)[:2])) < STAGE_NEAR):
            if v.b[2] < CARRY_Z - 0.02 and float(np.linalg.norm((v.b - v.stage)[:2])) > 0.05:
                R = v.R_carry if v.b[2] > H + 0.02 else v.R  # off the floor before turning
                return np.array([v.b[0], v.b[1], CARRY_Z]) - v.rel, -1.0, R
            if v.err(v.R_carry) > ROT_CARRY_TOL:
                return np.array([v.b[0], v.b[1], CARRY_Z]) - v.rel, -1.0, v.R_carry
            return self._to_stage(v, CARRY_Z, -1.0, carrying=True)
        ins = v.slot + np.array([0.0, 0.0, SLOT_LIFT])  # the box just above its shelf
        u = v.box_depth
        off = float(np.linalg.norm(v.b - ins - u * v.a))
        if not (-STAGE - 0.03 < u < 0.01 and off < CORRIDOR_TOL):
            if u > -PRE:  # in the slot's mouth, off the line: back out
                return v.p_ref - IN_STEP * v.a, -1.0, v.R_slot
            return self._to_stage(v, CARRY_Z, -1.0, carrying=True)
        if u <= -PRE and (v.err(v.R_slot) > ROT_TOL or off > LINE_TOL):
            return ins + u * v.a - v.rel, -1.0, v.R_slot  # out of the slot: turn and line up where it stands
        if v.err(v.R_slot) > ROT_CARRY_TOL:
            return v.p_ref - IN_STEP * v.a, -1.0, v.R_slot
        if u < -INSERT_TOLERANCE:
            return _limited(v.p_ref, ins - v.rel, IN_STEP), -1.0, v.R_slot
        return v.p_ref.copy(), 1.0, v.R_slot  # in, SLOT_LIFT over its shelf: release (it drops onto it)

    # --- on the floor ------------------------------------------------------------------------------
    def _carry_to_floor(self, v: _View) -> Plan:
        """Retrieve: turn the gripper down (the box level), carry the box to the goal, release it DROP above it."""
        if v.err(v.R_carry) > ROT_CARRY_TOL:
            return v.p_ref.copy(), -1.0, v.R_carry
        place = v.goal + np.array([0.0, 0.0, DROP])
        to_goal = place - v.b
        if float(np.linalg.norm(to_goal)) < PLACE_TOLERANCE:
            return v.p_ref.copy(), 1.0, v.R_carry  # placed: release
        d_xy = float(np.linalg.norm(to_goal[:2]))
        if d_xy > NEAR:
            if v.b[2] < CARRY_Z - 0.03:
                target_b = np.array([v.b[0], v.b[1], CARRY_Z])
            else:
                target_b = np.array([place[0], place[1], CARRY_Z])
        elif d_xy > XY_ALIGN:
            target_b = np.array([place[0], place[1], max(v.b[2], place[2])])
        else:
            target_b = place
        return _limited(v.p_ref, target_b - v.rel, CARRY_STEP), -1.0, v.R_carry

    def _pick_from_floor(self, v: _View) -> Plan:
        """Grasp the box on the floor from above, the gripper turned to the box's faces nearest the rack's
        approach and tilted back by the slot's tilt (so that the box is level in the slot); the tcp moves
        in straight lines (the box and the arm at home both lie in front of the rack's face)."""
        target, grip, R = self._grasp_target(v)
        return _limited(v.p_ref, target, C.MAX_EE_STEP), grip, R

    def _grasp_target(self, v: _View) -> Plan:
        psi = math.atan2(v.a[1], v.a[0])
        psi_g = psi + quarter_turn(v.box_yaw - psi)
        R_grasp = tool_rotation(np.array([math.cos(psi_g), math.sin(psi_g), 0.0]), -v.tilt)
        grasp_p = v.b + np.array([0.0, 0.0, GRASP_RAISE if v.tilt > 0 else 0.0])
        d = grasp_p - v.p
        if v.opening < 2 * H - 0.005:  # closed on nothing: open, go back up
            return np.array([v.p[0], v.p[1], max(v.p[2], v.b[2] + APPROACH_HEIGHT)]), 1.0, R_grasp
        aligned = v.err(R_grasp) < ROT_TOL
        d_xy = float(np.linalg.norm(d[:2]))
        if d_xy > XY_ALIGN or not aligned:
            if d_xy <= NEAR and aligned:
                return np.array([grasp_p[0], grasp_p[1], max(v.p[2], v.b[2] + 0.03)]), 1.0, R_grasp
            z = v.b[2] + APPROACH_HEIGHT
            if d_xy > NEAR and v.p[2] < z - 0.02:  # up first
                return np.array([v.p[0], v.p[1], z]), 1.0, R_grasp
            return np.array([grasp_p[0], grasp_p[1], z]), 1.0, R_grasp
        if d[2] < -0.004:  # above the box: descend, open
            return grasp_p, 1.0, R_grasp
        return grasp_p, -1.0, R_grasp  # at the box: close

    # --- the ScriptedPolicy interface --------------------------------------------------------------
    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        target, grip, _ = self._decide(obs)
        return target, grip

    def plan_rotation(self, obs: dict[str, FloatArray]) -> FloatArray:
        return self._decide(obs)[2]

    def plan_yaw(self, obs: dict[str, FloatArray]) -> float:
        return gripper_yaw(self.plan_rotation(obs))


class ScriptedRackRetrieve(ScriptedRack):
    """The expert of ``GantryRackRetrieve``: slot to floor."""

    mode = "retrieve"


class ScriptedRackStore(ScriptedRack):
    """The expert of ``GantryRackStore``: floor to slot."""

    mode = "store"


# --- the task ------------------------------------------------------------------------------------
class Rack(Task):
    """The rack family: ``mode="retrieve"`` (slot to floor) or ``"store"`` (floor to slot); dense terms (v1)
    reach, grasp, extract, carry, place, released, (v2, staged) reach, grasp, extract, place, success (see
    the module's docstring)."""

    name = "rack"
    max_episode_steps = 400  # the scripted expert needs at most 200 (1,000 seeded episodes per id and control type)
    obs_fields = RACK_FIELDS
    reward_weights = {"reach": 1.0, "grasp": 0.25, "extract": 0.25, "carry": 1.0, "place": 1.0, "released": 0.25}
    staged_weights = {"reach": 0.2, "grasp": 0.2, "extract": 0.2, "place": 0.2, "success": 0.2}
    control_types = ("ee_pose", "joints")
    scripted_policy: ClassVar[type[ScriptedPolicy]] = ScriptedRack
    mode: str = "retrieve"
    rollout_steps = 260
    # its point options' regions depend on where the rack stands (tests/test_rack.py): none declared
    #: the options of the rack in the examples (valid for both modes): level 0, bay 1
    EXAMPLE_RACK: ClassVar[dict[str, Any]] = {"rack_pos": np.array([0.5, 0.0, 0.0]), "rack_yaw": 0.0, "slot": (0, 1)}

    @classmethod
    def floor_key(cls) -> str:
        """The option of the point on the floor: the goal (retrieve) or where the box starts (store)."""
        return "goal" if cls.mode == "retrieve" else "object"

    @classmethod
    def example_options(cls) -> dict[str, Any]:
        floor = np.array([-0.4, 0.2, H])
        return {**cls.EXAMPLE_RACK, "goal": floor} if cls.mode == "retrieve" else {
            **cls.EXAMPLE_RACK, "object": floor, "object_yaw": 0.4}  # fmt: skip

    @classmethod
    def goal_of(cls, options: Mapping[str, Any]) -> FloatArray:
        if cls.mode == "retrieve":
            return super().goal_of(options)
        return slot_position(options["rack_pos"], options["rack_yaw"], *options["slot"])  # the slot's box centre

    @classmethod
    def moved_goal(cls, options: Mapping[str, Any]) -> dict[str, Any]:
        if cls.mode == "retrieve":
            return dict(options, goal=np.array([-0.4, -0.45, H]))
        return dict(options, rack_pos=np.array([0.6, 0.2, 0.0]))  # the goal is the slot: the rack moves with it

    @classmethod
    def invalid_options(cls) -> list[tuple[str, Any]]:
        key = cls.floor_key()
        return [
            *super().invalid_options(),
            *cls.invalid_point_options(key, np.array([*FLOOR_LOW, H]), np.array([*FLOOR_HIGH, H])),
            (f"{key}-in-air", {key: [0.0, 0.0, H + 0.1]}),
            ("slot-level", {"slot": (N_LEVELS, 0)}),
            ("slot-text", {"slot": "top"}),
            ("rack-yaw-nan", {"rack_yaw": np.nan}),
            ("rack-pos-outside", {"rack_pos": RACK_HIGH + np.array([0.2, 0.0, 0.0])}),
        ]

    def __init__(
        self,
        reward_type: str = "sparse",
        distance_threshold: float = DISTANCE_THRESHOLD,
        version: int = 1,
        mode: str | None = None,
        **weights: float,
    ) -> None:
        if mode is not None:
            if mode not in MODES:
                raise GantryValueError(f"mode must be one of {MODES}; got {mode!r}")
            self.mode = mode
        if version < 1:
            raise GantryValueError(
                f"task {self.name!r} needs version 1 or later (collisions, tilting); got {version!r}"
            )
        super().__init__(reward_type, distance_threshold, version, **weights)
        floor_key = "goal" if self.mode == "retrieve" else "object"
        self.option_keys = ("rack_pos", "rack_yaw", "slot", floor_key) + (
            ("object_yaw",) if self.mode == "store" else ()
        )
        self.rack_pos = np.array([0.5, 0.0, 0.0])
        self.rack_yaw = 0.0
        self.slot = (0, 0)
        self.slot_pos = slot_position(self.rack_pos, self.rack_yaw, 0, 0)
        self.start = self.slot_pos.copy()  # (3,) where the box starts (its extraction is measured from it)

    # --- scene --------------------------------------------------------------------------------
    def build_scene(self, spec: mujoco.MjSpec) -> None:
        add_box(spec, stiff=True)
        add_rack(spec)

    def bind(self, sim: Any) -> None:
        super().bind(sim)
        self.rack_body = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, BODY_RACK)

    # --- options -----------------------------------------------------------------------------
    def check_options(self, options: Mapping[str, Any]) -> None:
        self._draw(np.random.default_rng(0), options)

    def _options(self, options: Mapping[str, Any] | None) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if not options:
            return out
        rack = self._option_vector(options, "rack_pos", RACK_LOW, RACK_HIGH)
        if rack is not None:
            out["rack_pos"] = rack
        if options.get("rack_yaw") is not None:
            out["rack_yaw"] = _number(options["rack_yaw"], "rack_yaw", *RACK_YAW_RANGE, closed=True)
        if options.get("slot") is not None:
            v = options["slot"]
            ok = isinstance(v, tuple | list | np.ndarray) and len(v) == 2
            ok = ok and all(isinstance(x, int | np.integer) and not isinstance(x, bool) for x in v)
            if not ok or not (0 <= v[0] < N_LEVELS and 0 <= v[1] < N_BAYS):
                raise GantryValueError(
                    f"options['slot'] must be (level, bay) integers, level in 0..{N_LEVELS - 1}, bay in "
                    f"0..{N_BAYS - 1}; got {v!r}"
                )
            out["slot"] = (int(v[0]), int(v[1]))
        key = "goal" if self.mode == "retrieve" else "object"
        low, high = np.array([*FLOOR_LOW, H]), np.array([*FLOOR_HIGH, H])
        floor = self._option_vector(options, key, low, high)
        if floor is not None:
            out["floor"] = floor
        if self.mode == "store" and options.get("object_yaw") is not None:
            out["object_yaw"] = _number(options["object_yaw"], "object_yaw", -math.pi, math.pi, closed=False)
        return out

    def _draw(self, rng: np.random.Generator, options: Mapping[str, Any] | None) -> dict[str, Any]:
        """The whole scene (rack pose, slot, floor point, box yaw) from ``rng`` and the options; touches nothing."""
        given = self._options(options)
        key = "goal" if self.mode == "retrieve" else "object"
        if "rack_pos" in given and "rack_yaw" in given:
            why = rack_fits(given["rack_pos"], given["rack_yaw"])
            if why is not None:
                raise GantryValueError(
                    f"options rack_pos={given['rack_pos'].tolist()}, rack_yaw={given['rack_yaw']:.4f}: {why}"
                )
        for _ in range(2000):
            pos = given.get("rack_pos")
            if pos is None:
                pos = np.array([*rng.uniform(RACK_LOW[:2], RACK_HIGH[:2]), 0.0])
            yaw = given.get("rack_yaw")
            if yaw is None:
                yaw = float(rng.uniform(*RACK_YAW_RANGE))
            if rack_fits(pos, yaw) is not None:
                if "rack_pos" in given and "rack_yaw" in given:
                    break
                continue
            slot = given.get("slot")
            if slot is None:
                bottom = rng.uniform() < BOTTOM_LEVEL_PROBABILITY
                slot = (0 if bottom else 1 + int(rng.integers(N_LEVELS - 1)), int(rng.integers(N_BAYS)))
            sp = slot_position(pos, yaw, *slot)
            floor = given.get("floor")
            if floor is not None:
                if (
                    not in_front(floor[None, :2], pos, yaw, FACE_CLEARANCE)
                    or np.linalg.norm(floor[:2] - sp[:2]) < MIN_SEPARATION
                ):
                    if "rack_pos" in given and "rack_yaw" in given:
                        raise GantryValueError(
                            f"options[{key!r}] = {floor.tolist()} must lie at least {FACE_CLEARANCE} m in front of "
                            f"the rack's open face and {MIN_SEPARATION} m from the slot"
                        )
                    continue
            else:
                for _ in range(200):
                    xy = rng.uniform(FLOOR_LOW, FLOOR_HIGH)
                    if in_front(xy[None], pos, yaw, FACE_CLEARANCE) and np.linalg.norm(xy - sp[:2]) >= MIN_SEPARATION:
                        floor = np.array([*xy, H])
                        break
                if floor is None:
                    continue
            obj_yaw = given.get("object_yaw")
            if obj_yaw is None:
                obj_yaw = float(rng.uniform(-math.pi, math.pi)) if self.mode == "store" else yaw
            return {"rack_pos": pos, "rack_yaw": float(yaw), "slot": slot, "floor": floor, "object_yaw": obj_yaw}
        raise GantryValueError(
            f"options {sorted(given)}: no rack pose in {RACK_LOW[:2].tolist()} .. {RACK_HIGH[:2].tolist()} [m], "
            f"yaw in {RACK_YAW_RANGE} [rad] serves them (the arm at home and the floor point at least "
            f"{FACE_CLEARANCE} m in front of its open face, the slot's approach inside the gantry's travel)"
        )

    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        try:
            s = self._draw(np_random, options)
        except GantryValueError:  # pragma: no cover  (check_options found a scene for these options)
            s = self._draw(np.random.default_rng(0), options)
        self.rack_pos, self.rack_yaw, self.slot = s["rack_pos"], s["rack_yaw"], s["slot"]
        self.slot_pos = slot_position(self.rack_pos, self.rack_yaw, *self.slot)
        m = self.sim.model
        m.body_pos[self.rack_body] = self.rack_pos
        m.body_quat[self.rack_body] = quat_from_yaw(self.rack_yaw)
        if self.mode == "retrieve":
            box = self.slot_pos + np.array([0.0, 0.0, 0.0005])  # resting on its shelf
            self.goal = s["floor"].copy()
            box_q = quat_from_yaw(self.rack_yaw)
        else:
            box = s["floor"].copy()
            self.goal = self.slot_pos.copy()
            box_q = quat_from_yaw(s["object_yaw"])
        self.start = box.copy()
        self.sim.set_object_pose(box, box_q)
        self.sim.set_target_marker(self.goal)

    # --- observation and info -------------------------------------------------------------------
    def observe(self, obs: FloatArray, p_tcp: FloatArray) -> None:
        layout = self.obs
        observe_box(obs, layout, "object", self.sim.object_qpos, self.sim.object_qvel, p_tcp)
        obs[layout["rack_pos"]] = self.rack_pos
        obs[layout["rack_yaw"]] = (math.cos(self.rack_yaw), math.sin(self.rack_yaw))
        obs[layout["slot_pos"]] = self.slot_pos
        obs[layout["slot_level"]] = self.slot[0]

    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        return self.sim.object_qpos[:3].copy()

    def step_info(self, obs: FloatArray, achieved: FloatArray) -> dict[str, Any]:
        """Goal-independent facts: held, the box's speed, its distance to the tcp, how far it left its start."""
        layout = self.obs
        grasped = grasp_from_obs(layout, obs)
        rel = layout.get(obs, "object_rel_tcp")
        moved = float(np.linalg.norm(achieved - self.start))
        return {
            "grasped": float(grasped),
            "box_speed": float(np.linalg.norm(layout.get(obs, "object_linvel"))),
            "tcp_distance": math.sqrt(float(rel @ rel)),
            "extracted": min(moved / EXTRACT_DISTANCE, 1.0) if grasped else 0.0,
        }

    # --- success and reward ---------------------------------------------------------------------
    def _in_place_and_rest(
        self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Whether the box is in place (within the threshold of its goal, at its height, let go) and
        whether it is at rest (bool, (...) each)."""
        a = np.asarray(achieved_goal, dtype=np.float64)
        g = np.asarray(desired_goal, dtype=np.float64)
        d = np.linalg.norm(a - g, axis=-1)
        shape = d.shape
        level = np.abs(a[..., 2] - g[..., 2]) < REST_HEIGHT
        rest = info_column(info, "box_speed", shape) < REST_SPEED
        free = info_column(info, "grasped", shape) < 0.5
        return np.logical_and.reduce([d < self.distance_threshold, level, free]), rest

    def success_of(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> FloatArray:
        """The box within the threshold of its goal, at its height (on the floor / its shelf), at rest, released."""
        return np.logical_and(*self._in_place_and_rest(achieved_goal, desired_goal, info)) * 1.0

    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        """reach -w|box - tcp| (until the box is in place); grasp +w while held; extract +w * the fraction
        of 10 cm the held box has left its start (out of the slot / off the floor); carry -w|box - goal|
        while held; place -w|box - goal|; released +w on success (in place, level, at rest, let go)."""
        a = np.asarray(achieved_goal, dtype=np.float64)
        g = np.asarray(desired_goal, dtype=np.float64)
        d = np.linalg.norm(a - g, axis=-1)
        shape = d.shape
        w = self.weights
        held = info_column(info, "grasped", shape)
        if self.staged:
            tcp_d, extracted = info_column(info, "tcp_distance", shape), info_column(info, "extracted", shape)
            in_place, rest = self._in_place_and_rest(a, g, info)
            return self.staged_terms(d, held, tcp_d, extracted, in_place, np.logical_and(in_place, rest) * 1.0)
        placed = d < self.distance_threshold
        return {
            "reach": -w["reach"] * info_column(info, "tcp_distance", shape) * ~placed,
            "grasp": w["grasp"] * held,
            "extract": w["extract"] * info_column(info, "extracted", shape),
            "carry": -w["carry"] * held * d,
            "place": -w["place"] * d,
            "released": w["released"] * self.success_of(a, g, info),
        }

    def staged_terms(
        self,
        d: FloatArray,
        held: FloatArray,
        tcp_distance: FloatArray,
        extracted: FloatArray,
        in_place: NDArray[np.bool_],
        success: FloatArray,
    ) -> dict[str, FloatArray]:
        """v2's staged reward (the module's docstring) from the box-goal distance ``d``, the grasp test
        ``held``, the box-tcp distance, the extracted fraction, whether the box is let go in place, and
        the success (each (...))."""
        w = self.weights
        grasped = np.asarray(held) > 0.5
        after = np.logical_or(grasped, in_place)
        return {
            "reach": w["reach"] * np.where(after, 1.0, closeness(tcp_distance, REACH_SCALE)),
            "grasp": w["grasp"] * after,
            "extract": w["extract"] * np.where(in_place, 1.0, grasped * extracted),
            "place": w["place"] * np.where(in_place, 1.0, grasped * closeness(d, PLACE_SCALE)),
            "success": w["success"] * np.asarray(success, dtype=np.float64),
        }


class RackRetrieve(Rack):
    """Bring the box from its slot (the lowest level in half the episodes) to a goal on the floor."""

    name = "rack_retrieve"
    mode = "retrieve"
    scripted_policy = ScriptedRackRetrieve


class RackStore(Rack):
    """Put the box lying on the floor into the given slot."""

    name = "rack_store"
    mode = "store"
    scripted_policy = ScriptedRackStore


def _number(v: Any, key: str, low: float, high: float, closed: bool) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        x = math.nan
    ok = not isinstance(v, bool) and math.isfinite(x) and low <= x and (x <= high if closed else x < high)
    if not ok:
        bracket = "]" if closed else ")"
        raise GantryValueError(f"options[{key!r}] must be a number in [{low:.4f}, {high:.4f}{bracket} [rad]; got {v!r}")
    return x
