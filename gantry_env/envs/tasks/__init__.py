"""Tasks, one file each: scene objects, observation layout, goals, reward, success and scripted policy.

``TASKS`` maps a task's ``name`` to its class; :func:`gantry_env.registration.register_task` adds to it.
"""

from __future__ import annotations

import importlib

from gantry_env.envs.tasks.base import REWARD_TYPES, Task
from gantry_env.errors import GantryValueError

TASKS: dict[str, type[Task]] = {}


def add_task(task_cls: type[Task]) -> type[Task]:
    """Make ``task_cls`` known by its ``name`` (idempotent; a different class under a taken name is an error)."""
    if not (isinstance(task_cls, type) and issubclass(task_cls, Task)):
        raise GantryValueError(f"a task must be a subclass of gantry_env.envs.tasks.Task; got {task_cls!r}")
    known = TASKS.get(task_cls.name)
    if known is not None and known is not task_cls:
        raise GantryValueError(f"task name {task_cls.name!r} is taken by {known.__module__}.{known.__qualname__}")
    TASKS[task_cls.name] = task_cls
    return task_cls


def task_class(task: str | type[Task]) -> type[Task]:
    """The task class for a name in ``TASKS``, a ``"module:Class"`` reference (imported; the registration
    table's rows name their tasks so) or a Task subclass itself."""
    if isinstance(task, type) and issubclass(task, Task):
        return task
    if isinstance(task, str) and task in TASKS:
        return TASKS[task]
    if isinstance(task, str) and ":" in task:
        module, _, name = task.partition(":")
        try:
            cls = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError) as e:
            raise GantryValueError(f"task {task!r}: no class {name!r} in module {module!r} ({e})") from None
        return task_class(cls)
    raise GantryValueError(f"task must be one of {sorted(TASKS)} (or a Task subclass); got {task!r}")


__all__ = ["REWARD_TYPES", "TASKS", "Task", "add_task", "task_class"]
