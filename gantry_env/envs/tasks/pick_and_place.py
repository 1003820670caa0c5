"""Pick and place: carry a 45 mm box from a random place on the floor to a goal far away.

This file is the whole task: the box it adds to the scene (with the pad-box contact), its observation
fields, goal sampling and reset options, the grasp test, reward terms, success and its scripted policy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from gantry_env.envs.observation import ObsField, ObsLayout
from gantry_env.envs.robot import ROBOT_OBS, WORLD_BOUND
from gantry_env.envs.tasks.base import FloatArray, Task, goal_distance, info_column
from gantry_env.model import constants as C
from gantry_env.policies.scripted import ScriptedPolicy

H = C.OBJECT_HALF_SIZE
#: Box and goal are drawn in this floor region [m] (x, y); box and goal at least MIN_SEPARATION apart.
FLOOR_LOW = np.array([-0.85, -0.50])
FLOOR_HIGH = np.array([0.85, 0.50])
MIN_SEPARATION = 0.5  # [m] in the floor plane: the gantry must carry the box
AIR_HEIGHT = (H + 0.04, 0.15)  # [m] box-centre heights of goals in the air (inside what the arm reaches)
AIR_GOAL_PROBABILITY = 0.5
OBJECT_LOW = np.array([*FLOOR_LOW, H])
OBJECT_HIGH = np.array([*FLOOR_HIGH, H])
GOAL_LOW = np.array([*FLOOR_LOW, H])
GOAL_HIGH = np.array([*FLOOR_HIGH, AIR_HEIGHT[1]])
LIFT_HEIGHT = 0.05  # [m] lift that earns the full lift term

# --- the box in the scene ------------------------------------------------------------------------
# The box's contacts (it has priority over the floor, so these rule box-floor contacts): stiff
# enough that the arm pressing the pads down on it (servo torques of tens of N m) cannot sink it
# into the floor (the default 0.02 s let it sink 12 mm); time constant >= 2 timesteps.
OBJECT_SOLREF = (0.005, 1.0)
OBJECT_SOLIMP = (0.95, 0.99, 0.001)
OBJECT_FRICTION = (1.0, 0.05, 0.001)  # sliding, torsional, rolling: the box on the floor
OBJECT_RGBA = (0.85, 0.15, 0.15, 1.0)
OBJECT_INITIAL_POS = (0.5, 0.0, H)  # [m] where the compiled model puts it (every reset moves it)


def add_box(spec: mujoco.MjSpec) -> None:
    """Add the box (a free body) and the contacts of the pads with it to a scene spec.

    The pad-box contact is an explicit pair: its friction is the pads' own (the pads' material is what
    holds the box, whatever the box's friction on the floor), its solver parameters the mean of the
    pads' and the box's (what MuJoCo's default mixing of two equal-priority geoms gives).
    """
    body = spec.worldbody.add_body(name=C.BODY_OBJECT, pos=list(OBJECT_INITIAL_POS))
    body.add_freejoint(name=C.JOINT_OBJECT)
    body.add_geom(
        name=C.GEOM_OBJECT,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[H, H, H],
        mass=C.OBJECT_MASS,
        rgba=list(OBJECT_RGBA),
        contype=1,
        conaffinity=3,
        condim=4,
        friction=list(OBJECT_FRICTION),
        priority=1,
        solref=list(OBJECT_SOLREF),
        solimp=[*OBJECT_SOLIMP, 0.5, 2.0],
    )
    body.add_site(name=C.SITE_OBJECT, size=[0.004, 0.005, 0.005], group=4)
    box = spec.geom(C.GEOM_OBJECT)
    for pad_name in C.PAD_GEOMS:
        pad = spec.geom(pad_name)
        slide, spin, roll = (float(v) for v in pad.friction)
        spec.add_pair(
            name=f"{pad_name}_{C.GEOM_OBJECT}",
            geomname1=pad_name,
            geomname2=C.GEOM_OBJECT,
            condim=max(int(pad.condim), int(box.condim)),
            friction=[slide, slide, spin, roll, roll],
            solref=list(0.5 * (np.asarray(pad.solref) + np.asarray(box.solref))),
            solimp=list(0.5 * (np.asarray(pad.solimp) + np.asarray(box.solimp))),
        )


# --- observation ---------------------------------------------------------------------------------
_V, _A = 50.0, 500.0  # [m/s], [rad/s]: generous bounds
PICK_AND_PLACE_OBS = ROBOT_OBS + ObsLayout(
    [
        ObsField("object_pos", 3, -WORLD_BOUND, WORLD_BOUND, "m", "box position"),
        ObsField("object_quat", 4, -1.0, 1.0, "", "box orientation, quaternion (w ≥ 0)"),
        ObsField("object_linvel", 3, -_V, _V, "m/s", "box linear velocity"),
        ObsField("object_angvel", 3, -_A, _A, "rad/s", "box angular velocity"),
        ObsField("object_rel_tcp", 3, -2 * WORLD_BOUND, 2 * WORLD_BOUND, "m", "box position relative to the tcp"),
    ]
)


def is_grasped(rel: FloatArray, opening: float) -> bool:
    """The one grasp test: the box sits between the fingertip pads and they close on it.

    ``rel`` (3,) box centre minus tcp [m] (world), ``opening`` distance between the pads [m]; both are
    in the observation, so the reward, the info and the scripted policy all use this test.
    """
    return bool(abs(rel[0]) < 0.015 and abs(rel[1]) < 0.015 and abs(rel[2]) < 0.02 and opening < 2 * H + 0.003)


# --- scripted policy -----------------------------------------------------------------------------
APPROACH_HEIGHT = 0.09  # [m] tcp height above the box before descending
CARRY_HEIGHT = 0.10  # [m] box-centre height while carrying
XY_ALIGN = 0.006  # [m] horizontal alignment before descending / lowering
NEAR_GOAL = 0.03  # [m] horizontal box-to-goal distance under which the box is lined up, not lifted
PLACE_TOLERANCE = 0.008  # [m] box-to-goal distance at which a floor goal is released
DONE_TOLERANCE = 0.02  # [m] a released box this close to a floor goal is left there


class ScriptedPickAndPlace(ScriptedPolicy):
    """Approach, descend, grasp, lift, carry with the gantry, place or hold.

    Stateless: every decision is a function of the current observation, so the policy recovers from
    any state, which is what a teacher needs.
    """

    obs = PICK_AND_PLACE_OBS

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        o = obs["observation"]
        L = self.obs
        goal = np.asarray(obs["desired_goal"], dtype=np.float64)
        p = L.get(o, "tcp_pos")
        opening = float(L.get(o, "gripper_opening")[0])
        b = L.get(o, "object_pos")
        rel = b - p
        floor_goal = goal[2] < H + 0.01
        to_goal = goal - b
        if is_grasped(rel, opening):
            if floor_goal and np.linalg.norm(to_goal) < PLACE_TOLERANCE:
                return p.copy(), 1.0  # placed: release where it stands
            d_xy = float(np.linalg.norm(to_goal[:2]))
            if d_xy > NEAR_GOAL:  # travel at the carry height (lift first if low)
                if b[2] < CARRY_HEIGHT - 0.03 and goal[2] < CARRY_HEIGHT:
                    target_b = np.array([b[0], b[1], CARRY_HEIGHT])
                else:
                    target_b = np.array([goal[0], goal[1], max(CARRY_HEIGHT, goal[2])])
            elif d_xy > XY_ALIGN:  # near: line up over the goal without going lower
                target_b = np.array([goal[0], goal[1], max(b[2], goal[2])])
            else:
                target_b = goal
            return target_b - rel, -1.0
        if floor_goal and np.linalg.norm(to_goal) < DONE_TOLERANCE:
            return np.array([b[0], b[1], b[2] + APPROACH_HEIGHT]), 1.0  # done: retreat upwards, open
        if opening < 2 * H - 0.005:  # closed on nothing: open and go back up
            return np.array([p[0], p[1], b[2] + APPROACH_HEIGHT]), 1.0
        if np.linalg.norm(rel[:2]) > XY_ALIGN:
            z = b[2] + APPROACH_HEIGHT if np.linalg.norm(rel[:2]) > 0.03 else max(p[2], b[2] + 0.03)
            return np.array([b[0], b[1], z]), 1.0
        if rel[2] < -0.004:  # above the box: descend with the fingers open
            return b.copy(), 1.0
        return b.copy(), -1.0  # at the box: close


# --- the task ------------------------------------------------------------------------------------
class PickAndPlace(Task):
    """Carry the box to the goal; dense terms reach, grasp, lift, carry, place (see ``compute_terms``)."""

    name = "pick_and_place"
    max_episode_steps = 200  # the scripted controller needs at most ~115
    obs = PICK_AND_PLACE_OBS
    reward_weights = {"reach": 1.0, "grasp": 0.25, "lift": 0.25, "carry": 1.0, "place": 1.0}
    option_keys = ("goal", "object")
    scripted_policy = ScriptedPickAndPlace

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        add_box(spec)

    def check_options(self, options: Mapping[str, Any]) -> None:
        self._option_vector(options, "object", OBJECT_LOW, OBJECT_HIGH)
        self._option_vector(options, "goal", GOAL_LOW, GOAL_HIGH)

    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        obj = self._option_vector(options, "object", OBJECT_LOW, OBJECT_HIGH)
        goal = self._option_vector(options, "goal", GOAL_LOW, GOAL_HIGH)
        if obj is None:
            obj = np.array([*np_random.uniform(FLOOR_LOW, FLOOR_HIGH), H])
        if goal is None:
            for _ in range(1000):
                xy = np_random.uniform(FLOOR_LOW, FLOOR_HIGH)
                if np.linalg.norm(xy - obj[:2]) >= MIN_SEPARATION:
                    break
            z = np_random.uniform(*AIR_HEIGHT) if np_random.uniform() < AIR_GOAL_PROBABILITY else H
            goal = np.array([*xy, z])
        self.goal = goal
        self.sim.set_object_pose(obj)
        self.sim.set_target_marker(goal)

    def observe(self, obs: FloatArray, p_tcp: FloatArray) -> None:
        L = self.obs
        qpos = self.sim.object_qpos  # (7,) position, quaternion (w, x, y, z)
        qvel = self.sim.object_qvel  # (6,) linear, angular
        obs[L["object_pos"]] = qpos[:3]
        obs[L["object_quat"]] = qpos[3:7] if qpos[3] >= 0 else -qpos[3:7]  # w >= 0: one of the two equal ones
        obs[L["object_linvel"]] = qvel[:3]
        obs[L["object_angvel"]] = qvel[3:6]
        obs[L["object_rel_tcp"]] = qpos[:3] - p_tcp

    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        return self.sim.object_qpos[:3].copy()

    def step_info(self, obs: FloatArray, achieved: FloatArray) -> dict[str, Any]:
        L = self.obs
        rel = L.get(obs, "object_rel_tcp")
        grasped = is_grasped(rel, float(L.get(obs, "gripper_opening")[0]))
        w = self.weights
        lift = min(max((achieved[2] - H) / LIFT_HEIGHT, 0.0), 1.0) if grasped else 0.0
        return {
            "grasped": float(grasped),
            "reward_reach": -w["reach"] * math.sqrt(float(rel @ rel)),
            "reward_grasp": w["grasp"] * float(grasped),
            "reward_lift": w["lift"] * lift,
        }

    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        """reach -w|box - tcp|; grasp +w while held; lift +w * lifted fraction of 5 cm while held;
        carry -w|box - goal| while held; place -w|box - goal|."""
        d = goal_distance(achieved_goal, desired_goal)
        shape = d.shape
        grasped = info_column(info, "grasped", shape)
        return {
            "reach": info_column(info, "reward_reach", shape),
            "grasp": info_column(info, "reward_grasp", shape),
            "lift": info_column(info, "reward_lift", shape),
            "carry": -self.weights["carry"] * grasped * d,
            "place": -self.weights["place"] * d,
        }
