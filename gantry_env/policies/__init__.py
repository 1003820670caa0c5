"""Scripted Jacobian-IK controllers: the baseline learned policies are judged against, and their teacher.

The shared part is :class:`ScriptedPolicy`; each task's controller lives in its task's file (which
imports this package) and is reachable here by name.
"""

from __future__ import annotations

from typing import Any

from gantry_env.policies.scripted import ScriptedPolicy, make_scripted_policy

_IN_TASK_FILES = {
    "ScriptedReach": "gantry_env.envs.tasks.reach",
    "ScriptedPickAndPlace": "gantry_env.envs.tasks.pick_and_place",
}

__all__ = ["ScriptedPickAndPlace", "ScriptedPolicy", "ScriptedReach", "make_scripted_policy"]  # noqa: F822


def __getattr__(name: str) -> Any:  # lazy: the task files import this package
    if name in _IN_TASK_FILES:
        import importlib

        return getattr(importlib.import_module(_IN_TASK_FILES[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
