"""Reach: bring the ``tcp`` to a target anywhere in the gantry's reachable volume."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from gantry_env.envs.observation import ObsLayout
from gantry_env.envs.robot import ROBOT_OBS
from gantry_env.envs.tasks.base import FloatArray, Task, goal_distance
from gantry_env.policies.scripted import ScriptedPolicy

#: Targets are drawn uniformly in this box [m]: the floor under the frame (the gantry must travel for
#: most of them) and the heights the arm reaches with the gripper pointing down.
GOAL_LOW = np.array([-0.9, -0.55, 0.04])
GOAL_HIGH = np.array([0.9, 0.55, 0.20])

#: no fields of its own: the target is the desired goal
REACH_FIELDS = ObsLayout([])


class ScriptedReach(ScriptedPolicy):
    """Straight to the target, gripper open."""

    obs = ROBOT_OBS + REACH_FIELDS

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        return np.asarray(obs["desired_goal"], dtype=np.float64), 1.0


class Reach(Task):
    """Bring the tcp within ``distance_threshold`` of a target; dense: ``-distance_weight * |tcp - target|``."""

    name = "reach"
    max_episode_steps = 100  # the scripted controller needs at most ~46
    obs_fields = REACH_FIELDS
    reward_weights = {"distance": 1.0}
    option_keys = ("goal",)
    option_regions = {"goal": (GOAL_LOW, GOAL_HIGH)}
    scripted_policy = ScriptedReach

    @classmethod
    def example_options(cls) -> dict[str, Any]:
        return {"goal": np.array([0.31, -0.27, 0.13])}

    def check_options(self, options: Mapping[str, Any]) -> None:
        self._option_vector(options, "goal", GOAL_LOW, GOAL_HIGH)

    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        goal = self._option_vector(options, "goal", GOAL_LOW, GOAL_HIGH)
        self.goal = goal if goal is not None else np_random.uniform(GOAL_LOW, GOAL_HIGH)
        self.sim.set_target_marker(self.goal)

    def observe(self, obs: FloatArray, p_tcp: FloatArray) -> None:
        return None  # no fields of its own

    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        return p_tcp.copy()

    def step_info(self, obs: FloatArray, achieved: FloatArray) -> dict[str, Any]:
        return {}

    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        return {"distance": -self.weights["distance"] * goal_distance(achieved_goal, desired_goal)}
