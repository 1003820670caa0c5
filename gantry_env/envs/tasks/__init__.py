"""Tasks: goal sampling, scene objects, reward and success, apart from the robot."""

from gantry_env.envs.tasks.base import REWARD_TYPES, Task
from gantry_env.envs.tasks.pick_and_place import PickAndPlace
from gantry_env.envs.tasks.reach import Reach

TASKS: dict[str, type[Task]] = {"reach": Reach, "pick_and_place": PickAndPlace}

__all__ = ["REWARD_TYPES", "TASKS", "PickAndPlace", "Reach", "Task"]
