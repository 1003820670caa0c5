"""Reach: bring the ``tcp`` to a target anywhere in the gantry's reachable volume."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from gantry_env.envs.tasks.base import FloatArray, Task, goal_distance
from gantry_env.model import constants as C

#: Targets are drawn uniformly in this box [m]: the floor under the frame (the gantry must travel for
#: most of them) and the heights the arm reaches with the gripper pointing down.
GOAL_LOW = np.array([-0.9, -0.55, 0.04])
GOAL_HIGH = np.array([0.9, 0.55, 0.20])


class Reach(Task):
    scene_file = C.SCENE_XML
    obs_size = 0
    reward_terms = ("distance",)

    def __init__(
        self, reward_type: str = "sparse", distance_threshold: float = 0.05, distance_weight: float = 1.0
    ) -> None:
        super().__init__(reward_type, distance_threshold)
        self.distance_weight = float(distance_weight)
        self._empty = np.zeros(0)

    def check_options(self, options: Mapping[str, Any]) -> None:
        self._option_vector(options, "goal", GOAL_LOW, GOAL_HIGH)

    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        goal = self._option_vector(options, "goal", GOAL_LOW, GOAL_HIGH)
        self.goal = goal if goal is not None else np_random.uniform(GOAL_LOW, GOAL_HIGH)
        self.sim.set_target_marker(self.goal)

    def observation(self, p_tcp: FloatArray, v_tcp: FloatArray) -> FloatArray:
        return self._empty

    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        return p_tcp.copy()

    def step_info(self, p_tcp: FloatArray, achieved: FloatArray, opening: float) -> dict[str, Any]:
        return {}

    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        return {"distance": -self.distance_weight * goal_distance(achieved_goal, desired_goal)}
