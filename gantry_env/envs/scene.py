"""A task's scene: the robot's ``scene.xml`` with the task's objects added through ``mujoco.MjSpec``."""

from __future__ import annotations

import mujoco

from gantry_env.envs.tasks import Task, task_class
from gantry_env.model import constants as C
from gantry_env.model.assets import assets_dir


def scene_spec(task: str | type[Task] | Task, scene_file: str | None = None) -> mujoco.MjSpec:
    """The spec of ``task``'s scene (``scene_file`` default: the package's ``scene.xml``)."""
    path = scene_file if scene_file is not None else str(assets_dir() / C.SCENE_XML)
    spec = mujoco.MjSpec.from_file(path)
    inst = task if isinstance(task, Task) else task_class(task)()
    inst.build_scene(spec)
    return spec


def scene_model(task: str | type[Task] | Task) -> mujoco.MjModel:
    """The compiled model of ``task``'s scene (what the env steps)."""
    return scene_spec(task).compile()
