"""Pick and place: carry a 45 mm box from a random place on the floor to a goal far away."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from gantry_env.envs.tasks.base import FloatArray, Task, goal_distance, info_column
from gantry_env.model import constants as C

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


class PickAndPlace(Task):
    scene_file = C.PICK_AND_PLACE_XML
    obs_size = 16  # box position 3, quaternion 4, linear velocity 3, angular velocity 3, box - tcp 3
    #: slices of the task's part, relative to its start (the env's ROBOT_OBS_SIZE)
    OBS_SLICES = {
        "object_pos": slice(0, 3),
        "object_quat": slice(3, 7),
        "object_linvel": slice(7, 10),
        "object_angvel": slice(10, 13),
        "object_rel_tcp": slice(13, 16),
    }
    reward_terms = ("reach", "grasp", "lift", "carry", "place")
    _W, _V, _A = 5.0, 50.0, 500.0  # [m], [m/s], [rad/s]: generous bounds
    obs_high = np.array([_W] * 3 + [1.0] * 4 + [_V] * 3 + [_A] * 3 + [2 * _W] * 3)
    obs_low = -obs_high

    def __init__(
        self,
        reward_type: str = "sparse",
        distance_threshold: float = 0.05,
        reach_weight: float = 1.0,
        grasp_weight: float = 0.25,
        lift_weight: float = 0.25,
        carry_weight: float = 1.0,
        place_weight: float = 1.0,
    ) -> None:
        super().__init__(reward_type, distance_threshold)
        self.weights = {
            "reach": float(reach_weight),
            "grasp": float(grasp_weight),
            "lift": float(lift_weight),
            "carry": float(carry_weight),
            "place": float(place_weight),
        }
        self._obs = np.zeros(self.obs_size)

    option_keys = ("goal", "object")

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

    def observation(self, p_tcp: FloatArray, v_tcp: FloatArray) -> FloatArray:
        o = self._obs
        qpos = self.sim.object_qpos
        o[:3] = qpos[:3]
        o[3:7] = qpos[3:7] if qpos[3] >= 0 else -qpos[3:7]  # w >= 0: one of the two equal quaternions
        o[7:13] = self.sim.object_qvel
        o[13:16] = qpos[:3] - p_tcp
        return o

    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        return self.sim.object_qpos[:3].copy()

    def grasped(self, p_tcp: FloatArray, p_obj: FloatArray, opening: float) -> bool:
        """The box sits between the fingertip pads and they close on it (geometric test)."""
        d = p_obj - p_tcp
        return bool(abs(d[0]) < 0.02 and abs(d[1]) < 0.012 and abs(d[2]) < 0.02 and opening < 2 * H + 0.004)

    def step_info(self, p_tcp: FloatArray, achieved: FloatArray, opening: float) -> dict[str, Any]:
        grasped = self.grasped(p_tcp, achieved, opening)
        w = self.weights
        d = achieved - p_tcp
        lift = min(max((achieved[2] - H) / LIFT_HEIGHT, 0.0), 1.0) if grasped else 0.0
        return {
            "grasped": float(grasped),
            "reward_reach": -w["reach"] * math.sqrt(float(d @ d)),
            "reward_grasp": w["grasp"] * float(grasped),
            "reward_lift": w["lift"] * lift,
        }

    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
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
